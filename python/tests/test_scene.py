"""The Scene API against the Rust tools and its own contracts."""

import subprocess
import sys
import time

import numpy as np
import pytest

import isopath

GRID_SCENE = "examples/scenes/sphere_floor_grid.xml"


def test_render_equals_the_render_tool_bit_for_bit(root, render_tool, tmp_path):
    out = tmp_path / "tool.exr"
    subprocess.run(
        [str(render_tool), str(root / GRID_SCENE), "--spp", "8", "--seed", "5", "-D", "res=32", "-o", str(out)],
        check=True,
        capture_output=True,
    )
    ours = isopath.load(root / GRID_SCENE, res=32).render(spp=8, seed=5)
    tool = isopath.read_exr(out)
    assert ours.shape == (32, 32, 3) and ours.dtype == np.float32
    assert np.array_equal(ours, tool)


def test_the_same_seed_gives_the_same_image_and_another_seed_another(root):
    scene = isopath.load(root / GRID_SCENE, res=16)
    a, b, c = scene.render(spp=4, seed=1), scene.render(spp=4, seed=1), scene.render(spp=4, seed=2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.isfinite(a).all()


def test_a_malformed_scene_raises_value_error_naming_the_line(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text('<scene version="3.0.0">\n  <sensor type="perspective">\n    <float name="fov" value="forty"/>\n  </sensor>\n</scene>\n')
    with pytest.raises(ValueError, match=r"bad\.xml:3: .*forty"):
        isopath.load(bad)


def test_parameters_name_every_grid_and_motion(root):
    params = {p.name: p for p in isopath.parameters(isopath.load(root / GRID_SCENE, res=16))}
    assert params["ball.grid"].kind == "grid" and params["ball.grid"].shape == (64, 64, 64)
    for name in ["translate:ball:x", "rotate:ball:z", "offset:ball"]:
        assert params[name].shape == ()


def test_set_and_get_round_trip_and_change_the_image(root):
    scene = isopath.load(root / GRID_SCENE, res=16)
    before = scene.render(spp=4, seed=3)
    values = scene.get("ball.grid")
    assert values.shape == (64, 64, 64) and values.dtype == np.float32
    scene.set("ball.grid", values + 0.02)  # the ball shrinks
    assert np.array_equal(scene.get("ball.grid"), values + 0.02)
    shrunk = scene.render(spp=4, seed=3)
    assert not np.array_equal(before, shrunk)
    scene.set("ball.grid", values)
    assert np.array_equal(scene.render(spp=4, seed=3), before)
    scene.set("translate:ball:x", 0.1)
    assert scene.get("translate:ball:x") == pytest.approx(0.1)
    assert not np.array_equal(scene.render(spp=4, seed=3), before)


def test_bad_values_are_refused_with_the_reason(root):
    scene = isopath.load(root / GRID_SCENE, res=16)
    with pytest.raises(ValueError, match="no shape with id 'nope'"):
        scene.set("nope.grid", np.zeros((8, 8, 8), np.float32))
    with pytest.raises(ValueError, match="not finite"):
        scene.set("ball.grid", np.full((8, 8, 8), np.nan, np.float32))
    with pytest.raises(ValueError, match="shape"):
        scene.gradient(np.zeros((3, 3, 3), np.float32), params=["ball.grid"])
    with pytest.raises(ValueError, match="bad parameter"):
        scene.derivative("wobble:ball")


def test_a_grid_of_another_resolution_keeps_the_placement(root):
    scene = isopath.load(root / GRID_SCENE, res=16)
    grid = scene.grid("ball")
    coarse = grid.upsampled(24)
    scene.set("ball.grid", coarse.values)
    assert scene.grid("ball").resolution == (24, 24, 24)
    assert np.ravel(scene.grid("ball").bounds) == pytest.approx(np.ravel(grid.bounds))


def test_gradient_contracted_with_a_direction_is_the_derivative_image_contracted_with_the_adjoint(root):
    scene = isopath.load(root / GRID_SCENE, res=16)
    rng = np.random.default_rng(0)
    adjoint = rng.standard_normal((16, 16, 3)).astype(np.float32)
    g = scene.gradient(adjoint, params=["translate:ball:x"], spp=16, seed=9, terms="interior")["translate:ball:x"]
    d = scene.derivative("translate:ball:x", spp=16, seed=9, terms="interior")
    assert g == pytest.approx(float((d.astype(np.float64) * adjoint).sum()), rel=1e-4, abs=1e-6)


def test_mesh_helpers_round_trip_a_mesh(root):
    v, f = isopath.load_obj(root / "data/meshes/bunny.obj")
    v, f = isopath.normalize_mesh(v, f, half=0.5, fill=0.8)
    grid = isopath.mesh_to_sdf(v, f, 48)
    mv, mf = isopath.sdf_to_mesh(grid)
    assert isopath.chamfer(mv, mf, v, f) < 0.01
    m = isopath.surface_metrics(mv, mf, v, f)
    assert m["normal_consistency"] > 0.9 and m["components"] >= 1
    sphere = isopath.sphere_grid(16, 0.3)
    sv, sf = isopath.sdf_to_mesh(sphere)
    assert np.linalg.norm(sv, axis=1) == pytest.approx(0.3, abs=0.01)


def test_importing_isopath_does_not_import_torch():
    code = "import sys, isopath; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert out.strip() == "False"


def test_rendering_releases_the_gil(root):
    """Another Python thread keeps running while Rust renders."""
    import threading

    scene = isopath.load(root / GRID_SCENE, res=64)
    done = threading.Event()
    ticks = 0

    def render():
        scene.render(spp=64, seed=0)
        done.set()

    worker = threading.Thread(target=render)
    worker.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    assert scene.last_seconds > 0.05, "the render was too quick to tell"
    assert ticks > 10, f"the main thread ran {ticks} times during a {scene.last_seconds:.2f} s render"


def test_a_grid_survives_a_vol_file_and_a_corrupt_one_is_refused_whole(tmp_path):
    grid = isopath.sphere_grid(12, 0.3)
    path = tmp_path / "sphere.vol"
    grid.save(path)
    back = isopath.Grid.load(path)
    assert back.resolution == (12, 12, 12)
    assert np.array_equal(back.values, grid.values)
    data = path.read_bytes()
    (tmp_path / "cut.vol").write_bytes(data[: len(data) - 10])
    with pytest.raises(ValueError, match="cut.vol"):
        isopath.Grid.load(tmp_path / "cut.vol")
    with pytest.raises(ValueError, match="interpolation"):
        isopath.Grid.load(path, interpolation="quadratic")


def test_derivative_with_a_target_error_agrees_with_a_fixed_budget(root):
    scene = isopath.load(root / GRID_SCENE, res=16)
    fixed = scene.derivative("translate:ball:x", spp=256, seed=3).astype(np.float64)
    auto = scene.derivative("translate:ball:x", seed=4, error=0.1).astype(np.float64)
    assert np.isfinite(auto).all()
    # Two estimates of one image: their difference is noise of about the target error.
    assert np.linalg.norm(auto - fixed) < 0.5 * np.linalg.norm(fixed)
    with pytest.raises(ValueError, match="exclude spp"):
        scene.derivative("translate:ball:x", spp=4, error=0.1)
    with pytest.raises(ValueError, match="positive"):
        scene.derivative("translate:ball:x", budget=-1.0)


APPEARANCE_SCENE = "examples/scenes/sphere_floor.xml"


def test_appearance_parameters_are_listed_set_read_and_differentiated(root):
    scene = isopath.load(root / APPEARANCE_SCENE, res=16)
    params = {p.name: p for p in isopath.parameters(scene)}
    assert params["albedo:ball"].kind == "albedo" and params["albedo:ball"].shape == (3,)
    assert np.allclose(scene.get("albedo:ball"), [0.7, 0.6, 0.5])
    before = scene.render(spp=4, seed=3)
    scene.set("albedo:ball", np.array([0.2, 0.6, 0.5]))
    assert np.allclose(scene.get("albedo:ball"), [0.2, 0.6, 0.5])
    darker = scene.render(spp=4, seed=3)
    assert darker[..., 0].sum() < before[..., 0].sum() and np.array_equal(darker[..., 1], before[..., 1])
    with pytest.raises(ValueError, match="whole parameter"):
        scene.set("albedo:ball:r", 0.3)
    # The image is linear in the albedo: the red derivative is the red difference per unit.
    d = scene.derivative("albedo:ball:r", spp=16, seed=5, terms="all")
    assert d[..., 1].max() == 0 and d[..., 0].sum() > 0
    # A gradient of the whole colour, in one backward pass with a motion, equals the
    # derivative images contracted with the adjoint.
    rng = np.random.default_rng(1)
    adjoint = rng.standard_normal((16, 16, 3)).astype(np.float32)
    g = scene.gradient(adjoint, params=["albedo:ball", "translate:ball:x"], spp=8, seed=2, terms="interior")
    assert g["albedo:ball"].shape == (3,)
    dg = scene.derivative("albedo:ball:g", spp=8, seed=2, terms="interior")
    assert g["albedo:ball"][1] == pytest.approx(float((dg.astype(np.float64) * adjoint).sum()), rel=1e-4, abs=1e-6)


LIGHTS_SCENE = "examples/scenes/lights/spot_floor.xml"


def test_a_light_motion_is_listed_set_and_differentiated(root):
    scene = isopath.load(root / LIGHTS_SCENE, res=16)
    names = {p.name: p for p in isopath.parameters(scene)}
    moving = [n for n in names if n.startswith("light:")]
    assert moving, "the spot is named"
    name = next(n for n in moving if ":translate:x" in n)
    before = scene.render(spp=4, seed=3)
    scene.set(name, 0.1)
    assert scene.get(name) == pytest.approx(0.1)
    assert not np.array_equal(scene.render(spp=4, seed=3), before)
    scene.set(name, 0.0)
    assert np.array_equal(scene.render(spp=4, seed=3), before)
    rng = np.random.default_rng(4)
    adjoint = rng.standard_normal((16, 16, 3)).astype(np.float32)
    g = scene.gradient(adjoint, params=[name], spp=8, seed=2, terms="interior")[name]
    d = scene.derivative(name, spp=8, seed=2, terms="interior")
    assert g == pytest.approx(float((d.astype(np.float64) * adjoint).sum()), rel=1e-4, abs=1e-6)


def test_the_camera_pose_is_listed_set_and_differentiated(root):
    scene = isopath.load(root / LIGHTS_SCENE, res=16)
    names = {p.name for p in isopath.parameters(scene)}
    assert {"camera:translate:x", "camera:rotate:y"} <= names
    before = scene.render(spp=4, seed=3)
    scene.set("camera:rotate:y", 0.05)
    assert scene.get("camera:rotate:y") == pytest.approx(0.05)
    assert not np.array_equal(scene.render(spp=4, seed=3), before)
    scene.set("camera:rotate:y", 0.0)
    assert np.array_equal(scene.render(spp=4, seed=3), before)
    rng = np.random.default_rng(5)
    adjoint = rng.standard_normal((16, 16, 3)).astype(np.float32)
    name = "camera:translate:x"
    g = scene.gradient(adjoint, params=[name], spp=8, seed=2, terms="interior")[name]
    d = scene.derivative(name, spp=8, seed=2, terms="interior")
    assert g == pytest.approx(float((d.astype(np.float64) * adjoint).sum()), rel=1e-4, abs=1e-6)
