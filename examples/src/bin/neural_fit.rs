//! `neural_fit [MESH.obj] [--iterations N] [--lr LR] [--feature-lr S] [--levels ..] [--hidden ..]`
//!
//! Fits a [`NeuralSdf`] (on top of the optimizer's initial sphere) to a mesh's signed
//! distance directly, by Adam on the squared error at random points, and prints the
//! Chamfer distance of its surface to the mesh as it goes. It measures what the network
//! can represent and how fast Adam fits it when the signal is the distance itself, apart
//! from the image loss of `optimize --representation neural`
//! (docs/reconstruction.md#neural-representation).
//!
//! Each iteration draws `--points` points, half near the mesh (surface samples moved by up
//! to ±0.025) and half uniform in the grid box, and steps on
//! (1/N) Σ (φ(x) − φ_mesh(x))², whose gradient comes from the network's parameter
//! stencil ∂φ/∂w (docs/math.md (M51)).

use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use clap::Parser;
use glam::DVec3;
use isopath_estimators::optim::inverse::cube_placement;
use isopath_estimators::optim::Adam;
use isopath_examples::cli::at_least;
use isopath_sdf::rng::SplitMix64;
use isopath_sdf::{
    mesh_chamfer, mesh_to_sdf, sample_surface_points, surface_mesh, Aabb, ImplicitSurface, MeshToSdfOptions, NeuralConfig, NeuralSdf,
    Sphere, Stencil, TriMesh, METRIC_POINTS, METRIC_SEED,
};

/// Fits a neural SDF to a mesh's signed distance and prints the Chamfer distance per
/// report.
#[derive(Parser)]
#[command(name = "neural_fit")]
struct Args {
    /// The mesh (OBJ) [default: data/meshes/bunny.obj].
    #[arg(value_name = "MESH.obj")]
    mesh: Option<String>,
    /// Adam iterations.
    #[arg(long, default_value_t = 200, value_parser = at_least(1usize))]
    iterations: usize,
    /// Points per iteration.
    #[arg(long, default_value_t = 1024, value_parser = at_least(2usize))]
    points: usize,
    /// Learning rate of the MLP.
    #[arg(long, default_value_t = 2e-2)]
    lr: f64,
    /// Learning rate of the feature grids relative to `--lr`.
    #[arg(long, default_value_t = 4.0)]
    feature_lr: f64,
    /// Cells per axis of each feature level.
    #[arg(long, default_value = "4,8,16", value_delimiter = ',')]
    levels: Vec<usize>,
    /// Hidden layer widths.
    #[arg(long, default_value = "16,16", value_delimiter = ',')]
    hidden: Vec<usize>,
    /// Report every N iterations.
    #[arg(long, default_value_t = 20, value_parser = at_least(1usize))]
    report_every: usize,
}

const DEFAULT_MESH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/meshes/bunny.obj");

fn run(a: Args) -> Result<(), String> {
    let path = a.mesh.unwrap_or_else(|| DEFAULT_MESH.into());
    let mesh = TriMesh::load_obj(&path).map_err(|e| format!("{path}: {e}"))?;
    let domain = Aabb::cube(DVec3::ZERO, 0.5);
    let mesh = mesh.normalized_into(&domain, 0.8);
    let target = mesh_to_sdf(&mesh, cube_placement(DVec3::ZERO, 0.5), &MeshToSdfOptions::cubic(64));
    let config = NeuralConfig { levels: a.levels, hidden: a.hidden, ..NeuralConfig::default() };
    let mut net = NeuralSdf::new(domain, Arc::new(Sphere::new(DVec3::ZERO, 0.3)), config.clone())?;
    let split = net.feature_params().end;
    let (mut features, mut mlp) = (Adam::new(split), Adam::new(net.param_count() - split));
    let near = sample_surface_points(&mesh, 4096, 7);
    let mut rng = SplitMix64::new(3);
    let mut stencil = Stencil::new();
    // Measured as `optimize` measures a network (the same mesh resolution and points).
    let chamfer = |n: &NeuralSdf| {
        let m = surface_mesh(n);
        if m.triangles.is_empty() {
            f64::INFINITY
        } else {
            mesh_chamfer(&m, &mesh, METRIC_POINTS, METRIC_SEED)
        }
    };
    println!("{config:?}: {} weights; Chamfer at the start {:.4}", net.param_count(), chamfer(&net));
    let start = Instant::now();
    let mut grad = vec![0.0f64; net.param_count()];
    for it in 1..=a.iterations {
        grad.iter_mut().for_each(|g| *g = 0.0);
        let mut loss = 0.0;
        let inv_n = 1.0 / a.points as f64;
        for k in 0..a.points {
            let x = if k % 2 == 0 {
                let p = near[(rng.next_u64() % near.len() as u64) as usize];
                p + DVec3::new(rng.range(-0.025, 0.025), rng.range(-0.025, 0.025), rng.range(-0.025, 0.025))
            } else {
                DVec3::new(rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), rng.range(-0.5, 0.5))
            };
            let r = net.value(x) - target.value(x);
            loss += r * r * inv_n;
            net.param_stencil(x, &mut stencil);
            for e in stencil.as_slice() {
                grad[e.index] += 2.0 * r * e.weight * inv_n;
            }
        }
        let mut p = net.params().to_vec();
        let (f, m) = p.split_at_mut(split);
        features.step(f, &grad[..split], a.lr * a.feature_lr);
        mlp.step(m, &grad[split..], a.lr);
        net = net.with_params(p)?;
        if it % a.report_every == 0 || it == a.iterations {
            println!("iteration {it}: loss {loss:.3e}, Chamfer {:.4}, {:.1} s", chamfer(&net), start.elapsed().as_secs_f64());
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("neural_fit: {e}");
            ExitCode::FAILURE
        }
    }
}
