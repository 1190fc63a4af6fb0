#!/usr/bin/python3
"""The sim-to-real benchmark (docs/rendering.md, "Sim-to-real"): a small pupil-centre network trained
on hmdsim renders alone, for a fixed time on the CPU, then scored on real frames.

  sim2real.py train --spec SPEC (--minutes M | --steps N) --out model.pt [--data DIR] [--hmdsim PATH] [--threads T]
  sim2real.py gt --dataset DIR -o gt.csv         a rendered set's labels as a gt.csv
  sim2real.py eval --model model.pt --gt DIR/gt.csv [--json] [--batch N] [--passes P]

gt.csv is the real-frame format of docs/tracking.md: image_path,cx,cy,major,minor,angle_deg[,state],
paths relative to the file, pixel centres at integers, an empty cx for no pupil.

Two networks of one design: each sees a 96 x 72 grey input and answers a heat map at half that
resolution, whose soft-argmax is the pupil centre, and the odds that a pupil is seen. The coarse one
sees the whole frame resized (4:3; other aspects are stretched) and says whether and roughly where;
the fine one sees a window a third of the frame wide round that place and says exactly where, then
once more in the window round its own answer (--passes). Training: smooth L1 on the centres plus a
Jensen-Shannon pull of each heat map towards a one-cell Gaussian, AdamW with a learning rate that
falls to zero over the budget (a cosine): --minutes of training, or --steps for a run that does the
same work whatever the machine's load.
Training draws, per sample, a random crop (coarse: 35-100 % of the frame's width holding the pupil;
fine: 25-45 % round it, moved by up to a fifth), a horizontal flip, a gamma and gain, blur and
sensor-like noise: generic augmentation that the appearance features of the realism issue are
measured against.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image

IN_W, IN_H = 96, 72  # network input (px)


def fail(msg):
    print("sim2real: " + msg, file=sys.stderr)
    sys.exit(2)


def read_grey(path):
    """A frame as float32 in [0, 1] (8- or 16-bit, grey or colour)."""
    try:
        img = Image.open(path)
        img.load()
    except (OSError, ValueError) as e:
        fail(f"{path}: cannot read the image ({e})")
    a = np.asarray(img)
    if a.ndim == 3:
        a = a[..., :3].astype(np.float32).mean(axis=2)
        scale = 255.0
    else:
        scale = 65535.0 if a.dtype == np.uint16 or a.max() > 255 else 255.0
    return np.asarray(a, dtype=np.float32) / scale


def read_gt(path):
    """Rows of gt.csv: (image path, centre or None)."""
    base = os.path.dirname(os.path.abspath(path))
    rows = []
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            need = {"image_path", "cx", "cy"}
            if reader.fieldnames is None or not need <= set(reader.fieldnames):
                fail(f"{path}: line 1: expected the columns image_path,cx,cy,major,minor,angle_deg")
            for n, r in enumerate(reader, start=2):
                try:
                    c = None if r["cx"].strip() == "" else (float(r["cx"]), float(r["cy"]))
                except ValueError:
                    fail(f"{path}: line {n}: cx, cy: expected numbers or an empty cx")
                if c is not None and not all(math.isfinite(v) for v in c):
                    fail(f"{path}: line {n}: cx, cy: not finite")
                rows.append((os.path.join(base, r["image_path"]), c, r.get("state") or ""))
    except OSError as e:
        fail(f"{path}: cannot read ({e})")
    if not rows:
        fail(f"{path}: no frames")
    return rows


def dataset_rows(folder):
    """A rendered set's samples (hmdsim dataset): (image path, centre or None, state)."""
    manifest = os.path.join(folder, "manifest.jsonl")
    if not os.path.isfile(manifest):
        fail(f"{folder}: no manifest.jsonl (render it with hmdsim dataset SPEC -o {folder})")
    rows = []
    with open(manifest) as f:
        for line in f:
            m = json.loads(line)
            if m.get("status") != "ok":
                continue
            pupil = m["labels"]["pupil"]
            visibility = pupil["visibility"]
            if pupil["ellipse"] is None or not pupil.get("in_image", False):
                if visibility["mask_pixels"] > 0:
                    continue  # a pupil is seen but has no whole ellipse (docs/labels.md): no label to learn
                rows.append((os.path.join(folder, m["files"]["image"]), None, visibility["state"] or "pupil_hidden"))
                continue
            seen = visibility["state"] not in ("closed", "pupil_hidden") and visibility["visible_fraction"] > 0.0
            c = tuple(pupil["ellipse"]["center_px"]) if seen else None
            rows.append((os.path.join(folder, m["files"]["image"]), c, visibility["state"]))
    if not rows:
        fail(f"{folder}: no rendered samples")
    return rows


