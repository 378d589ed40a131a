//! `render SCENE.xml [--spp N] [--seed S] [--threads T] [-D name=value]… [-o OUT.exr|OUT.png]`
//!
//! Renders a Mitsuba 3 style scene file with the integrator it names (`path`, `direct`,
//! `bdpt`) and writes an EXR (f32 linear RGB) or a PNG (sRGB), by extension (default
//! `render.exr`). `-D name=value` overrides a `<default>` like Mitsuba's `-D`.

use std::path::PathBuf;
use std::process::ExitCode;

use isopath_render::image_io::write_image;
use isopath_render::{render, xml, RenderOptions};

fn usage() -> ExitCode {
    eprintln!("usage: render SCENE.xml [--spp N] [--seed S] [--threads T] [-D name=value]... [-o OUT.exr|OUT.png]");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let mut scene_path = None;
    let mut out = PathBuf::from("render.exr");
    let mut opts = RenderOptions { progress: true, ..Default::default() };
    let mut params = Vec::new();
    while let Some(a) = args.next() {
        let mut value = |name: &str| match args.next() {
            Some(v) => Ok(v),
            None => Err(format!("{name} needs a value")),
        };
        let r: Result<(), String> = match a.as_str() {
            "--spp" => value("--spp").and_then(|v| v.parse().map(|n| opts.spp = Some(n)).map_err(|_| format!("bad --spp '{v}'"))),
            "--seed" => value("--seed").and_then(|v| v.parse().map(|n| opts.seed = Some(n)).map_err(|_| format!("bad --seed '{v}'"))),
            "--threads" => {
                value("--threads").and_then(|v| v.parse().map(|n| opts.threads = Some(n)).map_err(|_| format!("bad --threads '{v}'")))
            }
            "-o" => value("-o").map(|v| out = PathBuf::from(v)),
            "-D" => value("-D").and_then(|v| match v.split_once('=') {
                Some((k, val)) => {
                    params.push((k.to_string(), val.to_string()));
                    Ok(())
                }
                None => Err(format!("-D needs name=value, got '{v}'")),
            }),
            "-h" | "--help" => return usage(),
            s if s.starts_with('-') => Err(format!("unknown option {s}")),
            s => {
                if scene_path.is_some() {
                    Err("only one scene file".to_string())
                } else {
                    scene_path = Some(PathBuf::from(s));
                    Ok(())
                }
            }
        };
        if let Err(e) = r {
            eprintln!("render: {e}");
            return usage();
        }
    }
    let Some(scene_path) = scene_path else { return usage() };
    let scene = match xml::load_file(&scene_path, &params) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("render: {e}");
            return ExitCode::FAILURE;
        }
    };
    let result = render(&scene, &opts);
    let s = result.stats;
    eprintln!(
        "render: {}×{} px, {} samples in {:.2} s ({:.2} M samples/s){}",
        scene.film.width,
        scene.film.height,
        s.samples,
        s.seconds,
        s.samples as f64 / s.seconds.max(1e-9) / 1e6,
        if s.nonfinite > 0 { format!(", {} non-finite samples set to 0", s.nonfinite) } else { String::new() }
    );
    if let Err(e) = write_image(&result.image, &out) {
        eprintln!("render: {e}");
        return ExitCode::FAILURE;
    }
    eprintln!("render: wrote {}", out.display());
    ExitCode::SUCCESS
}
