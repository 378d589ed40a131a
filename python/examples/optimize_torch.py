"""The README's main job (a sphere becomes the Stanford bunny from 8 views at 96²), driven
by torch.optim.Adam through isopath.torch.render.

Everything that decides the result follows the Rust `optimize` defaults, so the two can
be compared run for run: the same studio, targets, initial sphere, coarse-to-fine
stages (16³ → 32³ → 64³ at iterations 0, 40, 100), view batches and random streams
(isopath.view_batch, isopath.stream_seed), multiscale L2 loss, Gaussian smoothing of the
image-loss gradient (1.5 voxels), Laplacian prior (1e-3), learning-rate schedule with
warm-up, box constraint and band-keeping redistancing every 10 iterations. The loss, the
smoothing, the prior and the step are PyTorch's; rendering and the path-space gradient
are isopath's.

    python python/examples/optimize_torch.py [--iterations 130] [--seed 0] [--out out/optimize-torch]

Writes result.vol (the final grid), losses.csv and progress.png (targets above, result
below) into --out, and prints the Chamfer distance and the other metrics against the
bunny, as `optimize` does.
"""

from __future__ import annotations

import argparse
import pathlib
import time

import numpy as np
import torch
import torch.nn.functional as F

import isopath
import isopath.torch

ROOT = pathlib.Path(__file__).resolve().parents[2]

# The Rust optimizer's defaults (examples/src/bin/optimize.rs, estimators/src/optim).
STAGES = [(0, 16), (40, 32), (100, 64)]
LR, LR_DECAY, LR_REFERENCE_RES, WARMUP = 0.04, 0.05, 32.0, 10
BATCH, SPP, RENDER_SPP, TARGET_SPP = 2, 4, 4, 64
REDISTANCE_EVERY, REDISTANCE_BAND = 10, 3.0
LAPLACIAN, GRADIENT_SMOOTHING, BOX_MARGIN, LOSS_LEVELS = 1e-3, 1.5, 1.5, 3
HALF, FILL, INIT_RADIUS, REFERENCE_RES = 0.5, 0.8, 0.3, 96
TARGETS = 2**64 - 2  # the iteration index of the targets' random streams


def resolution_at(i: int) -> int:
    return [n for start, n in STAGES if start <= i][-1]


def lr_at(i: int) -> float:
    res = resolution_at(i)
    stage_start = [start for start, _ in STAGES if start <= i][-1]
    ramp = min((i - stage_start + 1) / WARMUP, 1.0)
    return LR * (LR_REFERENCE_RES / res) / (1.0 + LR_DECAY * i) * ramp


def multiscale_l2(image: torch.Tensor, target: torch.Tensor, levels: int) -> torch.Tensor:
    """Mean squared error averaged over a pyramid of 2×2 box-filtered levels."""
    a, b = image.permute(2, 0, 1)[None], target.permute(2, 0, 1)[None]
    loss = ((a - b) ** 2).mean()
    for k in range(1, levels):
        s = 2**k
        if a.shape[-1] // s == 0 or a.shape[-2] // s == 0:
            break
        loss = loss + ((F.avg_pool2d(a, s) - F.avg_pool2d(b, s)) ** 2).mean()
    return loss / levels


def smooth(grad: torch.Tensor, sigma: float) -> torch.Tensor:
    """Separable Gaussian of `sigma` voxels, the border value repeated."""
    radius = int(np.ceil(3 * sigma))
    d = torch.arange(-radius, radius + 1, dtype=torch.float64)
    kernel = torch.exp(-0.5 * (d / sigma) ** 2)
    kernel = kernel / kernel.sum()
    g = grad.to(torch.float64)[None, None]
    for axis in range(3):
        shape = [1, 1, 1, 1, 1]
        shape[2 + axis] = 2 * radius + 1
        pad = [0, 0, 0, 0, 0, 0]
        pad[2 * (2 - axis)] = pad[2 * (2 - axis) + 1] = radius
        g = F.conv3d(F.pad(g, pad, mode="replicate"), kernel.reshape(shape))
    return g[0, 0].to(grad.dtype)


def laplacian(theta: torch.Tensor, weight: float) -> torch.Tensor:
    """weight · Σ (θ − mean of its 6 neighbours inside the grid)²."""
    total = torch.zeros_like(theta)
    count = torch.zeros_like(theta)
    ones = torch.ones_like(theta)
    for axis in range(3):
        for shift in (1, -1):
            total = total + _shifted(theta, axis, shift)
            count = count + _shifted(ones, axis, shift)
    return weight * ((theta - total / count) ** 2).sum()


def _shifted(t: torch.Tensor, axis: int, shift: int) -> torch.Tensor:
    """t moved by one node along `axis`, zero where it would come from outside."""
    out = torch.zeros_like(t)
    n = t.shape[axis]
    src = [slice(None)] * 3
    dst = [slice(None)] * 3
    if shift > 0:
        src[axis], dst[axis] = slice(0, n - 1), slice(1, n)
    else:
        src[axis], dst[axis] = slice(1, n), slice(0, n - 1)
    out[tuple(dst)] = t[tuple(src)]
    return out