class PupilNet(nn.Module):
    """A small encoder-decoder: 96 x 72 grey in, a 48 x 36 heat map and a presence logit out."""

    def __init__(self):
        super().__init__()

        def block(i, o):
            return nn.Sequential(nn.Conv2d(i, o, 3, padding=1), nn.BatchNorm2d(o), nn.ReLU(inplace=True),
                                 nn.Conv2d(o, o, 3, padding=1), nn.BatchNorm2d(o), nn.ReLU(inplace=True))

        self.e1, self.e2, self.e3, self.e4 = block(1, 8), block(8, 16), block(16, 24), block(24, 32)
        self.d3, self.d2 = block(32 + 24, 24), block(24 + 16, 16)
        self.heat = nn.Conv2d(16, 1, 1)
        self.seen = nn.Linear(32, 1)

    def forward(self, x):
        x1 = self.e1(x)                      # 96 x 72
        x2 = self.e2(F.max_pool2d(x1, 2))    # 48 x 36
        x3 = self.e3(F.max_pool2d(x2, 2))    # 24 x 18
        x4 = self.e4(F.max_pool2d(x3, 2))    # 12 x 9
        y = self.d3(torch.cat([F.interpolate(x4, scale_factor=2, mode="bilinear", align_corners=False), x3], 1))
        y = self.d2(torch.cat([F.interpolate(y, scale_factor=2, mode="bilinear", align_corners=False), x2], 1))
        return self.heat(y)[:, 0], self.seen(x4.mean(dim=(2, 3)))[:, 0]


def heat_cells(heat):
    """A heat map's softmax (N x h x w) and its cells' centres along x and y in network-input pixels
    (centres at integers)."""
    n, h, w = heat.shape
    p = F.softmax(heat.reshape(n, -1), dim=1).reshape(n, h, w)
    xs = (torch.arange(w, dtype=heat.dtype) + 0.5) * (IN_W / w) - 0.5
    ys = (torch.arange(h, dtype=heat.dtype) + 0.5) * (IN_H / h) - 0.5
    return p, xs, ys


def expectation(p, xs, ys):
    return torch.stack([(p.sum(1) * xs).sum(1), (p.sum(2) * ys).sum(1)], 1)


def soft_argmax(heat):
    """The heat map's expected position, in network-input pixels (centres at integers)."""
    return expectation(*heat_cells(heat))


def heat_loss(heat, centres):
    """Soft-argmax error (smooth L1, network px) plus the heat map's divergence from a Gaussian of one
    heat cell round the true centre (Jensen-Shannon, as DSNT's regulariser, Nibali et al. 2018): the
    expectation alone can be right with the mass spread anywhere, and spread mass pulls the
    soft-argmax off on frames unlike the training ones."""
    p, xs, ys = heat_cells(heat)
    sigma = xs[1] - xs[0]
    gx = torch.exp(-0.5 * ((xs[None] - centres[:, :1]) / sigma) ** 2)
    gy = torch.exp(-0.5 * ((ys[None] - centres[:, 1:]) / sigma) ** 2)
    q = gy[:, :, None] * gx[:, None, :]
    q = q / q.sum(dim=(1, 2), keepdim=True).clamp_min(1e-12)
    m = 0.5 * (p + q)
    js = 0.5 * ((p * (torch.log(p + 1e-12) - torch.log(m + 1e-12))).sum(dim=(1, 2)) +
                (q * (torch.log(q + 1e-12) - torch.log(m + 1e-12))).sum(dim=(1, 2)))
    return F.smooth_l1_loss(expectation(p, xs, ys), centres) + js.mean()


def standardise(x):
    """Per-image zero mean, unit spread: the exposure of a frame carries no information here."""
    m = x.mean(dim=(1, 2, 3), keepdim=True)
    s = x.std(dim=(1, 2, 3), keepdim=True) + 1e-3
    return (x - m) / s


