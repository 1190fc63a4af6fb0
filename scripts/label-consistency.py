#!/usr/bin/python3
"""How steady a recording's pupil labels are from frame to frame (docs/tracking.md, "Real frames").

Reads a gt.csv (image_path,cx,cy,major,minor,angle_deg[,state]; rows in recording order) and prints,
per state, how many labelled frames carry exactly their neighbour's label (a held or copied
annotation) and how many have a full major axis more than 10 % from a labelled neighbour's (a pupil
does not change its size by a tenth between two frames at video rates). With a results file from
`hmdsim track` (JSON lines) it also counts those among the frames the tracker misses by more than
5 px or leaves without an ellipse.

Usage: label-consistency.py GT.csv [RESULTS.jsonl]
"""
import csv
import json
import math
import sys


def main(argv):
    if len(argv) not in (2, 3):
        sys.exit(__doc__.strip().splitlines()[-1])
    try:
        with open(argv[1], newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        sys.exit(f"{argv[1]}: {e.strerror}")
    if not rows or "cx" not in rows[0] or "major" not in rows[0]:
        sys.exit(f"{argv[1]}: not a gt.csv (needs the columns image_path,cx,cy,major,minor,angle_deg)")

    def label(r):
        return (r["cx"], r["cy"], r["major"], r["minor"])

    def copied(i):
        return any(0 <= j < len(rows) and rows[j]["cx"] and label(rows[j]) == label(rows[i]) for j in (i - 1, i + 1))

    def jumps(i):
        try:
            major = float(rows[i]["major"])
        except ValueError:
            return False
        for j in (i - 1, i + 1):
            if 0 <= j < len(rows) and rows[j]["major"]:
                if abs(float(rows[j]["major"]) / major - 1.0) > 0.1:
                    return True
        return False

    missed = None
    if len(argv) == 3:
        results = {}
        try:
            with open(argv[2]) as f:
                for line in f:
                    j = json.loads(line)
                    results[j["image"]] = j
        except (OSError, ValueError, KeyError) as e:
            sys.exit(f"{argv[2]}: not a results file ({e})")
        missed = set()
        for i, r in enumerate(rows):
            if not r["cx"]:
                continue
            j = results.get(r["image_path"])
            e = j.get("ellipse") if j else None
            if not e or math.hypot(e["center_px"][0] - float(r["cx"]), e["center_px"][1] - float(r["cy"])) > 5.0:
                missed.add(i)
    states = {}
    for i, r in enumerate(rows):
        if r["cx"]:
            states.setdefault(r.get("state") or "labelled", []).append(i)
    print("state               frames  copied  size jump >10%" + ("  missed (copied, jump)" if missed is not None else ""))
    for state, index in states.items():
        line = f"{state:<18}  {len(index):6d}  {sum(map(copied, index)):6d}  {sum(map(jumps, index)):14d}"
        if missed is not None:
            m = [i for i in index if i in missed]
            line += f"  {len(m):6d} ({sum(map(copied, m))}, {sum(map(jumps, m))})"
        print(line)


if __name__ == "__main__":
    main(sys.argv)
