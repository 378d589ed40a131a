//! The binaries' command lines: `--help` succeeds and lists the flags; bad values, unknown
//! keys and keys a job would not use are refused with a message naming them and what is
//! accepted. Nothing here renders.

use std::path::PathBuf;
use std::process::{Command, Output};

/// Run a built binary of this crate with `args`.
fn run(exe: &str, args: &[&str]) -> Output {
    Command::new(exe).args(args).output().unwrap_or_else(|e| panic!("cannot run {exe}: {e}"))
}

/// The stderr of a run that must fail with a usage error.
fn refused(exe: &str, args: &[&str]) -> String {
    let out = run(exe, args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{exe} {args:?} should be refused; stderr:\n{stderr}");
    stderr
}

/// Panic unless `text` contains every one of `words`.
fn assert_mentions(text: &str, words: &[&str]) {
    for w in words {
        assert!(text.contains(w), "expected '{w}' in:\n{text}");
    }
}

/// A fresh folder under the system's temporary directory.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("isopath-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn help_exits_zero_and_lists_the_flags() {
    let binaries: &[(&str, &[&str])] = &[
        (env!("CARGO_BIN_EXE_render"), &["--spp", "--seed", "--threads", "-D", "-o", "[default: render.exr]"]),
        (
            env!("CARGO_BIN_EXE_derivative"),
            &[
                "--param",
                "--spp",
                "--error",
                "--budget",
                "--terms",
                "--fd",
                "--compare",
                "--boundary-scale",
                "--integrator",
                "-D",
                "-o",
                "[default: all]",
            ],
        ),
        (
            env!("CARGO_BIN_EXE_optimize"),
            &[
                "--resume",
                "--fresh",
                "--target_mesh",
                "--scene",
                "--shape",
                "--view",
                "--terms",
                "--stages",
                "--out",
                "[default: 0:16,40:32,100:64]",
            ],
        ),
        (
            env!("CARGO_BIN_EXE_bench"),
            &["--quick", "--gradient-only", "--grad-sizes", "--grad-terms", "--reference", "--targets", "--fd-sphere", "-o"],
        ),
        (env!("CARGO_BIN_EXE_bidir_bench"), &["--quick", "--res", "--spp", "--seeds", "--ref-spp", "--ref-seeds", "--block", "--csv"]),
        (env!("CARGO_BIN_EXE_secondary_bench"), &["--quick", "--res", "--bidir-only"]),
        (env!("CARGO_BIN_EXE_mesh_to_vol"), &["--res", "--fill", "[default: 32]"]),
        (env!("CARGO_BIN_EXE_exr_diff"), &["-o"]),
        (env!("CARGO_BIN_EXE_neural_fit"), &["--iterations", "--points", "--lr", "--feature-lr", "--levels", "--hidden"]),
    ];
    for (exe, flags) in binaries {
        let out = run(exe, &["--help"]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{exe} --help: {:?}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
        assert_mentions(&stdout, flags);
    }
}

#[test]
fn bad_values_name_the_flag_and_the_accepted_values() {
    let derivative = env!("CARGO_BIN_EXE_derivative");
    let optimize = env!("CARGO_BIN_EXE_optimize");
    assert_mentions(&refused(derivative, &["--integrator", "foo"]), &["--integrator", "foo", "path", "bdpt"]);
    assert_mentions(
        &refused(derivative, &["s.xml", "--param", "offset:a", "--terms", "interior,boundary"]),
        &["--terms", "boundary", "interior", "primary", "secondary"],
    );
    assert_mentions(&refused(derivative, &["s.xml", "--param", "offset:a", "--fd", "-1"]), &["--fd", "positive"]);
    assert_mentions(&refused(derivative, &["s.xml", "--param", "offset:a", "--error", "0.05", "--spp", "4"]), &["--error", "--spp"]);
    assert_mentions(&refused(derivative, &["s.xml", "--param", "offset:a", "--boundary-scale", "0.5"]), &["--boundary-scale", "--spp"]);
    assert_mentions(&refused(optimize, &["--terms", "interiro"]), &["--terms", "interiro", "interior", "primary", "secondary"]);
    assert_mentions(&refused(optimize, &["--stages", "0:16,x"]), &["--stages", "iteration:resolution"]);
    assert_mentions(&refused(optimize, &["--itertions", "3"]), &["--itertions", "--iterations"]);
    assert_mentions(&refused(optimize, &["--spp", "0"]), &["--spp", "≥ 1"]);
    assert_mentions(&refused(env!("CARGO_BIN_EXE_mesh_to_vol"), &["a.obj", "b.vol", "--res", "2"]), &["--res", "≥ 4"]);
}

#[test]
fn keys_that_would_have_no_effect_are_refused() {
    let optimize = env!("CARGO_BIN_EXE_optimize");
    assert_mentions(&refused(optimize, &["--shape", "neural"]), &["shape", "neural", "scene", "id"]);
    assert_mentions(&refused(optimize, &["--scene", "s.xml", "--width", "32"]), &["width", "studio", "scene"]);
    assert_mentions(&refused(optimize, &["--view", "origin=0,0,2 target=0,0,0", "--views", "4"]), &["views", "view"]);
    assert_mentions(&refused(optimize, &["--neural_base", "base.vol"]), &["neural_base", "representation = grid"]);
    assert_mentions(&refused(optimize, &["--albedo_lr", "0.1"]), &["albedo_lr", "optimize_albedo"]);
    assert_mentions(&refused(optimize, &["--environment_lr", "0.1"]), &["environment_lr", "optimize_environment"]);
    assert_mentions(&refused(optimize, &["--optimize_params", "emitter:sky"]), &["optimize_params", "scene"]);
    assert_mentions(&refused(optimize, &["--environment_res", "8,4"]), &["environment_res", "target_environment"]);
    assert_mentions(&refused(optimize, &["--scene", "s.xml", "--target_environment", "procedural"]), &["target_environment", "scene file"]);
    assert_mentions(
        &refused(optimize, &["--representation", "neural", "--optimize_albedo", "true"]),
        &["optimize_albedo", "representation = neural"],
    );
}

#[test]
fn a_corrupt_neural_base_is_refused_before_any_work() {
    let dir = temp_dir("neural-base");
    let base = dir.join("base.vol");
    std::fs::write(&base, b"VOL\x03 not a grid").unwrap();
    let out = run(
        env!("CARGO_BIN_EXE_optimize"),
        &["--representation", "neural", "--neural_base", base.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a corrupt base was accepted:\n{stderr}");
    assert_mentions(&stderr, &["neural_base", "base.vol"]);
    assert!(!dir.join("out").exists(), "nothing is written for a refused job");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn job_file_errors_name_the_file_the_line_and_the_key() {
    let optimize = env!("CARGO_BIN_EXE_optimize");
    let dir = temp_dir("job");
    let job = dir.join("job.cfg");
    std::fs::write(&job, "# a job\niterations = 3\nspp_boundary = 2\n").unwrap();
    let err = refused(optimize, &[job.to_str().unwrap()]);
    assert_mentions(&err, &["job.cfg:3", "unknown key 'spp_boundary'", "target_mesh", "iterations", "terms"]);
    std::fs::write(&job, "grid_half = -0.5\n").unwrap();
    assert_mentions(&refused(optimize, &[job.to_str().unwrap()]), &["job.cfg:1", "grid_half", "positive"]);
    std::fs::write(&job, "terms = interior\nshape = neural\n").unwrap();
    assert_mentions(&refused(optimize, &[job.to_str().unwrap()]), &["shape", "neural", "scene"]);
    let _ = std::fs::remove_dir_all(&dir);
}
