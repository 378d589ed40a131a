//! Scene-file tests: a complete Mitsuba-style file loads with the documented
//! conventions, and a table of malformed files is refused with line and reason.

use std::path::Path;

use glam::DVec3;
use isopath_render::scene::IntegratorKind;
use isopath_render::shape::Geometry;
use isopath_render::xml::load_str;
use isopath_render::{render, RenderOptions};
use isopath_sdf::ImplicitSurface;

const GOOD: &str = r#"<?xml version="1.0"?>
<scene version="3.0.0">
    <default name="spp" value="8"/>
    <default name="res" value="24"/>
    <integrator type="path">
        <integer name="max_depth" value="3"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, -3, 1" target="0, 0, 0.3" up="0, 0, 1"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
            <integer name="seed" value="3"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="16"/>
            <rfilter type="tent"/>
        </film>
    </sensor>
    <bsdf type="twosided" id="floor">
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.5, 0.4"/></bsdf>
    </bsdf>
    <bsdf type="roughplastic" id="plastic">
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.2"/>
        <string name="int_ior" value="bk7"/>
        <rgb name="diffuse_reflectance" value="0.2, 0.3, 0.8"/>
    </bsdf>
    <shape type="rectangle">
        <transform name="to_world"><scale value="4"/></transform>
        <ref id="floor"/>
    </shape>
    <shape type="sphere" id="ball">
        <point name="center" x="0" y="0" z="0.4"/>
        <float name="radius" value="0.4"/>
        <ref id="plastic"/>
    </shape>
    <shape type="implicit">
        <surface type="csg">
            <string name="op" value="difference"/>
            <float name="smoothness" value="0.02"/>
            <surface type="box"><point name="center" value="1, 0, 0.25"/><vector name="half_size" value="0.25, 0.25, 0.25"/></surface>
            <surface type="sphere"><point name="center" value="1, 0, 0.5"/><float name="radius" value="0.2"/></surface>
        </surface>
        <bsdf type="roughconductor"><float name="alpha" value="0.3"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="180"/>
            <scale x="0.5" y="0.5"/>
            <translate z="2"/>
        </transform>
        <emitter type="area"><rgb name="radiance" value="8"/></emitter>
    </shape>
    <emitter type="constant"><rgb name="radiance" value="0.05"/></emitter>
</scene>
"#;

