//! Appearance parameters (BSDF reflectance, specular reflectance and roughness, as
//! constants, bitmap texels or volume-texture voxels; the emission of area, point, spot,
//! directional and constant emitters): each derivative against finite differences,
//! under `path` and `bdpt`; a surface moving through its volume texture; the planner's
//! skip of both boundary terms when nothing moves; one gradient buffer holding geometric
//! and appearance entries; and the refusals of what cannot be differentiated.

use std::path::Path;

use isopath_autodiff::GradBuffer;
use isopath_estimators::spec::ParamSpec;
use isopath_estimators::{derivative_image, driver::SHARDS, gradient, Context, TermOptions, TermRegistry};
use isopath_render::{xml, Scene};
use isopath_tests::{check_spec_fd, terms, FdSettings};

/// A floor of rough plastic, a diffuse ball, a rough-conductor ball, under an area panel,
/// a point lamp, a spot, a directional sun and a constant sky: every emitter kind with
/// an emission parameter, every BSDF with a differentiable value.
const SCENE: &str = r#"<scene version="3.0.0">
    <default name="res" value="24"/>
    INTEGRATOR
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world"><lookat origin="0, -2.2, 1.1" target="0, 0, 0.3" up="0, 0, 1"/></transform>
        <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/><integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle" id="floor">
        <transform name="to_world"><scale x="2" y="2"/></transform>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.2"/>
            <rgb name="diffuse_reflectance" value="0.4, 0.5, 0.6"/>
            <rgb name="specular_reflectance" value="0.8"/>
        </bsdf>
    </shape>
    <shape type="sphere" id="ball">
        <point name="center" value="-0.35, 0, 0.3"/>
        <float name="radius" value="0.3"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.6, 0.5"/></bsdf>
    </shape>
    <shape type="sphere" id="metal">
        <point name="center" value="0.4, 0.1, 0.3"/>
        <float name="radius" value="0.3"/>
        <bsdf type="roughconductor">
            <string name="material" value="Cu"/>
            <float name="alpha" value="0.25"/>
        </bsdf>
    </shape>
    <shape type="rectangle" id="panel">
        <transform name="to_world">
            <rotate x="1" angle="180"/><scale x="0.3" y="0.3"/><translate z="1.6"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="6, 5, 4"/></emitter>
    </shape>
    <emitter type="point" id="lamp">
        <point name="position" value="-0.8, -0.6, 1.4"/>
        <rgb name="intensity" value="1.5"/>
    </emitter>
    <emitter type="spot" id="spot">
        <transform name="to_world"><lookat origin="0.6, -0.4, 1.8" target="0.3, 0.1, 0" up="0, 0, 1"/></transform>
        <rgb name="intensity" value="4"/>
        <float name="cutoff_angle" value="30"/>
        <float name="beam_width" value="20"/>
    </emitter>
    <emitter type="directional" id="sun">
        <vector name="direction" value="-0.3, 0.4, -1"/>
        <rgb name="irradiance" value="0.8"/>
    </emitter>
    <emitter type="constant" id="sky"><rgb name="radiance" value="0.2, 0.3, 0.4"/></emitter>
</scene>"#;

