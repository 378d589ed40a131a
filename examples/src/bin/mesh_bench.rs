//! `mesh_bench [--levels L] [--res N] [--spp S] [-o DIR]`: triangle-mesh performance.
//!
//! Subdivides data/meshes/bunny.obj L times (each triangle into 4 at its edge
//! midpoints; L = 4 gives 1.69 M triangles), writes it as binary PLY and two scenes to
//! DIR (default out/mesh_bench): `mesh.xml`, render/scenes/bunny_room.xml with the
//! subdivided bunny, and `mixed.xml`, the same with three 64³ SDF grid spheres
//! (examples/scenes/sphere64.vol) beside the bunny. Measures the BVH build time of the
//! subdivided mesh, primary rays per second (one closest-hit ray per pixel centre, all
//! cores) and path-tracing samples per second (`path`, max depth 4) on both scenes, and
//! prints one `result` line per figure. render/scripts/mesh_bench.py runs this and times
//! Mitsuba 3 on the same files.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use glam::DVec3;
use isopath_render::math::Transform;
use isopath_render::mesh::{read_obj, Mesh, MeshData};
use isopath_render::{render, xml, RenderOptions, Scene};
use rayon::prelude::*;

/// Triangle-mesh benchmark: BVH build, primary rays/s, path samples/s.
#[derive(Parser)]
#[command(name = "mesh_bench")]
struct Args {
    /// Subdivision levels of the bunny (×4 triangles each).
    #[arg(long, default_value_t = 4)]
    levels: u32,
    /// Film width and height.
    #[arg(long, default_value_t = 256)]
    res: u32,
    /// Samples per pixel of the path-tracing measurement.
    #[arg(long, default_value_t = 16)]
    spp: u32,
    /// Output folder (subdivided mesh, scenes).
    #[arg(short = 'o', default_value = "out/mesh_bench")]
    out: PathBuf,
}

/// Split every triangle into four at its edge midpoints (the surface is unchanged).
fn subdivide(m: &MeshData) -> MeshData {
    let mut out = MeshData { positions: m.positions.clone(), ..Default::default() };
    let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(m.triangles.len() * 2);
    let mut midpoint = |a: u32, b: u32, pos: &mut Vec<DVec3>| {
        *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
            pos.push(0.5 * (pos[a as usize] + pos[b as usize]));
            (pos.len() - 1) as u32
        })
    };
    for &[a, b, c] in &m.triangles {
        let ab = midpoint(a, b, &mut out.positions);
        let bc = midpoint(b, c, &mut out.positions);
        let ca = midpoint(c, a, &mut out.positions);
        out.triangles.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    out
}

fn write_ply(m: &MeshData, path: &Path) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    write!(
        f,
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.positions.len(),
        m.triangles.len()
    )?;
    for p in &m.positions {
        for x in p.to_array() {
            f.write_all(&(x as f32).to_le_bytes())?;
        }
    }
    for t in &m.triangles {
        f.write_all(&[3])?;
        for i in t {
            f.write_all(&(*i as i32).to_le_bytes())?;
        }
    }
    f.flush()
}

/// CPU seconds (user + system, all threads) of this process so far, from /proc (0 where
/// it cannot be read): figures per CPU second do not depend on what else the machine runs.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // After the command name: state is field 0, utime 11, stime 12 (in 1/100 s).
    (tick(11) + tick(12)) / 100.0
}