#[test]
fn good_scene_loads_with_mitsuba_conventions_and_renders() {
    let scene = load_str(GOOD, Path::new("."), &[]).unwrap();
    assert_eq!(scene.integrator.kind, IntegratorKind::Path);
    assert_eq!(scene.integrator.max_depth, 3);
    assert_eq!((scene.film.width, scene.film.height), (24, 16));
    assert_eq!(scene.sampler.spp, 8);
    assert_eq!(scene.sampler.seed, 3);
    assert_eq!(scene.shapes.len(), 4);
    assert_eq!(scene.emitters.len(), 2);
    assert!(scene.shapes[1].is_implicit() && scene.shapes[2].is_implicit());
    assert_eq!(scene.shapes[1].name, "ball");
    // The light: rotate, then scale, then translate (each op applied after the
    // previous ones): a 1×1 square at z = 2 facing down (−z).
    let light = &scene.shapes[3];
    assert!(light.emitter.is_some());
    let Geometry::Rectangle(t) = &light.geometry else { panic!() };
    assert!((t.point(DVec3::new(1.0, 1.0, 0.0)) - DVec3::new(0.5, -0.5, 2.0)).length() < 1e-12);
    assert!((t.normal(DVec3::Z).normalize() - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
    assert!((light.area() - 1.0).abs() < 1e-12);
    // The camera looks along +y at (0, 0, 0.3) with fov_x = 40°.
    assert!((scene.camera.fov_x_deg - 40.0).abs() < 1e-9);
    let c = scene.camera.direction(0.5, 0.5);
    assert!((c - (DVec3::new(0.0, 3.0, -0.7)).normalize()).length() < 1e-9);
    // Film x grows to the right: the top-left corner looks to −x and up.
    let tl = scene.camera.direction(0.0, 0.0);
    assert!(tl.x < 0.0 && tl.z > c.z);
    // `$spp` overridden by a caller parameter.
    let s2 = load_str(GOOD, Path::new("."), &[("spp".into(), "2".into())]).unwrap();
    assert_eq!(s2.sampler.spp, 2);
    let out = render(&scene, &RenderOptions::default());
    assert_eq!(out.stats.nonfinite, 0);
    let m = out.image.mean();
    assert!(m.iter().all(|v| *v > 0.01 && *v < 10.0), "mean {m:?}");
}

/// An area emitter lights only the side its normal points to: the same rectangle
/// light facing away from the floor (no rotation: normal +z) leaves the floor dark.
#[test]
fn area_emitter_is_one_sided() {
    let scene = |rot: &str| {
        format!(
            r#"<scene version="3.0.0">
  <integrator type="direct"/>
  <sensor type="perspective"><float name="fov" value="30"/>
    <transform name="to_world"><lookat origin="0,-3,1" target="0,0,0" up="0,0,1"/></transform>
    <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/><rfilter type="box"/></film>
  </sensor>
  <shape type="rectangle"><transform name="to_world"><scale value="3"/></transform></shape>
  <shape type="rectangle"><transform name="to_world">{rot}<scale value="0.3"/><translate z="1.5"/></transform>
    <emitter type="area"><rgb name="radiance" value="10"/></emitter></shape>
</scene>"#
        )
    };
    let down = load_str(&scene(r#"<rotate x="1" angle="180"/>"#), Path::new("."), &[]).unwrap();
    let up = load_str(&scene(""), Path::new("."), &[]).unwrap();
    let lit = render(&down, &RenderOptions::default()).image.mean()[0];
    let dark = render(&up, &RenderOptions::default()).image.mean()[0];
    assert!(lit > 0.05, "light facing the floor: {lit}");
    assert_eq!(dark, 0.0, "light facing away must not light the floor");
}

/// `fov_axis`: the same fov along y on a 2:1 film gives fov_x = 2 atan(2 tan(fov/2)).
#[test]
fn fov_axis_conversion() {
    let s = |axis: &str| {
        let text = format!(
            r#"<scene version="3.0.0"><sensor type="perspective"><float name="fov" value="30"/><string name="fov_axis" value="{axis}"/>
            <film type="hdrfilm"><integer name="width" value="20"/><integer name="height" value="10"/></film></sensor></scene>"#
        );
        load_str(&text, Path::new("."), &[]).unwrap().camera.fov_x_deg
    };
    let want_y = 2.0 * (2.0 * 15f64.to_radians().tan()).atan().to_degrees();
    assert!((s("x") - 30.0).abs() < 1e-9);
    assert!((s("y") - want_y).abs() < 1e-9);
    assert!((s("larger") - 30.0).abs() < 1e-9);
    assert!((s("smaller") - want_y).abs() < 1e-9);
}

/// Malformed files and the error each must produce: (description, file, line, message fragment).
#[test]
fn malformed_files_are_refused_with_line_and_reason() {
    let sensor = r#"<sensor type="perspective"><float name="fov" value="30"/></sensor>"#;
    let cases: Vec<(&str, String, Option<u32>, &str)> = vec![
        ("XML syntax", "<scene version=\"3.0.0\">\n<shape type=\"cube\">\n</scene>".into(), Some(3), "malformed XML"),
        ("wrong root", "<shapes/>".into(), Some(1), "root element must be <scene>"),
        ("no sensor", "<scene version=\"3.0.0\"/>".into(), None, "no <sensor>"),
        ("unknown bsdf plugin", format!("<scene>\n{sensor}\n<bsdf type=\"velvet\"/>\n</scene>"), Some(3), "unknown bsdf plugin 'velvet'"),
        ("unknown shape plugin", format!("<scene>\n{sensor}\n<shape type=\"serialized\"/>\n</scene>"), Some(3), "unknown shape plugin 'serialized'"),
        ("mesh without filename", format!("<scene>\n{sensor}\n<shape type=\"obj\"/>\n</scene>"), Some(3), "needs 'filename'"),
        ("unknown integrator", format!("<scene>\n<integrator type=\"volpath\"/>\n{sensor}</scene>"), Some(2), "unknown integrator plugin 'volpath'"),
        ("second integrator", format!("<scene>\n<integrator type=\"path\"/>\n<integrator type=\"bdpt\"/>\n{sensor}</scene>"), Some(3), "only one <integrator>"),
        ("translate value", format!("<scene>\n{sensor}\n<shape type=\"cube\">\n<transform name=\"to_world\">\n<translate value=\"1, 2\"/>\n</transform>\n</shape>\n</scene>"), Some(5), "needs 3 numbers"),
        ("unknown element", format!("<scene>\n{sensor}\n<medium type=\"homogeneous\"/>\n</scene>"), Some(3), "unsupported element <medium>"),
        ("missing type", format!("<scene>\n{sensor}\n<shape/>\n</scene>"), Some(3), "missing the attribute 'type'"),
        ("missing file", format!("<scene>\n{sensor}\n<shape type=\"sdfgrid\">\n<string name=\"filename\" value=\"no_such.vol\"/>\n</shape>\n</scene>"), Some(4), "file not found"),
        ("missing envmap", format!("<scene>\n{sensor}\n<emitter type=\"envmap\">\n<string name=\"filename\" value=\"sky.exr\"/>\n</emitter>\n</scene>"), Some(4), "file not found"),
        ("bad number", format!("<scene>\n{sensor}\n<shape type=\"sphere\">\n<float name=\"radius\" value=\"big\"/>\n</shape>\n</scene>"), Some(4), "<float> value is not valid: 'big'"),
        ("wrong property type", format!("<scene>\n{sensor}\n<shape type=\"sphere\">\n<string name=\"radius\" value=\"1\"/>\n</shape>\n</scene>"), Some(4), "property 'radius' of <shape type=\"sphere\"> must be a float"),
        ("unused property", format!("<scene>\n{sensor}\n<bsdf type=\"diffuse\">\n<rgb name=\"reflectanse\" value=\"0.5\"/>\n</bsdf>\n</scene>"), Some(4), "unused property 'reflectanse'"),
        ("undefined parameter", "<scene>\n<sensor type=\"perspective\">\n<float name=\"fov\" value=\"$fov\"/>\n</sensor>\n</scene>".into(), Some(3), "undefined parameter $fov"),
        ("unknown reference", format!("<scene>\n{sensor}\n<shape type=\"cube\">\n<ref id=\"gold\"/>\n</shape>\n</scene>"), Some(4), "unknown reference id 'gold'"),
        ("top-level area emitter", format!("<scene>\n{sensor}\n<emitter type=\"area\"/>\n</scene>"), Some(3), "must be nested inside a <shape>"),
        ("area emitter on a grid", format!("<scene>\n{sensor}\n<shape type=\"sdfgrid\">\n<integer name=\"res_x\" value=\"2\"/><integer name=\"res_y\" value=\"2\"/><integer name=\"res_z\" value=\"2\"/>\n<string name=\"data\" value=\"1 1 1 1 -1 -1 -1 -1\"/>\n<emitter type=\"area\"/>\n</shape>\n</scene>"), Some(3), "cannot be attached to a 'sdfgrid'"),
        ("unknown grid interpolation", format!("<scene>\n{sensor}\n<shape type=\"sdfgrid\">\n<integer name=\"res_x\" value=\"2\"/><integer name=\"res_y\" value=\"2\"/><integer name=\"res_z\" value=\"2\"/>\n<string name=\"data\" value=\"1 1 1 1 -1 -1 -1 -1\"/>\n<string name=\"interpolation\" value=\"bicubic\"/>\n</shape>\n</scene>"), Some(6), "unknown interpolation 'bicubic' (cubic, cubic_interpolating, linear)"),
        ("inline grid size", format!("<scene>\n{sensor}\n<shape type=\"sdfgrid\">\n<integer name=\"res_x\" value=\"2\"/><integer name=\"res_y\" value=\"2\"/><integer name=\"res_z\" value=\"2\"/>\n<string name=\"data\" value=\"1 2 3\"/>\n</shape>\n</scene>"), Some(5), "sdfgrid data has 3 values"),
        ("bad rfilter", "<scene>\n<sensor type=\"perspective\"><float name=\"fov\" value=\"30\"/>\n<film type=\"hdrfilm\">\n<rfilter type=\"lanczos\"/>\n</film></sensor>\n</scene>".into(), Some(4), "unknown rfilter plugin 'lanczos'"),
        ("unsupported sampler", "<scene>\n<sensor type=\"perspective\"><float name=\"fov\" value=\"30\"/>\n<sampler type=\"stratified\"/>\n</sensor>\n</scene>".into(), Some(3), "unknown sampler plugin 'stratified'"),
        ("bad transform op", format!("<scene>\n{sensor}\n<shape type=\"cube\">\n<transform name=\"to_world\">\n<shear value=\"1\"/>\n</transform>\n</shape>\n</scene>"), Some(5), "unknown transform operation <shear>"),
        ("singular transform", format!("<scene>\n{sensor}\n<shape type=\"cube\">\n<transform name=\"to_world\">\n<scale x=\"0\"/>\n</transform>\n</shape>\n</scene>"), Some(4), "singular transform"),
        ("degenerate lookat", "<scene>\n<sensor type=\"perspective\"><float name=\"fov\" value=\"30\"/>\n<transform name=\"to_world\">\n<lookat origin=\"0,0,1\" target=\"0,0,0\" up=\"0,0,1\"/>\n</transform></sensor>\n</scene>".into(), Some(4), "degenerate <lookat>"),
        ("negative radius", format!("<scene>\n{sensor}\n<shape type=\"sphere\">\n<float name=\"radius\" value=\"-1\"/>\n</shape>\n</scene>"), Some(4), "must be positive"),
        ("two environments", format!("<scene>\n{sensor}\n<emitter type=\"constant\"/>\n<emitter type=\"constant\"/>\n</scene>"), Some(4), "only one infinite emitter"),
        ("texture", format!("<scene>\n{sensor}\n<bsdf type=\"diffuse\">\n<texture type=\"bitmap\" name=\"reflectance\"/>\n</bsdf>\n</scene>"), Some(4), "bitmap needs 'filename'"),
        ("duplicate property", format!("<scene>\n{sensor}\n<shape type=\"sphere\">\n<float name=\"radius\" value=\"1\"/>\n<float name=\"radius\" value=\"2\"/>\n</shape>\n</scene>"), Some(5), "given twice"),
        ("anisotropic", format!("<scene>\n{sensor}\n<bsdf type=\"roughconductor\">\n<float name=\"alpha_u\" value=\"0.1\"/>\n<float name=\"alpha_v\" value=\"0.3\"/>\n</bsdf>\n</scene>"), Some(4), "anisotropic roughness"),
        ("named conductor", format!("<scene>\n{sensor}\n<bsdf type=\"roughconductor\">\n<string name=\"material\" value=\"Gold\"/>\n</bsdf>\n</scene>"), Some(4), "unknown conductor material 'Gold'"),
        ("csg arity", format!("<scene>\n{sensor}\n<shape type=\"implicit\">\n<surface type=\"csg\"><string name=\"op\" value=\"union\"/>\n<surface type=\"sphere\"/>\n</surface>\n</shape>\n</scene>"), Some(4), "exactly two nested <surface>"),
        ("bad fov axis", "<scene>\n<sensor type=\"perspective\"><float name=\"fov\" value=\"30\"/>\n<string name=\"fov_axis\" value=\"z\"/>\n</sensor>\n</scene>".into(), Some(3), "unknown fov_axis 'z'"),
        ("no fov", "<scene>\n<sensor type=\"perspective\">\n</sensor>\n</scene>".into(), Some(2), "needs 'fov'"),
        ("spot beam wider than cutoff", format!("<scene>\n{sensor}\n<emitter type=\"spot\">\n<float name=\"cutoff_angle\" value=\"20\"/>\n<float name=\"beam_width\" value=\"30\"/>\n</emitter>\n</scene>"), Some(5), "beam_width must not exceed cutoff_angle"),
        ("spot cutoff over 90", format!("<scene>\n{sensor}\n<emitter type=\"spot\">\n<float name=\"cutoff_angle\" value=\"120\"/>\n</emitter>\n</scene>"), Some(4), "at most 90 degrees"),
        ("spot texture", format!("<scene>\n{sensor}\n<emitter type=\"spot\">\n<texture type=\"checkerboard\" name=\"texture\"/>\n</emitter>\n</scene>"), Some(4), "unused property 'texture'"),
        ("directional two placements", format!("<scene>\n{sensor}\n<emitter type=\"directional\">\n<vector name=\"direction\" value=\"0,0,-1\"/>\n<transform name=\"to_world\"><rotate x=\"1\" angle=\"10\"/></transform>\n</emitter>\n</scene>"), Some(4), "'direction' or 'to_world', not both"),
        ("directional zero direction", format!("<scene>\n{sensor}\n<emitter type=\"directional\">\n<vector name=\"direction\" value=\"0,0,0\"/>\n</emitter>\n</scene>"), Some(4), "non-zero vector"),
    ];
    let mut failures = Vec::new();
    for (what, text, line, msg) in &cases {
        match load_str(text, Path::new("/nonexistent-dir"), &[]) {
            Ok(_) => failures.push(format!("{what}: accepted")),
            Err(e) => {
                if e.line != *line || !e.message.contains(msg) {
                    failures.push(format!("{what}: got line {:?} '{}', want line {line:?} containing '{msg}'", e.line, e.message));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{} of {} cases wrong:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// `<matrix>` is row-major and composes with the other operations in file order:
/// scale 2, then the matrix (a translation by (1, 2, 3)), then a 90° rotation about z.
#[test]
fn transform_matrix_and_order() {
    let text = r#"<scene version="3.0.0">
      <sensor type="perspective"><float name="fov" value="30"/></sensor>
      <shape type="cube"><transform name="to_world">
        <scale value="2"/>
        <matrix value="1 0 0 1  0 1 0 2  0 0 1 3  0 0 0 1"/>
        <rotate z="1" angle="90"/>
      </transform></shape></scene>"#;
    let scene = load_str(text, Path::new("."), &[]).unwrap();
    let Geometry::Cube(t) = &scene.shapes[0].geometry else { panic!() };
    // (1,0,0) → scale (2,0,0) → translate (3,2,3) → rotate z 90° (−2,3,3).
    let p = t.point(DVec3::new(1.0, 0.0, 0.0));
    assert!((p - DVec3::new(-2.0, 3.0, 3.0)).length() < 1e-12, "{p:?}");
}

#[test]
fn sdfgrid_interpolation_modes_put_the_samples_at_the_same_nodes() {
    // A 3³ inline grid: the interpolating cubic spline and the trilinear grid both take the
    // sample values at (i, j, k)/(N − 1) of the placed unit cube; the plain cubic spline
    // smooths them; only the trilinear grid refuses derivatives.
    let data: Vec<f64> = (0..27).map(|i| ((i * 7) % 5) as f64 * 0.1 - 0.2).collect();
    let text = |mode: &str| {
        let values: Vec<String> = data.iter().map(|v| v.to_string()).collect();
        format!(
            r#"<scene version="3.0.0"><sensor type="perspective"><float name="fov" value="40"/><film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film></sensor>
            <shape type="sdfgrid"><integer name="res_x" value="3"/><integer name="res_y" value="3"/><integer name="res_z" value="3"/>
            <string name="data" value="{}"/><string name="interpolation" value="{mode}"/>
            <transform name="to_world"><scale value="2"/><translate x="1"/></transform></shape></scene>"#,
            values.join(" ")
        )
    };
    let node_error = |mode: &str| {
        let scene = load_str(&text(mode), Path::new("."), &[]).unwrap();
        let s = scene.shapes[0].implicit().unwrap().clone();
        let mut worst: f64 = 0.0;
        for (id, v) in data.iter().enumerate() {
            let u = DVec3::new((id % 3) as f64, ((id / 3) % 3) as f64, (id / 9) as f64) * 0.5;
            worst = worst.max((s.value(u * 2.0 + DVec3::X) - v).abs());
        }
        (worst, s.param_prefilter().is_some(), s.derivative_limitation().is_some())
    };
    let (e, prefiltered, refused) = node_error("cubic_interpolating");
    assert!(e < 1e-6 && prefiltered && !refused, "cubic_interpolating: node error {e}");
    let (e, prefiltered, refused) = node_error("linear");
    assert!(e < 1e-6 && !prefiltered && refused, "linear: node error {e}");
    let (e, prefiltered, refused) = node_error("cubic");
    assert!(e > 1e-2 && !prefiltered && !refused, "cubic: node error {e}");
}
