"""What the Python layer adds over the Rust calls: a 128² render and the gradient of a
64³ grid, timed from Python (wall clock around the call) against the time the Rust call
itself took (Scene.last_seconds), as the median of several runs.

    python python/examples/overhead.py
"""

import pathlib
import statistics
import time

import numpy as np

import isopath

ROOT = pathlib.Path(__file__).resolve().parents[2]


def timed(call, scene, runs=5):
    walls, rusts = [], []
    for _ in range(runs):
        t = time.perf_counter()
        call()
        walls.append(time.perf_counter() - t)
        rusts.append(scene.last_seconds)
    return statistics.median(walls), statistics.median(rusts)


def main():
    scene = isopath.load(ROOT / "examples/scenes/sphere_floor_grid.xml", res=128)
    image = scene.render(spp=16, seed=0)
    adjoint = (2.0 * (image - 0.9 * image) / image.size).astype(np.float32)
    rows = [
        ("render 128², 16 spp", lambda: scene.render(spp=16, seed=1)),
        ("gradient of the 64³ grid, 128², 4 spp", lambda: scene.gradient(adjoint, params=["ball.grid"], spp=4, seed=2)),
    ]
    for name, call in rows:
        wall, rust = timed(call, scene)
        print(f"{name:<40} Python {wall * 1e3:8.1f} ms  Rust {rust * 1e3:8.1f} ms  added {1e3 * (wall - rust):6.2f} ms ({100 * (wall - rust) / rust:.2f}%)")


if __name__ == "__main__":
    main()
