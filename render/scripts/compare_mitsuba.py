#!/usr/bin/env python3
"""Render isopath's comparison scenes in Mitsuba 3 and in isopath and compare them.

Needs `pip install mitsuba numpy` and the isopath `render` binary
(`cargo build --release -p isopath-examples --bin render`). Not part of CI (Mitsuba is
not installed there); run by hand after changing BSDFs, emitters, cameras or filters:

    python3 render/scripts/compare_mitsuba.py --render target/release/render

Each scene is rendered K times with different seeds by each renderer; the image is cut
into 4×4 regions and for each region z = (mean_iso − mean_mi)/√(se_iso² + se_mi²) with
standard errors from the spread of the K renders. With K = 6 (t-distribution, 10
degrees of freedom) |z| > 4.6 has probability ≈ 1e-3 per region: a row is flagged when
any region exceeds it. Mitsuba renders in `scalar_rgb` (same colour model as isopath).
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile

import numpy as np
import mitsuba as mi

mi.set_variant("scalar_rgb")

HERE = os.path.dirname(os.path.abspath(__file__))
SCENES = os.path.join(HERE, "..", "scenes")


def write_vol(path, grid):
    """Mitsuba .vol: 'VOL' v3, encoding 1 (float32), res x y z, 1 channel, bbox, data x fastest."""
    nz, ny, nx = grid.shape
    with open(path, "wb") as f:
        f.write(b"VOL" + bytes([3]))
        np.array([1, nx, ny, nz, 1], "<i4").tofile(f)
        np.array([0, 0, 0, 1, 1, 1], "<f4").tofile(f)
        grid.astype("<f4").tofile(f)


def make_assets(d):
    n = 48
    u = (np.arange(n) / (n - 1))
    z, y, x = np.meshgrid(u, u, u, indexing="ij")
    # Torus around the z axis, centre (0.5, 0.5, 0.25) of the unit cube, R = 0.3, r = 0.12.
    q = np.sqrt((x - 0.5) ** 2 + (y - 0.5) ** 2) - 0.3
    write_vol(os.path.join(d, "torus.vol"), np.sqrt(q * q + (z - 0.25) ** 2) - 0.12)
    h, w = 32, 64
    t = (np.arange(h)[:, None] + 0.5) / h
    p = (np.arange(w)[None, :] + 0.5) / w
    sky = np.zeros((h, w, 3), np.float32)
    sky[..., 0] = 0.3 + 1.2 * (1 - t) + 0.0 * p
    sky[..., 1] = 0.4 + 0.8 * (1 - t)
    sky[..., 2] = 0.6 + 0.9 * (1 - t) * (0.5 + 0.5 * np.cos(2 * np.pi * p))
    sky[3:6, 40:44, :] = 40.0  # a small bright sun
    mi.Bitmap(sky).write(os.path.join(d, "sky.exr"))


def mitsuba_xml(path, d):
    """Copy a scene for Mitsuba: drop isopath-only properties."""
    text = open(path).read()
    text = re.sub(r'\s*<string name="interpolation"[^>]*/>', "", text)
    text = text.replace('<default name="interpolation" value="linear"/>', "")
    out = os.path.join(d, "mi_" + os.path.basename(path))
    open(out, "w").write(text)
    return out


def regions(img, k=4):
    h, w = img.shape[:2]
    lum = img[..., :3].mean(axis=2)
    return np.array([lum[i * h // k:(i + 1) * h // k, j * w // k:(j + 1) * w // k].mean() for i in range(k) for j in range(k)])


def run(args, name, params, iso_params=None):
    d = args.tmp
    # Copy next to the assets so relative file names resolve for both renderers.
    text = open(os.path.join(SCENES, name)).read()
    if params.get("integrator") == "direct":
        text = re.sub(r'\s*<integer name="max_depth"[^>]*/>', "", text)
    src = os.path.join(d, name.replace(".xml", "_" + "_".join(f"{k}{v}" for k, v in params.items()) + ".xml"))
    open(src, "w").write(text)
    mi_path = mitsuba_xml(src, d)
    iso_params = dict(params, **(iso_params or {}))
    mi_params = {k: v for k, v in params.items() if k != "interpolation"}
    a, b = [], []
    for s in range(args.k):
        scene = mi.load_file(mi_path, spp=args.spp, **mi_params)
        a.append(regions(np.array(mi.render(scene, seed=1000 + s))))
        out = os.path.join(d, f"iso_{s}.exr")
        cmd = [args.render, src, "--spp", str(args.spp), "--seed", str(2000 + s), "-o", out]
        for k, v in iso_params.items():
            cmd += ["-D", f"{k}={v}"]
        subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
        b.append(regions(np.array(mi.Bitmap(out))))
    a, b = np.array(a), np.array(b)
    ma, mb = a.mean(0), b.mean(0)
    se = np.sqrt(a.var(0, ddof=1) / args.k + b.var(0, ddof=1) / args.k) + 1e-12
    z = (mb - ma) / se
    rel = (mb.mean() - ma.mean()) / ma.mean()
    flag = "FLAG" if np.abs(z).max() > 4.6 else "ok"
    label = name + " " + " ".join(f"{k}={v}" for k, v in iso_params.items() if k != "spp")
    print(f"{label:<45} mean mitsuba {ma.mean():.5f} isopath {mb.mean():.5f} ({100 * rel:+.2f}%)  max|z| {np.abs(z).max():.2f}  {flag}")
    return flag == "ok"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--render", default=os.path.join(HERE, "..", "..", "target", "release", "render"))
    ap.add_argument("--spp", type=int, default=128)
    ap.add_argument("--k", type=int, default=6)
    args = ap.parse_args()
    args.tmp = tempfile.mkdtemp(prefix="isopath-mitsuba-")
    make_assets(args.tmp)
    ok = True
    ok &= run(args, "sphere_floor.xml", {})
    ok &= run(args, "materials.xml", {})
    ok &= run(args, "materials.xml", {}, {"integrator": "bdpt"})
    ok &= run(args, "materials.xml", {"integrator": "direct"})
    ok &= run(args, "envmap.xml", {})
    ok &= run(args, "envmap.xml", {}, {"integrator": "bdpt"})
    ok &= run(args, "sdfgrid.xml", {})
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
