#!/usr/bin/env python3
"""isopath's mesh benchmark (examples/src/bin/mesh_bench.rs) side by side with Mitsuba 3
(`llvm_ad_rgb`) on the same scene files, in the same run.

    cargo build --release -p isopath-examples --bin mesh_bench
    python3 render/scripts/mesh_bench.py [--bench target/release/mesh_bench] [--levels 4 --res 256 --spp 16]

Mitsuba's figures exclude JIT compilation: each measurement runs twice and the second
run is timed. Figures per wall second and per CPU second (all threads: what does not
depend on the machine's other load). Primary rays: one ray per pixel centre (sensor.sample_ray) traced with
scene.ray_intersect; samples: mi.render with the scene's `path` integrator.
"""
import argparse
import os
import re
import subprocess
import time

import drjit as dr
import mitsuba as mi

mi.set_variant("llvm_ad_rgb")

HERE = os.path.dirname(os.path.abspath(__file__))


def timed(f):
    """(wall, CPU) seconds of the second of two runs (the first compiles the kernels)."""
    f()
    t, c = time.perf_counter(), time.process_time()
    f()
    return time.perf_counter() - t, time.process_time() - c


def mitsuba(xml, res, spp):
    t = time.perf_counter()
    scene = mi.load_file(xml, res=res, spp=spp)
    load = time.perf_counter() - t
    sensor = scene.sensors()[0]
    n = res * res
    idx = dr.arange(mi.UInt32, n)
    pos = mi.Point2f((mi.Float(idx % res) + 0.5) / res, (mi.Float(idx // res) + 0.5) / res)

    def primary():
        ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5))
        si = scene.ray_intersect(ray)
        dr.eval(si.t)
        dr.sync_thread()

    rays = [n / x for x in timed(primary)]

    def full():
        img = mi.render(scene, spp=spp)
        dr.eval(img)
        dr.sync_thread()

    sps = [n * spp / x for x in timed(full)]
    return load, rays, sps


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", default=os.path.join(HERE, "..", "..", "target", "release", "mesh_bench"))
    ap.add_argument("--levels", type=int, default=4)
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--out", default="out/mesh_bench")
    args = ap.parse_args()
    out = subprocess.run([args.bench, "--levels", str(args.levels), "--res", str(args.res), "--spp", str(args.spp), "-o", args.out],
                         check=True, capture_output=True, text=True).stdout
    print(out, end="")
    for line in out.splitlines():
        kv = dict(re.findall(r"(\w+)=(\S+)", line))
        if "scene" not in kv:
            continue
        load, rays, sps = mitsuba(kv["xml"], args.res, args.spp)
        for what, key, mi_v in [("primary rays", "primary_rays", rays), ("path samples", "path_samples", sps)]:
            for i, per in enumerate(["s", "cpu_s"]):
                iso = float(kv[f"{key}_per_{per}"])
                print(f"{kv['scene']:<6} {what}/{per:<6} isopath {iso / 1e6:8.3f} M  mitsuba {mi_v[i] / 1e6:8.3f} M  (isopath/mitsuba {iso / mi_v[i]:.2f})")
        print(f"{kv['scene']:<6} scene load s    isopath {float(kv['load_seconds']):7.2f}    mitsuba {load:7.2f}")


if __name__ == "__main__":
    main()