/// Primary rays per second: one closest-hit query per pixel centre, repeated for ≥ 1 s.
fn primary_rays(scene: &Scene, res: u32) -> (f64, f64, f64) {
    let cam = &scene.camera;
    let o = cam.position();
    let n = res as usize;
    let pass = || -> usize {
        (0..n * n)
            .into_par_iter()
            .map(|i| {
                let (x, y) = ((i % n) as f64 + 0.5, (i / n) as f64 + 0.5);
                let (d, _, far) = cam.clipped_ray(x / n as f64, y / n as f64);
                scene.intersect(o, d, far).is_some() as usize
            })
            .sum()
    };
    let (start, cpu) = (Instant::now(), cpu_seconds());
    let (mut rays, mut hits) = (0usize, 0usize);
    while rays == 0 || start.elapsed().as_secs_f64() < 2.0 {
        hits += pass();
        rays += n * n;
    }
    let wall = start.elapsed().as_secs_f64();
    (rays as f64 / wall, rays as f64 / (cpu_seconds() - cpu), hits as f64 / rays as f64)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    std::fs::create_dir_all(&args.out)?;
    let out = std::fs::canonicalize(&args.out)?;
    let mut mesh = read_obj(&root.join("data/meshes/bunny.obj"))?;
    mesh.normals.clear();
    for _ in 0..args.levels {
        mesh = subdivide(&mesh);
    }
    let ply = out.join(format!("bunny_sub{}.ply", args.levels));
    write_ply(&mesh, &ply)?;
    let tris = mesh.triangles.len();
    let (start, cpu) = (Instant::now(), cpu_seconds());
    let built = Mesh::new(mesh, &Transform::default(), true)?;
    let build = start.elapsed().as_secs_f64();
    println!("result build triangles={tris} seconds={build:.3} cpu_seconds={:.3}", cpu_seconds() - cpu);
    drop(built);

    let room = std::fs::read_to_string(root.join("render/scenes/bunny_room.xml"))?
        .replace("<shape type=\"obj\" id=\"bunny\">", "<shape type=\"ply\" id=\"bunny\">")
        .replace("../../data/meshes/bunny.obj", &ply.display().to_string());
    let vol = std::fs::canonicalize(root.join("examples/scenes/sphere64.vol"))?;
    let grids: String = [(-0.95, 0.3, 0.2), (0.95, 0.3, 0.3), (-0.5, 0.25, 0.9)]
        .iter()
        .map(|(x, s, z)| {
            format!(
                "    <shape type=\"sdfgrid\">\n        <string name=\"filename\" value=\"{}\"/>\n        <transform name=\"to_world\">\
                 <translate value=\"-0.5, -0.5, -0.5\"/><scale value=\"{}\"/><translate value=\"{x}, {}, {z}\"/></transform>\n        \
                 <bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.3, 0.4, 0.7\"/></bsdf>\n    </shape>\n",
                vol.display(),
                2.0 * s / 0.75,
                s
            )
        })
        .collect();
    let mixed = room.replace("</scene>", &format!("{grids}</scene>"));
    let params = [("res".to_string(), args.res.to_string()), ("spp".to_string(), args.spp.to_string())];
    for (name, text) in [("mesh", room), ("mixed", mixed)] {
        let path = out.join(format!("{name}.xml"));
        std::fs::write(&path, text)?;
        let start = Instant::now();
        let scene = xml::load_file(&path, &params)?;
        let load = start.elapsed().as_secs_f64();
        let (rays, rays_cpu, hit_fraction) = primary_rays(&scene, args.res);
        let cpu = cpu_seconds();
        let r = render(&scene, &RenderOptions::default());
        let sps = r.stats.samples as f64 / r.stats.seconds;
        let sps_cpu = r.stats.samples as f64 / (cpu_seconds() - cpu);
        println!(
            "result scene={name} xml={} load_seconds={load:.3} primary_rays_per_s={rays:.0} primary_rays_per_cpu_s={rays_cpu:.0} \
             hit_fraction={hit_fraction:.3} path_samples_per_s={sps:.0} path_samples_per_cpu_s={sps_cpu:.0} render_seconds={:.3} mean={:.5}",
            path.display(),
            r.stats.seconds,
            r.image.mean().iter().sum::<f64>() / 3.0
        );
        isopath_render::image_io::write_image(&r.image, &out.join(format!("{name}.exr")))?;
    }
    Ok(())
}
