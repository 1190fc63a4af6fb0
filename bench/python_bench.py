"""Rendering through Python against the CLI (docs/python.md, "Speed"): the cost per image of
`Scene.render` over `hmdsim render` (the same scene, spp and threads; the CLI also writes its
files, which is what a user would otherwise run), and the speed-up of 2 worker processes over 1.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_bench.py build/hmdsim scenes/stengel2015.json [N]
"""
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time

import hmdsim


def render_python(scene_file, indices, threads):
    scene = hmdsim.Scene(scene_file)
    for k in indices:
        scene.render(spp=1, seed=k + 1, threads=threads)


def main():
    cli, scene_file = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 8
    out = tempfile.mkdtemp()
    # Warm both (file cache, first-touch allocation).
    subprocess.run([cli, "render", scene_file, "-o", out, "--spp", "1", "--no-exr"], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    render_python(scene_file, [0], 0)

    t = time.perf_counter()
    for k in range(n):
        subprocess.run([cli, "render", scene_file, "-o", out, "--spp", "1", "--seed", str(k + 1), "--no-exr"], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cli_s = (time.perf_counter() - t) / n
    t = time.perf_counter()
    render_python(scene_file, range(n), 0)
    py_s = (time.perf_counter() - t) / n
    print(f"per image, every core: CLI {cli_s * 1e3:.1f} ms, Python {py_s * 1e3:.1f} ms, "
          f"Python / CLI = {py_s / cli_s:.3f}")

    def in_workers(workers):  # as a DataLoader runs them: fresh processes, each loading the scene
        t = time.perf_counter()
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            pool.starmap(render_python, [(scene_file, range(w, n, workers), 1) for w in range(workers)])
        return time.perf_counter() - t

    one, two = in_workers(1), in_workers(2)
    print(f"{n} images, one render thread a worker process: 1 worker {one:.2f} s, 2 workers {two:.2f} s, "
          f"speed-up {one / two:.2f}x on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