def resize_frames(frames):
    """Whole frames (list of HxW arrays) -> N x 1 x 72 x 96."""
    return torch.cat([F.interpolate(torch.from_numpy(a)[None, None], size=(IN_H, IN_W), mode="area") for a in frames])


FINE_WIDTH = 0.33  # the refining window's width, a share of the frame's (4:3)


def crop(images, x0, y0, width, height):
    """4:3 windows (top-left x0, y0 and size in frame px, pixel edges) resampled to the input;
    beyond the frame its border is repeated."""
    n, _, h, w = images.shape
    # grid_sample with align_corners=False: normalised -1 ... 1 spans pixel edges 0 ... W.
    gx = x0[:, None] + (torch.arange(IN_W) + 0.5)[None] * (width / IN_W)[:, None]
    gy = y0[:, None] + (torch.arange(IN_H) + 0.5)[None] * (height / IN_H)[:, None]
    grid = torch.stack([(2 * gx / w - 1)[:, None, :].expand(n, IN_H, IN_W),
                        (2 * gy / h - 1)[:, :, None].expand(n, IN_H, IN_W)], dim=3)
    return F.grid_sample(images, grid, mode="bilinear", padding_mode="border", align_corners=False)


def to_window(centres, x0, y0, width, height):
    """Frame px (centres at integers) -> the window's network px."""
    return torch.stack([(centres[:, 0] + 0.5 - x0) * IN_W / width - 0.5, (centres[:, 1] + 0.5 - y0) * IN_H / height - 0.5], 1)


def from_window(c, x0, y0, width, height):
    return torch.stack([(c[:, 0] + 0.5) * width / IN_W + x0 - 0.5, (c[:, 1] + 0.5) * height / IN_H + y0 - 0.5], 1)


def fine_window(centres, w):
    """The refining window round estimated centres in frames w px wide: x0, y0, width, height."""
    width = torch.full((len(centres),), FINE_WIDTH * w)
    height = width * IN_H / IN_W
    return centres[:, 0] + 0.5 - width / 2, centres[:, 1] + 0.5 - height / 2, width, height


def augment(images, centres, seen, gen, fine=False):
    """Random 4:3 crops, resized to the input, with photometric changes. Coarse: 35-100 % of the
    frame's width, holding the pupil; fine: the refining window's size (25-45 % of the width) round
    the pupil, moved by up to a fifth of it. images: N x 1 x H x W (one frame size); centres: N x 2
    frame px. Returns input and centres (network px)."""
    n, _, h, w = images.shape
    if fine:
        width = w * (0.25 + 0.2 * torch.rand(n, generator=gen))
        height = width * IN_H / IN_W
        x0 = centres[:, 0] + 0.5 - width * (0.3 + 0.4 * torch.rand(n, generator=gen))
        y0 = centres[:, 1] + 0.5 - height * (0.3 + 0.4 * torch.rand(n, generator=gen))
    else:
        width = w * (0.35 + 0.65 * torch.rand(n, generator=gen))
        height = width * IN_H / IN_W
        height = torch.minimum(height, torch.full_like(height, float(h)))
        width = height * IN_W / IN_H
        # The crop's top-left corner: the pupil inside it with a margin of 10 %, else anywhere.
        lo_x = torch.clamp(centres[:, 0] - 0.9 * width, min=0.0)
        hi_x = torch.clamp(centres[:, 0] - 0.1 * width, max=w - width)
        lo_y = torch.clamp(centres[:, 1] - 0.9 * height, min=0.0)
        hi_y = torch.clamp(centres[:, 1] - 0.1 * height, max=h - height)
        anywhere = ~seen | (hi_x < lo_x) | (hi_y < lo_y)
        lo_x = torch.where(anywhere, torch.zeros_like(lo_x), lo_x)
        hi_x = torch.where(anywhere, w - width, hi_x)
        lo_y = torch.where(anywhere, torch.zeros_like(lo_y), lo_y)
        hi_y = torch.where(anywhere, h - height, hi_y)
        x0 = lo_x + (hi_x - lo_x) * torch.rand(n, generator=gen)
        y0 = lo_y + (hi_y - lo_y) * torch.rand(n, generator=gen)
    x = crop(images, x0, y0, width, height)
    c = to_window(centres, x0, y0, width, height)
    flip = torch.rand(n, generator=gen) < 0.5
    x = torch.where(flip[:, None, None, None], x.flip(3), x)
    c[:, 0] = torch.where(flip, IN_W - 1 - c[:, 0], c[:, 0])
    gamma = torch.exp(0.5 * (torch.rand(n, generator=gen) - 0.5))[:, None, None, None]
    gain = (0.6 + 0.8 * torch.rand(n, generator=gen))[:, None, None, None]
    x = torch.clamp(x, 0, 1) ** gamma * gain
    blur = torch.rand(n, generator=gen) < 0.3
    kernel = torch.tensor([[1.0, 2.0, 1.0], [2.0, 4.0, 2.0], [1.0, 2.0, 1.0]])[None, None] / 16.0
    x = torch.where(blur[:, None, None, None], F.conv2d(F.pad(x, (1, 1, 1, 1), mode="replicate"), kernel), x)
    x = x + torch.randn(x.shape, generator=gen) * (0.03 * torch.rand(n, generator=gen))[:, None, None, None]
    return standardise(x), c


