"""isopath inside PyTorch programs: ``render(scene, params, ...)`` is differentiable.

    import torch, isopath, isopath.torch
    scene = isopath.load("examples/scenes/sphere_floor_grid.xml", res=64)
    theta = torch.tensor(scene.get("ball.grid"), requires_grad=True)
    img = isopath.torch.render(scene, {"ball.grid": theta}, spp=16, seed=0)
    loss = ((img - target) ** 2).mean()
    loss.backward()                     # theta.grad: the path-space gradient

The forward pass sets the tensors' values on the scene and renders; the backward pass
hands the incoming image adjoint to the Rust gradient (interior, primary and secondary
terms, one pass for every parameter). By default the gradient's samples are drawn
independently of the image's (seed + 1), so that the gradient of a loss that is
nonlinear in the image (e.g. L2) is not biased by correlation with the rendered image.

torch is an optional dependency: ``import isopath`` works without it, and importing
this module without torch raises an ``ImportError`` that says how to install it.
"""

from __future__ import annotations

from typing import Mapping, Optional

try:
    import torch
except ImportError as e:  # pragma: no cover - exercised only without torch
    raise ImportError(
        "isopath.torch needs PyTorch: pip install torch (or pip install 'isopath[torch]')"
    ) from e

import numpy as np

from ._native import Scene

__all__ = ["render"]


def _as_value(t: torch.Tensor):
    a = t.detach().to("cpu")
    if a.dim() == 0:
        return float(a)
    return np.ascontiguousarray(a.numpy(), dtype=np.float32)


class _Render(torch.autograd.Function):
    @staticmethod
    def forward(ctx, scene, names, spp, seed, grad_spp, grad_seed, terms, *values):
        for name, value in zip(names, values):
            scene.set(name, _as_value(value))
        snapshot = scene.copy()
        spp = scene.spp if spp is None else spp
        seed = scene.seed if seed is None else seed
        image = torch.from_numpy(snapshot.render(spp=spp, seed=seed))
        ctx.snapshot = snapshot
        ctx.names = names
        ctx.grad_spp = spp if grad_spp is None else grad_spp
        ctx.grad_seed = (seed + 1) % 2**64 if grad_seed is None else grad_seed
        ctx.terms = terms
        ctx.likes = [(v.shape, v.dtype, v.device) for v in values]
        device = values[0].device if values else torch.device("cpu")
        return image.to(device)

    @staticmethod
    def backward(ctx, grad_image):
        wanted = [n for n, need in zip(ctx.names, ctx.needs_input_grad[7:]) if need]
        grads = {}
        if wanted:
            adjoint = np.ascontiguousarray(grad_image.detach().to("cpu").numpy(), dtype=np.float32)
            grads = ctx.snapshot.gradient(adjoint, params=wanted, spp=ctx.grad_spp, seed=ctx.grad_seed, terms=ctx.terms)
        out = []
        for name, (shape, dtype, device) in zip(ctx.names, ctx.likes):
            if name in grads:
                out.append(torch.as_tensor(np.asarray(grads[name]), dtype=dtype).reshape(shape).to(device))
            else:
                out.append(None)
        return (None,) * 7 + tuple(out)


def render(
    scene: Scene,
    params: Optional[Mapping[str, torch.Tensor]] = None,
    spp: Optional[int] = None,
    seed: Optional[int] = None,
    grad_spp: Optional[int] = None,
    grad_seed: Optional[int] = None,
    terms: str = "all",
) -> torch.Tensor:
    """Render ``scene`` with ``params`` (parameter name → tensor: ``ID.grid`` as an
    ``(nz, ny, nx)`` tensor, ``translate:ID:x`` etc. as 0-d tensors) set, as an
    ``(H, W, 3)`` float32 tensor whose backward pass is the Rust gradient.

    ``spp`` and ``seed`` default to the scene file's; the gradient takes ``grad_spp``
    samples (default ``spp``) with ``grad_seed`` (default ``seed + 1``); ``terms`` as
    ``Scene.gradient``. The values stay set on ``scene`` afterwards; the backward pass
    uses a snapshot taken at render time, so later changes do not affect it.
    """
    params = dict(params or {})
    names = list(params)
    values = [params[n] for n in names]
    for n, v in zip(names, values):
        if not isinstance(v, torch.Tensor):
            raise TypeError(f"{n}: expected a torch.Tensor, got {type(v).__name__}")
    return _Render.apply(scene, names, spp, seed, grad_spp, grad_seed, terms, *values)
