//! The `derivative` binary on appearance parameters: a reflectance's derivative image is
//! written with the interior term alone (the planner skips both boundary terms), and a
//! parameter that does not exist or cannot be differentiated is refused by name.

mod common;

use common::derivative;

const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/sphere_floor.xml");

#[test]
fn an_albedo_derivative_runs_the_interior_term_only() {
    let dir = std::env::temp_dir().join(format!("isopath-appearance-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("albedo.exr");
    let (ok, text) = derivative(&[SCENE, "-D", "res=16", "--param", "albedo:ball:r", "--spp", "4", "-o", out.to_str().unwrap()]);
    assert!(ok, "{text}");
    for term in ["primary", "secondary"] {
        let line = text.lines().find(|l| l.trim_start().starts_with(term)).unwrap_or_else(|| panic!("no {term} line in:\n{text}"));
        assert!(line.contains("skipped"), "{term} should be skipped: {line}");
    }
    assert!(out.exists() && out.with_extension("png").exists());
    let image = isopath_render::image_io::read_exr(&out).unwrap();
    let (r, g): (f64, f64) = image.data.iter().fold((0.0, 0.0), |(r, g), p| (r + p[0] as f64, g + p[1] as f64));
    assert!(r > 0.0 && g == 0.0, "the red albedo brightens red only: sums r {r}, g {g}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unknown_or_undifferentiable_appearance_is_refused() {
    let (ok, text) = derivative(&[SCENE, "-D", "res=8", "--param", "emitter:sun", "--spp", "1"]);
    assert!(!ok && text.contains("no emitter has id 'sun'"), "{text}");
    let (ok, text) = derivative(&[SCENE, "-D", "res=8", "--param", "roughness:ball", "--spp", "1"]);
    assert!(!ok && text.contains("'alpha' cannot be differentiated"), "{text}");
}
