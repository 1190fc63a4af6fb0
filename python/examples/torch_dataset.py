"""Rendered eye-camera frames on the fly for PyTorch: an IterableDataset whose workers render.

Each worker process loads the scene once and renders its share of random gazes and pupil sizes
(one render thread each, so that N workers use N cores), yielding the frame as a float tensor in
[0, 1] and the labelled pupil centre (px, NaN when the labels have none).

    PYTHONPATH=build/python /usr/bin/python3 python/examples/torch_dataset.py scenes/stengel2015.json
"""
import math
import sys

import numpy as np
import torch
from torch.utils.data import DataLoader, IterableDataset, get_worker_info

import hmdsim


class RenderedEyes(IterableDataset):
    def __init__(self, scene_file, count, seed=1, spp=1):
        super().__init__()
        self.scene_file, self.count, self.seed, self.spp = scene_file, count, seed, spp

    def __iter__(self):
        info = get_worker_info()
        worker, workers = (info.id, info.num_workers) if info else (0, 1)
        scene = hmdsim.Scene(self.scene_file)
        for k in range(worker, self.count, workers):  # sample k is the same whichever worker draws it
            rng = np.random.default_rng([self.seed, k])
            scene.eye.yaw_deg = float(rng.uniform(-20, 20))
            scene.eye.pitch_deg = float(rng.uniform(-15, 15))
            scene.eye.pupil_diameter_mm = float(rng.uniform(2, 7))
            frame = scene.render(spp=self.spp, seed=self.seed * 1000003 + k, threads=1)
            image = torch.from_numpy(frame["image"].astype(np.float32) / ((1 << frame["bits"]) - 1))
            ellipse = frame["labels"]["pupil"].get("ellipse")
            centre = ellipse["center_px"] if ellipse else [math.nan, math.nan]
            yield image, torch.tensor(centre, dtype=torch.float32)


def main():
    scene = sys.argv[1] if len(sys.argv) > 1 else "scenes/stengel2015.json"
    loader = DataLoader(RenderedEyes(scene, count=8), batch_size=4, num_workers=2)
    for images, centres in loader:
        print("batch", tuple(images.shape), "pupil centres", centres.tolist())


if __name__ == "__main__":
    main()
