//! The `derivative` binary on the camera's pose: a rotation's derivative image on the
//! camera-pose scene runs all three terms (meshes' edges in the primary term, their
//! shadows in the secondary), and a motion it cannot follow is refused by name.

mod common;

use common::derivative;

const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/camera_pose.xml");

#[test]
fn a_camera_rotation_runs_every_term_over_the_meshes() {
    let dir = std::env::temp_dir().join(format!("isopath-camera-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("rotate.exr");
    let (ok, text) = derivative(&[SCENE, "-D", "res=16", "--param", "camera:rotate:y", "--spp", "4", "-o", out.to_str().unwrap()]);
    assert!(ok, "{text}");
    let line = |term: &str| text.lines().find(|l| l.trim_start().starts_with(term)).unwrap_or_else(|| panic!("no {term} line in:\n{text}"));
    assert!(line("primary").contains("mesh and primitive edges"), "{}", line("primary"));
    assert!(line("secondary").contains("terminator edge"), "{}", line("secondary"));
    let image = isopath_render::image_io::read_exr(&out).unwrap();
    assert!(image.data.iter().all(|p| p.iter().all(|v| v.is_finite())) && image.data.iter().any(|p| p[0] != 0.0));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn camera_motion_that_cannot_be_followed_is_refused() {
    let (ok, text) = derivative(&[SCENE, "-D", "res=8", "--param", "camera:spin:y", "--spp", "1"]);
    assert!(!ok && text.contains("camera:translate:x|y|z"), "{text}");
    let (ok, text) = derivative(&[SCENE, "-D", "res=8", "--param", "camera:rotate:y", "--integrator", "bdpt", "--spp", "1"]);
    assert!(!ok && text.contains("path integrator only"), "{text}");
}
