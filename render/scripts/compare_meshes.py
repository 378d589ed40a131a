#!/usr/bin/env python3
"""Forward agreement with Mitsuba 3 on the triangle-mesh scenes (render/scenes/bunny_room.xml
with face normals, with smooth shading, with a smooth low-poly Suzanne in place of the bunny;
render/scenes/mesh_light.xml): relative RMSE and relative mean difference of isopath's
image against Mitsuba's.

Needs `pip install mitsuba numpy` and the isopath `render` binary
(`cargo build --release -p isopath-examples --bin render`). Not part of CI:

    python3 render/scripts/compare_meshes.py --render target/release/render [--spp 1024 --res 128]

Both renderers render each scene once at --spp samples; Mitsuba in `llvm_ad_rgb`
(same colour model as isopath). The references are written next to isopath's images in
--out (EXR). The relative RMSE, sqrt(mean((iso − mi)²)) / mean(mi) over all pixels and
channels, includes both renderers' Monte Carlo noise: the script also reports the
RMSE between two Mitsuba renders of different seeds (`noise floor`), which the
isopath–Mitsuba RMSE should match when the images agree in expectation.
"""
import argparse
import os
import subprocess

import numpy as np
import mitsuba as mi

# The LLVM variant by default; MI_VARIANT=scalar_rgb where Dr.Jit's LLVM back end fails
# on the machine's libLLVM (same colour model, same results, slower).
mi.set_variant(os.environ.get("MI_VARIANT", "llvm_ad_rgb"))

HERE = os.path.dirname(os.path.abspath(__file__))
SCENES = os.path.join(HERE, "..", "scenes")


def rel_rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.mean(b))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--render", default=os.path.join(HERE, "..", "..", "target", "release", "render"))
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--res", type=int, default=128)
    ap.add_argument("--out", default="out/compare_meshes")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    cases = [
        ("bunny_room.xml", "bunny_room", {}),
        # Smooth shading with the files' vertex normals: the bunny, and a coarse Suzanne
        # (500 vertices: shading and face normals far apart) filling the frame.
        ("bunny_room.xml", "bunny_smooth", {"face_normals": "false"}),
        ("smooth_mesh.xml", "suzanne_smooth", {}),
        ("mesh_light.xml", "mesh_light", {}),
    ]
    for name, label, extra in cases:
        path = os.path.join(SCENES, name)
        scene = mi.load_file(path, spp=args.spp, res=args.res, **extra)
        ref = np.array(mi.render(scene, seed=1))[..., :3]
        ref2 = np.array(mi.render(scene, seed=2))[..., :3]
        stem = os.path.join(args.out, label)
        mi.Bitmap(ref).write(stem + "_mitsuba.exr")
        iso_path = stem + "_isopath.exr"
        defines = [a for k, v in extra.items() for a in ("-D", f"{k}={v}")]
        subprocess.run([args.render, path, "--spp", str(args.spp), "--seed", "3", "-D", f"res={args.res}", *defines, "-o", iso_path],
                       check=True, stderr=subprocess.DEVNULL)
        iso = np.array(mi.Bitmap(iso_path))[..., :3]
        mean_diff = (iso.mean() - ref.mean()) / ref.mean()
        print(f"{label:<16} mean mitsuba {ref.mean():.5f} isopath {iso.mean():.5f} ({100 * mean_diff:+.2f}%)  "
              f"relative RMSE {rel_rmse(iso, ref):.4f}  noise floor (mitsuba vs mitsuba) {rel_rmse(ref2, ref):.4f}")
        if extra.get("face_normals", "true") == "false" or label == "suzanne_smooth":
            # What the comparison would show if isopath ignored the vertex normals.
            flat_path = stem + "_isopath_faceted.exr"
            subprocess.run([args.render, path, "--spp", str(args.spp), "--seed", "3", "-D", f"res={args.res}",
                            *defines, "-D", "face_normals=true", "-o", flat_path], check=True, stderr=subprocess.DEVNULL)
            flat = np.array(mi.Bitmap(flat_path))[..., :3]
            print(f"{'':<16} isopath with face normals instead: relative RMSE {rel_rmse(flat, ref):.4f}")


if __name__ == "__main__":
    main()
