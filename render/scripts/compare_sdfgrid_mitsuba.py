#!/usr/bin/env python3
"""Compare isopath's readings of a Mitsuba `sdfgrid` with Mitsuba's own (trilinear) surface.

Needs Mitsuba 3 (`pip install mitsuba numpy`) and isopath's `mesh_to_vol`, `render` and
`derivative` binaries (`cargo build --release -p isopath-examples`). Not part of CI; run
by hand after changing grid evaluation or the scene loader's `sdfgrid`:

    python3 render/scripts/compare_sdfgrid_mitsuba.py --bin target/release --res 64

The bunny (data/meshes/bunny.obj) becomes an N³ `.vol` through isopath's `mesh_to_vol`
(its ears are a few voxels thick). The same scene — a white environment, the bunny in
front of it — is rendered by Mitsuba (`scalar_rgb`, its only `sdfgrid`: trilinear) and
by isopath with `interpolation` = `linear`, `cubic_interpolating` and `cubic`, as

* a mask (reflectance 0: black object on white), which compares the silhouettes (as
  coverage 1 − image, so that errors are relative to the object);
* a shaded image (reflectance 0.5, path depth 3), which adds the normals;
* the derivative along a translation in x: isopath's estimator (not for `linear`,
  which isopath refuses to differentiate) against Mitsuba's central difference.

Printed per mode: relative RMSE ‖a − b‖/‖b‖ against Mitsuba and the mean difference
(a − b: positive = brighter, or for coverage larger, than Mitsuba); the row "Mitsuba,
other seed" is the noise floor.
"""
import argparse
import os
import subprocess
import tempfile

import numpy as np
import mitsuba as mi

mi.set_variant("scalar_rgb")

HERE = os.path.dirname(os.path.abspath(__file__))
BUNNY = os.path.join(HERE, "..", "..", "data", "meshes", "bunny.obj")

SCENE = """<scene version="3.0.0">
    <default name="tx" value="0"/>
    <default name="rho" value="0.5"/>
    <default name="spp" value="64"/>
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="32"/>
        <transform name="to_world"><lookat origin="0.5, 0.62, 2.5" target="0.5, 0.45, 0.5" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="{res}"/><integer name="height" value="{res}"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="constant"><rgb name="radiance" value="1, 1, 1"/></emitter>
    <shape type="sdfgrid" id="bunny">
        <string name="filename" value="{vol}"/>
        {interp}
        <transform name="to_world"><translate x="$tx"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="$rho"/></bsdf>
    </shape>
</scene>
"""


def read_exr(path):
    return np.array(mi.Bitmap(path).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False), dtype=np.float64)


def mitsuba(xml, spp, seed, **params):
    scene = mi.load_file(xml, spp=str(spp), **{k: str(v) for k, v in params.items()})
    return np.array(mi.render(scene, seed=seed, spp=spp), dtype=np.float64)[..., :3]


def isopath(binary, xml, spp, seed, out, **params):
    defines = [a for k, v in params.items() for a in ("-D", f"{k}={v}")]
    subprocess.run([os.path.join(binary, "render"), xml, "--spp", str(spp), "--seed", str(seed), "-o", out] + defines, check=True, capture_output=True)
    return read_exr(out)


def stats(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b), float(np.mean(a - b))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release", help="folder of isopath's binaries")
    ap.add_argument("--res", type=int, default=64, help="grid resolution N")
    ap.add_argument("--image", type=int, default=64, help="image width and height")
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--fd", type=float, default=2e-3, help="Mitsuba's finite-difference step")
    ap.add_argument("--fd-spp", type=int, default=1024)
    ap.add_argument("--keep", help="folder to keep the .vol, scenes and images in")
    a = ap.parse_args()
    d = a.keep or tempfile.mkdtemp()
    os.makedirs(d, exist_ok=True)
    vol = os.path.join(d, f"bunny{a.res}.vol")
    subprocess.run([os.path.join(a.bin, "mesh_to_vol"), BUNNY, vol, "--res", str(a.res)], check=True, capture_output=True)
    modes = ["linear", "cubic_interpolating", "cubic"]
    xml = {}
    for m in ["mitsuba"] + modes:
        interp = "" if m == "mitsuba" else f'<string name="interpolation" value="{m}"/>'
        xml[m] = os.path.join(d, f"{m}.xml")
        with open(xml[m], "w") as f:
            f.write(SCENE.format(res=a.image, vol=vol, interp=interp))
    print(f"bunny {a.res}³, {a.image}² image")
    for what, rho in [("mask", 0.0), ("shaded", 0.5)]:
        ref = mitsuba(xml["mitsuba"], a.spp, 1, rho=rho)
        mi.Bitmap(ref.astype(np.float32)).write(os.path.join(d, f"mitsuba_{what}.exr"))
        # The mask as coverage (1 − image): its errors relative to the object, not the background.
        view = (lambda x: 1.0 - x) if what == "mask" else (lambda x: x)
        r, mean = stats(view(mitsuba(xml["mitsuba"], a.spp, 7, rho=rho)), view(ref))
        print(f"  {what:7s} {'Mitsuba, other seed':20s} relative RMSE {r:.4f}  mean difference {mean:+.5f}")
        for m in modes:
            img = isopath(a.bin, xml[m], a.spp, 1, os.path.join(d, f"{m}_{what}.exr"), rho=rho)
            r, mean = stats(view(img), view(ref))
            print(f"  {what:7s} {m:20s} relative RMSE {r:.4f}  mean difference {mean:+.5f}")
    # Mitsuba's central difference along x with common random numbers.
    h = a.fd
    fd = (mitsuba(xml["mitsuba"], a.fd_spp, 2, tx=h) - mitsuba(xml["mitsuba"], a.fd_spp, 2, tx=-h)) / (2 * h)
    fd_path = os.path.join(d, "mitsuba_fd_tx.exr")
    mi.Bitmap(fd.astype(np.float32)).write(fd_path)
    fd2 = (mitsuba(xml["mitsuba"], a.fd_spp, 3, tx=h) - mitsuba(xml["mitsuba"], a.fd_spp, 3, tx=-h)) / (2 * h)
    r, mean = stats(fd2, fd)
    print(f"  d/dtx   {'Mitsuba FD, other seed':20s} relative RMSE {r:.4f}  mean difference {mean:+.5f} (the FD's own noise)")
    for m in modes:
        out = os.path.join(d, f"{m}_dtx.exr")
        cmd = [os.path.join(a.bin, "derivative"), xml[m], "--param", "translate:bunny:x", "--spp", str(a.spp), "-o", out, "--compare", fd_path]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            print(f"  d/dtx   {m:20s} refused: {p.stderr.strip().splitlines()[-1] if p.stderr.strip() else p.returncode}")
            continue
        r, mean = stats(read_exr(out), fd)
        print(f"  d/dtx   {m:20s} relative RMSE {r:.4f}  mean difference {mean:+.5f} (vs Mitsuba FD, h = {h}, {a.fd_spp} spp)")


if __name__ == "__main__":
    main()