/// The scene under `integrator` (`path` or `bdpt`, max depth 3).
fn scene(integrator: &str) -> Scene {
    let block = format!(r#"<integrator type="{integrator}"><integer name="max_depth" value="3"/></integrator>"#);
    xml::load_str(&SCENE.replace("INTEGRATOR", &block), Path::new("."), &[]).expect("appearance test scene")
}

fn settings(h: f64) -> FdSettings {
    FdSettings { h, spp: 16, batches: 10, terms: terms("all"), ..FdSettings::default() }
}

fn check(integrator: &str, spec: &str, h: f64) {
    let scene = scene(integrator);
    let parsed = ParamSpec::parse(spec, &scene).unwrap_or_else(|e| panic!("{spec}: {e}"));
    check_spec_fd(&format!("{spec} ({integrator})"), &scene, &parsed, &settings(h));
}

#[test]
fn diffuse_albedo_matches_fd() {
    check("path", "albedo:ball", 0.02);
    check("path", "albedo:ball:g", 0.02);
}

#[test]
fn plastic_values_match_fd() {
    check("path", "albedo:floor:b", 0.02);
    check("path", "specular:floor", 0.02);
}

/// A rough copper ball on a grey floor under the panel and the sky only: the delta
/// lights' highlights on the ball make ∂f/∂α spiky (D ∝ α⁻² at its peak), and the
/// roughness changes how directions are sampled, so two renders at α ± h decorrelate
/// and the reference needs a smooth integrand to be sharp.
#[test]
fn conductor_values_match_fd() {
    let mut scene = scene("path");
    scene.emitters.iter_mut().for_each(|e| match e {
        isopath_render::emitter::Emitter::Point { intensity: c, .. }
        | isopath_render::emitter::Emitter::Directional { irradiance: c, .. } => *c = isopath_render::Color::splat(0.0),
        isopath_render::emitter::Emitter::Spot(s) => s.intensity = isopath_render::Color::splat(0.0),
        _ => {}
    });
    let spec = ParamSpec::parse("roughness:metal", &scene).unwrap();
    check_spec_fd("roughness:metal (path, panel and sky)", &scene, &spec, &FdSettings { spp: 256, batches: 16, ..settings(0.08) });
    check("path", "specular:metal:r", 0.02);
}

#[test]
fn every_emitter_kind_matches_fd() {
    for spec in ["emitter:panel", "emitter:lamp:r", "emitter:spot", "emitter:sun:b", "emitter:sky"] {
        check("path", spec, 0.05);
    }
}

#[test]
fn bidirectional_appearance_matches_fd() {
    for (spec, h) in
        [("albedo:ball", 0.02), ("albedo:floor", 0.02), ("specular:metal", 0.02), ("emitter:panel:g", 0.05), ("emitter:lamp", 0.05)]
    {
        check("bdpt", spec, h);
    }
}

/// Nothing moves: the planner prepares the interior term and neither boundary term.
#[test]
fn appearance_alone_prepares_no_boundary_term() {
    let scene = scene("path");
    for spec in ["albedo:ball", "roughness:metal", "emitter:lamp"] {
        let (space, selected) = ParamSpec::parse(spec, &scene).unwrap().space(&scene);
        let dir = move |k: u32| if selected.contains(&k) { 1.0 } else { 0.0 };
        let d = derivative_image(&Context::new(&scene, &space, 2, 1), &terms("all"), &dir);
        let ran: Vec<&str> = d.reports.iter().filter(|r| r.ran).map(|r| r.name.as_str()).collect();
        assert_eq!(ran, ["interior"], "{spec}: {:?}", d.reports);
        assert!(d.pixels.iter().flatten().any(|&v| v != 0.0), "{spec}: the image depends on it");
    }
}

/// One backward pass fills the translation, albedo and emission entries of one buffer:
/// each entry equals the adjoint-weighted sum of its own derivative image with the same
/// samples (interior term: same streams in both drivers).
#[test]
fn one_gradient_buffer_holds_geometry_and_appearance() {
    let scene = scene("path");
    let ball = scene.shapes.iter().position(|s| s.name == "ball").unwrap();
    let mut space = isopath_estimators::ParamSpace::new();
    let t = space.add_translation(ball, glam::DVec3::X).first;
    let albedo = space.add_bsdf_param(&scene, scene.shapes[ball].bsdf, isopath_render::bsdf::BsdfParam::Reflectance).first;
    let lamp = scene.emitter_names.iter().position(|n| n == "lamp").unwrap() as u32;
    let light = space.add_emission(&scene, lamp).first;
    assert_eq!((t, albedo, light, space.len()), (0, 1, 4, 7));
    let n = scene.film.width * scene.film.height;
    let adjoint: Vec<[f32; 3]> = (0..n).map(|i| [1.0, 0.5 + (i % 7) as f32 * 0.1, -0.25]).collect();
    let interior = TermRegistry::builtin().parse("interior", &TermOptions::images()).unwrap();
    let ctx = Context::new(&scene, &space, 4, 9);
    let mut grad = GradBuffer::<f32>::new(space.len(), SHARDS);
    gradient(&ctx, &interior, &adjoint, &mut grad);
    let g = grad.reduce();
    for j in 0..space.len() as u32 {
        let d = derivative_image(&ctx, &interior, &move |k| if k == j { 1.0 } else { 0.0 });
        let want: f64 = d.pixels.iter().zip(&adjoint).map(|(p, a)| (0..3).map(|c| p[c] * a[c] as f64).sum::<f64>()).sum();
        let got = g[j as usize] as f64;
        assert!((got - want).abs() <= 1e-4 * want.abs() + 1e-6, "entry {j}: gradient {got} against image {want}");
        assert!(want != 0.0, "entry {j} has a derivative");
    }
}

#[test]
fn what_cannot_be_differentiated_is_refused_by_name() {
    let scene = scene("path");
    let err = |spec: &str| ParamSpec::parse(spec, &scene).err().unwrap_or_else(|| panic!("{spec} should be refused"));
    assert!(err("roughness:floor").contains("tabulated"), "{}", err("roughness:floor"));
    assert!(err("roughness:ball").contains("no such parameter"));
    assert!(err("albedo:metal").contains("no such parameter"));
    assert!(err("albedo:ball:x").contains("'x' is neither a channel"), "{}", err("albedo:ball:x"));
    assert!(err("roughness:metal:r").contains("no channels"));
    assert!(err("emitter:ball").contains("not an emitter"));
    assert!(err("emitter:nowhere").contains("no emitter has id 'nowhere'"));
    let bdpt = self::scene("bdpt");
    let black = ParamSpec::parse("albedo:panel", &bdpt).expect("a black diffuse panel has an albedo");
    assert!(black.check_differentiable(&bdpt).is_ok());
    let mut dark = self::scene("bdpt");
    if let isopath_render::emitter::Emitter::Point { intensity, .. } =
        &mut dark.emitters[dark.emitter_names.iter().position(|n| n == "lamp").unwrap()]
    {
        intensity.g = 0.0;
    }
    let spec = ParamSpec::parse("emitter:lamp", &dark).unwrap();
    assert!(spec.check_differentiable(&dark).unwrap_err().contains("emits nothing"));
    assert!(ParamSpec::parse("emitter:lamp:r", &dark).unwrap().check_differentiable(&dark).is_ok());
}

/// A 4×3×2 RGB grid with distinct smooth values, written as a 3-channel `.vol` in a
/// fresh folder; returns the folder.
fn albedo_grid_folder(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("isopath-appearance-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let res = [4usize, 3, 2];
    let mut data = Vec::new();
    for k in 0..res[2] {
        for j in 0..res[1] {
            for i in 0..res[0] {
                data.extend([0.2 + 0.15 * i as f32, 0.3 + 0.2 * j as f32, 0.8 - 0.3 * k as f32 - 0.05 * i as f32]);
            }
        }
    }
    let grid = isopath_sdf::VolGrid { res, channels: 3, bbox: [0.0, 0.0, 0.0, 1.0, 1.0, 1.0], data };
    isopath_sdf::write_vol(dir.join("albedo.vol"), &grid).unwrap();
    dir
}

/// The cap of a sphere of radius 10 touching z = 0 fills the view of a camera looking
/// down, under a uniform sky, its albedo the grid of [`albedo_grid_folder`] over
/// x, y ∈ [−1, 1], z ∈ [−0.5, 0.5]: nothing but the cap is seen, so a motion of the
/// "slab" has no silhouette, and its derivative is the interior term's alone.
fn slab_in_albedo_grid(dir: &Path) -> Scene {
    let xml = r#"<scene version="3.0.0">
        <integrator type="path"><integer name="max_depth" value="2"/></integrator>
        <sensor type="perspective">
            <float name="fov" value="50"/>
            <transform name="to_world"><lookat origin="0.1, -0.2, 2" target="0.1, -0.2, 0" up="0, 1, 0"/></transform>
            <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
            <film type="hdrfilm"><integer name="width" value="20"/><integer name="height" value="20"/><rfilter type="box"/></film>
        </sensor>
        <shape type="sphere" id="slab">
            <point name="center" value="0, 0, -10"/><float name="radius" value="10"/>
            <bsdf type="diffuse">
                <texture type="volume" name="reflectance">
                    <volume type="gridvolume" name="volume">
                        <string name="filename" value="albedo.vol"/>
                        <transform name="to_world"><scale x="2" y="2" z="1"/><translate x="-1" y="-1" z="-0.5"/></transform>
                    </volume>
                </texture>
            </bsdf>
        </shape>
        <emitter type="constant" id="sky"><rgb name="radiance" value="1"/></emitter>
    </scene>"#;
    xml::load_str(xml, dir, &[]).expect("slab scene")
}

/// One voxel, one channel of every voxel, and every voxel of the grid.
#[test]
fn volume_texture_voxels_match_fd() {
    let dir = albedo_grid_folder("voxels");
    let scene = slab_in_albedo_grid(&dir);
    for spec in ["albedo:slab:1,1,1", "albedo:slab:2,1,0:g", "albedo:slab:b", "albedo:slab"] {
        let parsed = ParamSpec::parse(spec, &scene).unwrap_or_else(|e| panic!("{spec}: {e}"));
        check_spec_fd(spec, &scene, &parsed, &settings(0.02));
    }
    assert!(ParamSpec::parse("albedo:slab:4,0,0", &scene).unwrap_err().contains("outside the 4×3×2 texture"));
    assert!(ParamSpec::parse("albedo:slab:1,1", &scene).unwrap_err().contains("i,j,k"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The slab rises through its fixed albedo grid: each seen point slides up its camera
/// ray and reads the grid elsewhere, a derivative that exists only through the volume
/// texture's spatial gradient (M56). With a constant albedo it vanishes.
#[test]
fn a_surface_moving_through_its_volume_texture_matches_fd() {
    let dir = albedo_grid_folder("moving");
    let scene = slab_in_albedo_grid(&dir);
    let spec = ParamSpec::parse("translate:slab:z", &scene).unwrap();
    let r = check_spec_fd("slab rising through its albedo grid", &scene, &spec, &FdSettings { terms: terms("interior"), ..settings(1e-3) });
    assert!(r.fd_sum.abs() > 1.0, "the grid varies along z: {}", r.fd_sum);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A 5×4 bitmap on the floor rectangle (uv over the whole floor) seen from above under
/// the sky: one texel, one channel of one texel, and every texel against FD.
#[test]
fn bitmap_texels_match_fd() {
    let dir = std::env::temp_dir().join(format!("isopath-appearance-bitmap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = (0..20).map(|i| [0.1 + 0.04 * i as f32, 0.6 - 0.02 * i as f32, 0.3]).collect();
    let image = isopath_render::film::Image { width: 5, height: 4, data };
    isopath_render::image_io::write_exr(&image, &dir.join("floor.exr")).unwrap();
    let xml = r#"<scene version="3.0.0">
        <integrator type="path"><integer name="max_depth" value="2"/></integrator>
        <sensor type="perspective">
            <float name="fov" value="60"/>
            <transform name="to_world"><lookat origin="0, 0, 1.5" target="0, 0, 0" up="0, 1, 0"/></transform>
            <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
            <film type="hdrfilm"><integer name="width" value="20"/><integer name="height" value="20"/><rfilter type="box"/></film>
        </sensor>
        <shape type="rectangle" id="floor">
            <bsdf type="diffuse">
                <texture type="bitmap" name="reflectance"><string name="filename" value="floor.exr"/></texture>
            </bsdf>
        </shape>
        <emitter type="constant" id="sky"><rgb name="radiance" value="1"/></emitter>
    </scene>"#;
    let scene = xml::load_str(xml, &dir, &[]).expect("bitmap scene");
    for spec in ["albedo:floor:2,1", "albedo:floor:3,2:r", "albedo:floor"] {
        let parsed = ParamSpec::parse(spec, &scene).unwrap_or_else(|e| panic!("{spec}: {e}"));
        check_spec_fd(spec, &scene, &parsed, &settings(0.02));
    }
    assert!(ParamSpec::parse("albedo:floor:5,0", &scene).unwrap_err().contains("outside the 5×4 texture"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An 8×4 environment map lighting a diffuse ball on a floor: every texel, one texel, one
/// channel of one texel against FD (seen directly, through NEE and through BSDF samples).
#[test]
fn environment_map_texels_match_fd() {
    let dir = std::env::temp_dir().join(format!("isopath-appearance-envmap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = (0..32).map(|i| [0.2 + 0.05 * i as f32, 1.5 - 0.04 * i as f32, 0.5 + (i % 3) as f32 * 0.3]).collect();
    isopath_render::image_io::write_exr(&isopath_render::film::Image { width: 8, height: 4, data }, &dir.join("sky.exr")).unwrap();
    let xml = r#"<scene version="3.0.0">
        <integrator type="path"><integer name="max_depth" value="3"/></integrator>
        <sensor type="perspective">
            <float name="fov" value="60"/>
            <transform name="to_world"><lookat origin="0, -2, 1" target="0, 0, 0.3" up="0, 0, 1"/></transform>
            <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
            <film type="hdrfilm"><integer name="width" value="20"/><integer name="height" value="20"/><rfilter type="box"/></film>
        </sensor>
        <shape type="rectangle"><transform name="to_world"><scale x="1.5" y="1.5"/></transform>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf></shape>
        <shape type="sphere"><point name="center" value="0, 0, 0.3"/><float name="radius" value="0.3"/>
            <bsdf type="roughplastic"><float name="alpha" value="0.3"/></bsdf></shape>
        <emitter type="envmap" id="sky"><string name="filename" value="sky.exr"/>
            <transform name="to_world"><rotate x="1" angle="90"/></transform></emitter>
    </scene>"#;
    let scene = xml::load_str(xml, &dir, &[]).expect("envmap scene");
    for spec in ["emitter:sky", "emitter:sky:3,1", "emitter:sky:5,2:g"] {
        let parsed = ParamSpec::parse(spec, &scene).unwrap_or_else(|e| panic!("{spec}: {e}"));
        check_spec_fd(spec, &scene, &parsed, &settings(0.05));
    }
    assert!(ParamSpec::parse("emitter:sky:8,0", &scene).unwrap_err().contains("outside the 8×4 environment map"));
    let mut bdpt = scene.clone();
    bdpt.set_integrator(isopath_render::scene::IntegratorKind::Bdpt);
    assert!(ParamSpec::parse("emitter:sky", &bdpt).unwrap().check_differentiable(&bdpt).unwrap_err().contains("environment-map texels"));
    std::fs::remove_dir_all(&dir).unwrap();
}