def load_training(rows):
    """The rendered frames (one size) in memory, their centres and whether a pupil is seen."""
    frames = [read_grey(p) for p, _, _ in rows]
    shape = frames[0].shape
    if any(f.shape != shape for f in frames):
        fail("the rendered set's frames differ in size")
    images = torch.from_numpy(np.stack(frames))[:, None]
    centres = torch.tensor([c if c else (0.0, 0.0) for _, c, _ in rows], dtype=torch.float32)
    seen = torch.tensor([c is not None for _, c, _ in rows])
    return images, centres, seen


def train(args):
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    data = args.data or os.path.splitext(args.out)[0] + "-data"
    if not os.path.isfile(os.path.join(data, "manifest.jsonl")):
        print(f"rendering {args.spec} into {data} (hmdsim dataset; resumable)", file=sys.stderr)
        r = subprocess.run([args.hmdsim, "dataset", args.spec, "-o", data, "--resume", "-q"])
        if r.returncode != 0:
            fail(f"hmdsim dataset {args.spec} failed (exit {r.returncode})")
    rows = dataset_rows(data)
    images, centres, seen = load_training(rows)
    gen = torch.Generator().manual_seed(args.seed)
    coarse, fine = PupilNet(), PupilNet()
    opt = torch.optim.AdamW(list(coarse.parameters()) + list(fine.parameters()), lr=2e-3, weight_decay=1e-4)
    with_pupil = torch.nonzero(seen)[:, 0]
    if len(with_pupil) == 0:
        fail(f"{data}: no sample shows a pupil")
    start, steps = time.monotonic(), 0

    def progress():  # the share of the budget spent, 0 to 1
        return steps / args.steps if args.steps else (time.monotonic() - start) / (60.0 * args.minutes)

    while (done := progress()) < 1.0:
        # The learning rate falls from 2e-3 to 0 over the budget (a cosine): the model written is
        # where the steps settled, not a snapshot of a noisy walk.
        for group in opt.param_groups:
            group["lr"] = 2e-3 * 0.5 * (1.0 + math.cos(math.pi * done))
        # The coarse net on whole-frame crops (pupil or none), the fine one on windows round pupils.
        idx = torch.randint(len(rows), (args.batch,), generator=gen)
        x, c = augment(images[idx], centres[idx], seen[idx], gen)
        heat, logit = coarse(x)
        s = seen[idx]
        loss = F.binary_cross_entropy_with_logits(logit, s.float())
        if s.any():
            loss = loss + heat_loss(heat[s], c[s])
        fidx = with_pupil[torch.randint(len(with_pupil), (args.batch,), generator=gen)]
        x, c = augment(images[fidx], centres[fidx], seen[fidx], gen, fine=True)
        heat, _ = fine(x)
        loss = loss + heat_loss(heat, c)
        opt.zero_grad()
        loss.backward()
        opt.step()
        steps += 1
        if steps % 200 == 0:
            print(f"step {steps}, {time.monotonic() - start:.0f} s, loss {loss.item():.3f}", file=sys.stderr)
    tmp = args.out + ".tmp"
    # What was trained, as JSON text: torch 1.13's weights-only reader takes no float.
    meta = json.dumps({"spec": os.path.abspath(args.spec), "samples": len(rows), "steps": steps, "minutes": args.minutes, "budget_steps": args.steps,
                       "threads": args.threads, "seed": args.seed})
    torch.save({"format": "hmdsim.sim2real-model/2", "coarse": coarse.state_dict(), "fine": fine.state_dict(), "meta": meta},
               tmp)
    os.replace(tmp, args.out)
    print(json.dumps({"model": args.out, "samples": len(rows), "steps": steps, "seconds": time.monotonic() - start}))


