#!/usr/bin/env python3
"""Compare isopath's textures and materials with Mitsuba 3 on render/scenes/glass_gold.xml.

Needs `pip install mitsuba numpy` and the isopath `render` binary (e.g.
`cargo build --release -p isopath-examples --bin render`). Not part of CI; run by hand:

    python3 render/scripts/compare_materials.py --render target/release/render

Renders the scene with both renderers (`path`, and isopath's `bdpt`) at --spp samples
and prints, per integrator, the mean difference (mean_iso − mean_mi)/mean_mi and the
relative RMSE ‖iso − mi‖₂/‖mi‖₂ over all pixels and channels, next to the same RMSE
between two Mitsuba renders with different seeds (the noise floor: a correct
renderer's RMSE is ≈ √2 times below it… up to it, for equal spp).

`--conductors` prints the Rust table of named conductors
(render/src/bsdf/conductor_materials.rs) from Mitsuba's own values instead.
"""
import argparse
import os
import subprocess
import tempfile

import numpy as np
import mitsuba as mi

mi.set_variant("scalar_rgb")

HERE = os.path.dirname(os.path.abspath(__file__))
SCENE = os.path.join(HERE, "..", "scenes", "glass_gold.xml")
CONDUCTORS = ["a-C", "Ag", "Al", "AlAs", "AlSb", "Au", "Be", "Cr", "CsI", "Cu", "Cu2O", "CuO", "d-C", "Hg", "HgTe", "Ir", "K",
              "Li", "MgO", "Mo", "Na_palik", "Nb", "Ni_palik", "Rh", "Se", "SiC", "SnTe", "Ta", "Te", "ThF4", "TiC", "TiN",
              "TiO2", "VC", "V_palik", "VN", "W"]


def conductor_table():
    fmt = lambda v: ", ".join("%.6g" % x if x != 0 else "0.0" for x in v)
    for m in CONDUCTORS:
        p = mi.traverse(mi.load_dict({"type": "conductor", "material": m}))
        print('    ("%s", [%s], [%s]),' % (m, fmt(list(p["eta.value"])), fmt(list(p["k.value"]))))


def mitsuba(spp, seed):
    scene = mi.load_file(SCENE, spp=spp)
    return np.array(mi.render(scene, seed=seed))[..., :3].astype(np.float64)


def isopath(args, integrator, seed):
    out = os.path.join(args.tmp, f"iso_{integrator}.exr")
    cmd = [args.render, SCENE, "--spp", str(args.spp), "--seed", str(seed), "-o", out, "-D", f"integrator={integrator}"]
    subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
    return np.array(mi.Bitmap(out))[..., :3].astype(np.float64)


def report(label, img, ref):
    mean_diff = (img.mean() - ref.mean()) / ref.mean()
    rel_rmse = np.sqrt(((img - ref) ** 2).mean()) / np.sqrt((ref ** 2).mean())
    print(f"{label:<28} mean {img.mean():.5f} vs {ref.mean():.5f} ({100 * mean_diff:+.2f}%)  relative RMSE {rel_rmse:.4f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--render", default=os.path.join(HERE, "..", "..", "target", "release", "render"))
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--conductors", action="store_true")
    args = ap.parse_args()
    if args.conductors:
        conductor_table()
        return
    args.tmp = tempfile.mkdtemp(prefix="isopath-materials-")
    ref = mitsuba(args.spp, 1)
    report("mitsuba seed 2 (noise)", mitsuba(args.spp, 2), ref)
    for integrator in ["path", "bdpt"]:
        report(f"isopath {integrator}", isopath(args, integrator, 7), ref)


if __name__ == "__main__":
    main()
