#!/usr/bin/env python3
"""Render the light scenes of examples/scenes/lights with Mitsuba 3 and with isopath's
`render` binary and print the relative RMSE and the relative difference of the means.

    python compare_lights_mitsuba.py RENDER_BINARY [SPP_MITSUBA] [SPP_OURS] [INTEGRATOR]

Needs Mitsuba 3 (pip install mitsuba) and numpy; writes the images to /tmp."""
import os
import subprocess
import sys

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
here = os.path.dirname(os.path.abspath(__file__))
scenes = os.path.join(here, "..", "scenes", "lights")
binary = sys.argv[1]
spp_mi = sys.argv[2] if len(sys.argv) > 2 else "1024"
spp_ours = sys.argv[3] if len(sys.argv) > 3 else "1024"
integrator = sys.argv[4] if len(sys.argv) > 4 else "path"
for name in sorted(os.listdir(scenes)):
    if not name.endswith(".xml"):
        continue
    path = os.path.join(scenes, name)
    ref = np.array(mi.render(mi.load_file(path, spp=int(spp_mi), integrator="path")))[..., :3]
    out = f"/tmp/isopath_{name[:-4]}_{integrator}.exr"
    subprocess.run([binary, path, "-D", f"spp={spp_ours}", "-D", f"integrator={integrator}", "-o", out], check=True,
                   stdout=subprocess.DEVNULL)
    ours = np.array(mi.Bitmap(out))[..., :3]
    rmse = np.sqrt(np.mean((ours - ref) ** 2)) / np.mean(ref)
    mean = (ours.mean() - ref.mean()) / ref.mean()
    print(f"{name:24s} {integrator:5s} mean {ref.mean():.5f} (Mitsuba) {ours.mean():.5f} (isopath)  "
          f"relative mean difference {mean:+.4f}  relative RMSE {rmse:.4f}")