def box_floor(grid: isopath.Grid) -> torch.Tensor:
    """The signed distance of each node to the grid box shrunk by BOX_MARGIN voxels:
    values are kept above it, so that the surface stays inside the box."""
    lo, hi = (np.array(b) for b in grid.bounds)
    c, h = (lo + hi) / 2, np.maximum((hi - lo) / 2 - BOX_MARGIN * grid.voxel_size, 0)
    q = np.abs(grid.node_positions() - c) - h
    d = np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(axis=-1), 0)
    return torch.from_numpy(d.astype(np.float32))


def mesh_metrics(grid: isopath.Grid, reference) -> dict:
    v, f = isopath.sdf_to_mesh(grid)
    if len(f) == 0:
        return {"chamfer": float("inf")}
    return isopath.surface_metrics(v, f, *reference)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--iterations", type=int, default=130)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/optimize-torch"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)  # the tensors are small; the cores belong to the renderer

    t0 = time.time()
    studio = isopath.Studio()
    reference = isopath.normalize_mesh(*isopath.load_obj(ROOT / "data/meshes/bunny.obj"), half=HALF, fill=FILL)
    reference_grid = isopath.mesh_to_sdf(*reference, REFERENCE_RES, half=HALF)
    grid = isopath.sphere_grid(STAGES[0][1], INIT_RADIUS * 2 * HALF, half=HALF)
    scenes = [studio.scene(v, grid) for v in range(studio.views)]
    targets = [
        torch.from_numpy(studio.scene(v, reference_grid).render(spp=TARGET_SPP, seed=isopath.stream_seed(args.seed, TARGETS, v, 3)))
        for v in range(studio.views)
    ]
    initial = mesh_metrics(grid, reference)["chamfer"]
    print(f"optimize_torch: {studio.views} views, initial Chamfer {initial:.5f} ({time.time() - t0:.1f} s to set up)", flush=True)

    theta = torch.tensor(grid.values, requires_grad=True)
    adam = torch.optim.Adam([theta], lr=LR, betas=(0.9, 0.999), eps=1e-8)
    floor = box_floor(grid)
    losses = []
    t_loop = time.time()
    for i in range(args.iterations):
        res = resolution_at(i)
        if theta.shape[0] != res:  # a new stage: upsample, redistance the far field, fresh Adam
            grid = isopath.Grid(theta.detach().numpy(), half=HALF).upsampled(res).redistanced(REDISTANCE_BAND)
            theta = torch.tensor(grid.values, requires_grad=True)
            adam = torch.optim.Adam([theta], lr=LR, betas=(0.9, 0.999), eps=1e-8)
            floor = box_floor(grid)
        batch = isopath.view_batch(studio.views, BATCH, i, args.seed)
        adam.zero_grad()
        loss_sum = 0.0
        for v in batch:
            image = isopath.torch.render(
                scenes[v],
                {"object.grid": theta},
                spp=RENDER_SPP,
                seed=isopath.stream_seed(args.seed, i, v, 0),
                grad_spp=SPP,
                grad_seed=isopath.stream_seed(args.seed, i, v, 1),
            )
            loss = multiscale_l2(image, targets[v], LOSS_LEVELS)
            (loss / len(batch)).backward()
            loss_sum += float(loss.detach())
        with torch.no_grad():
            theta.grad.copy_(smooth(theta.grad, GRADIENT_SMOOTHING))
        laplacian(theta, LAPLACIAN).backward()
        for group in adam.param_groups:
            group["lr"] = lr_at(i)
        adam.step()
        with torch.no_grad():
            theta.clamp_(min=floor)
            if (i + 1) % REDISTANCE_EVERY == 0:
                redistanced = isopath.Grid(theta.numpy(), half=HALF).redistanced(REDISTANCE_BAND)
                theta.copy_(torch.from_numpy(redistanced.values))
        losses.append(loss_sum / len(batch))
        if (i + 1) % 10 == 0 or i + 1 == args.iterations:
            print(f"  iteration {i + 1:4}/{args.iterations}  {res}³  loss {losses[-1]:.3e}  {time.time() - t_loop:6.1f} s", flush=True)
    loop_seconds = time.time() - t_loop

    grid = isopath.Grid(theta.detach().numpy(), half=HALF)
    grid.save(args.out / "result.vol")
    (args.out / "losses.csv").write_text("iteration,loss\n" + "".join(f"{k},{v:.6e}\n" for k, v in enumerate(losses)))
    results = [studio.scene(v, grid).render(spp=16, seed=1) for v in range(studio.views)]
    isopath.write_png(args.out / "progress.png", np.concatenate([np.concatenate([t.numpy() for t in targets], 1), np.concatenate(results, 1)], 0))
    m = mesh_metrics(grid, reference)
    print(
        f"optimize_torch: Chamfer {initial:.5f} -> {m['chamfer']:.5f} ({initial / m['chamfer']:.1f}x smaller) in {loop_seconds:.1f} s of "
        f"iterations, {time.time() - t0:.1f} s in all; normal consistency {m['normal_consistency']:.3f}, "
        f"F-score {m['fscore_0_5']:.3f} at 0.5% and {m['fscore_1']:.3f} at 1% of the diagonal, "
        f"{m['components']} component(s), {'watertight' if m['watertight'] else 'not watertight'}"
    )
    print(f"optimize_torch: wrote {args.out / 'result.vol'}, losses.csv and progress.png")


if __name__ == "__main__":
    main()
