"""isopath: path-space differentiable rendering of implicit surfaces, from Python.

A thin layer over the Rust library (the compiled module ``isopath._native``)::

    import isopath
    scene = isopath.load("examples/scenes/sphere_floor_grid.xml", res=64)
    img = scene.render(spp=64, seed=0)                 # (H, W, 3) float32
    d = scene.derivative("translate:ball:x", spp=64)   # derivative image, same shape
    g = scene.gradient(adjoint, params=["ball.grid"])  # {"ball.grid": (N, N, N) float32}

``isopath.torch`` wraps render and gradient as a ``torch.autograd.Function``. Rendering,
derivatives and gradients release the GIL; Rust errors (a malformed scene names its
line) are raised as ``ValueError``.
"""

from __future__ import annotations

from typing import NamedTuple, Tuple

from . import _native
from ._native import (
    Grid,
    Scene,
    Studio,
    chamfer,
    load_obj,
    mesh_to_sdf,
    normalize_mesh,
    read_exr,
    sdf_to_mesh,
    sphere_grid,
    stream_seed,
    surface_metrics,
    view_batch,
    write_exr,
    write_png,
)

__version__ = _native.__version__

__all__ = [
    "Grid",
    "Parameter",
    "Scene",
    "Studio",
    "chamfer",
    "load",
    "load_obj",
    "mesh_to_sdf",
    "normalize_mesh",
    "parameters",
    "read_exr",
    "sdf_to_mesh",
    "sphere_grid",
    "stream_seed",
    "surface_metrics",
    "view_batch",
    "write_exr",
    "write_png",
]


class Parameter(NamedTuple):
    """One differentiable parameter of a scene: its name (what ``set``, ``get``,
    ``derivative`` and ``gradient`` take), its kind ("grid", "translate", "rotate",
    "offset", the appearance kinds "albedo", "specular", "roughness", "emitter", or
    "light_translate", "light_rotate") and
    the shape of its value (``(nz, ny, nx)`` for grids, ``()`` for scalars, ``(3,)`` for
    a colour, ``(h, w, 3)`` for a bitmap, ``(nz, ny, nx, 3)`` for a volume texture)."""

    name: str
    kind: str
    shape: Tuple[int, ...]


def load(path, **params) -> Scene:
    """Load a Mitsuba 3 XML scene file. Keyword arguments override the file's
    ``<default>`` parameters, as Mitsuba's ``-D name=value`` (e.g. ``res=64``); values
    are passed as text. A malformed file raises ``ValueError`` naming the line."""
    return _native.load(str(path), {k: _param_text(v) for k, v in params.items()})


def parameters(scene: Scene) -> list[Parameter]:
    """``scene.parameters()`` as :class:`Parameter` tuples."""
    return [Parameter(n, k, tuple(s)) for n, k, s in scene.parameters()]


def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)