def refine(fine, frames, centres):
    """The fine net's centres (N x 2, frame px) in the windows round `centres` of `frames`."""
    windows = [fine_window(centres[i:i + 1], a.shape[1]) for i, a in enumerate(frames)]
    x = torch.cat([crop(torch.from_numpy(a)[None, None], *wnd) for a, wnd in zip(frames, windows)])
    c = soft_argmax(fine(standardise(x))[0])
    return torch.cat([from_window(c[i:i + 1], *wnd) for i, wnd in enumerate(windows)])


def predict(coarse, fine, paths, batch, passes):
    """Per frame: the centre (frame px) and the probability that a pupil is seen, and the time. The
    coarse net places the pupil in the whole frame, the fine one in a window round that place, then
    `passes` − 1 more times in the window round its own last answer."""
    centres, probs = [], []
    start = time.monotonic()
    with torch.no_grad():
        for k in range(0, len(paths), batch):
            frames = [read_grey(p) for p in paths[k:k + batch]]
            heat, logit = coarse(standardise(resize_frames(frames)))
            # The whole frame is the coarse net's window.
            zero = torch.zeros(len(frames))
            c = from_window(soft_argmax(heat), zero, zero, torch.tensor([float(a.shape[1]) for a in frames]),
                            torch.tensor([float(a.shape[0]) for a in frames]))
            for _ in range(passes):
                c = refine(fine, frames, c)
            centres.extend(tuple(row) for row in c.tolist())
            probs.extend(torch.sigmoid(logit).tolist())
    return centres, probs, time.monotonic() - start


def evaluate(args):
    torch.set_num_threads(args.threads)
    try:
        # weights_only: a model file is untrusted input, and a full pickle could run code.
        saved = torch.load(args.model, weights_only=True)
    except Exception as e:  # torch.load raises many kinds (pickle, zip, OS errors)
        fail(f"{args.model}: cannot read the model ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})")
    if not isinstance(saved, dict) or saved.get("format") != "hmdsim.sim2real-model/2":
        fail(f"{args.model}: not a sim2real model (format hmdsim.sim2real-model/2)")
    coarse, fine = PupilNet(), PupilNet()
    coarse.load_state_dict(saved["coarse"])
    fine.load_state_dict(saved["fine"])
    coarse.eval()
    fine.eval()
    rows = read_gt(args.gt)
    centres, probs, seconds = predict(coarse, fine, [p for p, _, _ in rows], args.batch, args.passes)
    errors, deltas, none_right, nones = [], [], 0, 0
    for (_, truth, _), c, p in zip(rows, centres, probs):
        if truth is None:
            nones += 1
            none_right += p < 0.5
        else:
            errors.append(math.hypot(c[0] - truth[0], c[1] - truth[1]) if p >= 0.5 else math.inf)
            if errors[-1] <= 5.0:
                deltas.append((c[0] - truth[0], c[1] - truth[1]))
    e = np.array(errors) if errors else np.array([math.inf])
    found = e[np.isfinite(e)]
    within5 = e[e <= 5.0]
    # Within 5 px, the error split into its mean (an offset the whole set shares: a convention or a
    # bias) and the spread round it (median distance from that offset).
    d = np.array(deltas).reshape(-1, 2)
    offset = d.mean(axis=0) if len(d) else None
    report = {"gt": args.gt, "model": args.model, "frames": len(rows), "with_pupil": len(errors),
              "det_2px": float((e <= 2).mean()), "det_5px": float((e <= 5).mean()), "det_10px": float((e <= 10).mean()),
              "mean_error_px": float(found.mean()) if len(found) else None,
              "median_error_px": float(np.median(found)) if len(found) else None,
              "mean_error_within_5px": float(within5.mean()) if len(within5) else None,
              "offset_within_5px": offset.tolist() if offset is not None else None,
              "spread_within_5px": float(np.median(np.hypot(*(d - offset).T))) if offset is not None else None,
              "no_pupil_frames": nones, "no_pupil_right": (none_right / nones) if nones else None,
              "ms_per_frame": 1000.0 * seconds / len(rows)}
    if args.json:
        print(json.dumps(report, indent=1))
        return
    print(f"{args.gt}: {len(rows)} frames, {len(errors)} with a pupil")
    fmt = lambda v: "-" if v is None else f"{v:.2f}"
    print(f"det@2px {100 * report['det_2px']:.1f} %, det@5px {100 * report['det_5px']:.1f} %, "
          f"det@10px {100 * report['det_10px']:.1f} %; mean error {fmt(report['mean_error_px'])} px "
          f"(median {fmt(report['median_error_px'])}, within 5 px {fmt(report['mean_error_within_5px'])})")
    if offset is not None:
        print(f"within 5 px: mean offset (detected - true) {offset[0]:+.2f}, {offset[1]:+.2f} px; "
              f"median spread round it {report['spread_within_5px']:.2f} px")
    if nones:
        print(f"no pupil: {none_right} of {nones} answered so")
    print(f"{report['ms_per_frame']:.2f} ms a frame ({args.threads} threads, reading included)")


