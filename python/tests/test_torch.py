"""isopath.torch.render: its backward pass is the Rust gradient, and it matches central
differences within the Monte Carlo noise."""

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="isopath.torch needs PyTorch (pip install torch)")

import isopath  # noqa: E402
import isopath.torch  # noqa: E402

GRID_SCENE = "examples/scenes/sphere_floor_grid.xml"


def test_the_gradient_through_torch_is_the_native_gradient(root):
    scene = isopath.load(root / GRID_SCENE, res=16)
    values = scene.get("ball.grid")
    theta = torch.tensor(values, requires_grad=True)
    shift = torch.tensor(0.05, dtype=torch.float64, requires_grad=True)
    weights = np.random.default_rng(1).standard_normal((16, 16, 3)).astype(np.float32)

    image = isopath.torch.render(scene, {"ball.grid": theta, "translate:ball:x": shift}, spp=4, seed=3)
    assert image.shape == (16, 16, 3) and image.dtype == torch.float32
    (image * torch.from_numpy(weights)).sum().backward()

    native = isopath.load(root / GRID_SCENE, res=16)
    native.set("translate:ball:x", 0.05)
    assert np.array_equal(image.detach().numpy(), native.render(spp=4, seed=3))
    g = native.gradient(weights, params=["ball.grid", "translate:ball:x"], spp=4, seed=4)
    assert theta.grad.dtype == torch.float32 and theta.grad.shape == theta.shape
    assert np.array_equal(theta.grad.numpy(), g["ball.grid"])
    assert shift.grad.dtype == torch.float64
    assert float(shift.grad) == g["translate:ball:x"]


def test_only_the_tensors_that_need_a_gradient_get_one(root):
    scene = isopath.load(root / GRID_SCENE, res=8)
    fixed = torch.tensor(scene.get("ball.grid"))
    shift = torch.tensor(0.0, requires_grad=True)
    image = isopath.torch.render(scene, {"ball.grid": fixed, "translate:ball:x": shift}, spp=2, seed=0)
    image.sum().backward()
    assert fixed.grad is None and shift.grad is not None and torch.isfinite(shift.grad)


def _studio_scene():
    grid = isopath.sphere_grid(16, 0.3)
    scene = isopath.Studio(views=1, size=(16, 16)).scene(0, grid)
    return scene, grid.values


def test_render_matches_central_differences_within_the_monte_carlo_noise():
    """gradcheck in the Monte Carlo sense: one translation and three grid values, each
    derivative of Σ w·I (w a ramp across the image) against the central difference of
    two renders with common random numbers; both sides are averaged over independent
    seeds, and the tolerance is four standard errors of their difference."""
    scene, values = _studio_scene()
    w = np.broadcast_to(np.linspace(-1.0, 1.0, 16, dtype=np.float32)[None, :, None], (16, 16, 3)).copy()
    weights = torch.from_numpy(w)

    # The three grid values with the most influence, from a pilot with its own seed.
    pilot = scene.gradient(w, params=["object.grid"], spp=1024, seed=999)["object.grid"].ravel()
    voxels = np.argsort(-np.abs(pilot))[:3]

    seeds = range(8)
    auto = []
    for s in seeds:
        theta = torch.tensor(values, requires_grad=True)
        shift = torch.tensor(0.0, dtype=torch.float64, requires_grad=True)
        image = isopath.torch.render(scene, {"object.grid": theta, "translate:object:x": shift}, spp=8, seed=100 + s, grad_spp=256)
        (image * weights).sum().backward()
        auto.append([float(shift.grad)] + [float(theta.grad.reshape(-1)[j]) for j in voxels])
    auto = np.array(auto)

    def objective(grid_values, dx, seed):
        scene.set("object.grid", grid_values)
        scene.set("translate:object:x", dx)
        return float((scene.render(spp=1024, seed=seed).astype(np.float64) * w).sum())

    h = 0.005
    fd = []
    for s in seeds:
        row = [(objective(values, h, 500 + s) - objective(values, -h, 500 + s)) / (2 * h)]
        for j in voxels:
            step = np.zeros(values.size, np.float32)
            step[j] = h
            step = step.reshape(values.shape)
            row.append((objective(values + step, 0.0, 500 + s) - objective(values - step, 0.0, 500 + s)) / (2 * h))
        fd.append(row)
    fd = np.array(fd)

    n = len(seeds)
    mean_a, mean_f = auto.mean(0), fd.mean(0)
    se = np.sqrt(auto.var(0, ddof=1) / n + fd.var(0, ddof=1) / n)
    names = ["translate:object:x"] + [f"voxel {j}" for j in voxels]
    for name, a, f, e in zip(names, mean_a, mean_f, se):
        assert abs(f) > 3 * e, f"{name}: the derivative {f:.4g} is not above the noise {e:.3g}; the check would be empty"
        assert abs(a - f) < 4 * e, f"{name}: autograd {a:.5g} against central difference {f:.5g} (4σ = {4 * e:.3g})"
    # The check has power: a translation derivative 25% low would be caught.
    assert abs(0.75 * mean_a[0] - mean_f[0]) >= 4 * se[0]