def write_gt(args):
    rows = dataset_rows(args.dataset)
    tmp = args.output + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["image_path", "cx", "cy", "major", "minor", "angle_deg", "state"])
        base = os.path.dirname(os.path.abspath(args.output))
        for p, c, state in rows:
            rel = os.path.relpath(p, base)
            w.writerow([rel, "", "", "", "", "", state] if c is None else [rel, f"{c[0]:.4f}", f"{c[1]:.4f}", "", "", "", state])
    os.replace(tmp, args.output)
    print(f"wrote {args.output}: {len(rows)} frames")


class OneLineParser(argparse.ArgumentParser):
    """argparse, with its usage errors as sim2real's one line (--help still prints the usage)."""

    def error(self, message):
        fail(f"{self.prog}: {message}")


def main():
    ap = OneLineParser(prog="sim2real.py", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    t = sub.add_parser("train")
    t.add_argument("--spec", required=True)
    budget = t.add_mutually_exclusive_group(required=True)
    budget.add_argument("--minutes", type=float, help="train for this long")
    budget.add_argument("--steps", type=int, help="train for this many steps (the same work at any load)")
    t.add_argument("--out", required=True)
    t.add_argument("--data", help="the rendered set (default: OUT's name + -data; rendered when missing)")
    t.add_argument("--hmdsim", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../build/hmdsim"))
    t.add_argument("--threads", type=int, default=2)
    t.add_argument("--batch", type=int, default=32)
    t.add_argument("--seed", type=int, default=1)
    e = sub.add_parser("eval")
    e.add_argument("--model", required=True)
    e.add_argument("--gt", required=True)
    e.add_argument("--json", action="store_true")
    e.add_argument("--threads", type=int, default=2)
    e.add_argument("--batch", type=int, default=64)
    e.add_argument("--passes", type=int, default=2, help="fine-network passes, each round the last answer (2)")
    g = sub.add_parser("gt")
    g.add_argument("--dataset", required=True)
    g.add_argument("-o", dest="output", required=True)
    args = ap.parse_args()
    if args.command == "train":
        if args.minutes is not None and not (args.minutes > 0 and math.isfinite(args.minutes)):
            fail(f"--minutes: expected a positive number, got {args.minutes}")
        if args.steps is not None and args.steps < 1:
            fail(f"--steps: expected a positive whole number, got {args.steps}")
        if args.threads < 1 or args.batch < 1:
            fail("--threads, --batch: expected positive whole numbers")
        train(args)
    elif args.command == "eval":
        if args.threads < 1 or args.batch < 1 or args.passes < 1:
            fail("--threads, --batch, --passes: expected positive whole numbers")
        evaluate(args)
    else:
        write_gt(args)


if __name__ == "__main__":
    main()
