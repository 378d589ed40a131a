//! Inverse rendering end to end at a tiny size: a sphere grid recovers the bunny from four
//! 24×24 views. The loss and the Chamfer distance must drop by stated factors, two runs
//! must agree bit for bit, and a run interrupted by a checkpoint (written, read back and
//! resumed across a coarse-to-fine stage change) must end exactly where the uninterrupted
//! one does.

use std::sync::Arc;

use glam::DVec3;
use isopath_estimators::optim::checkpoint::Checkpoint;
use isopath_estimators::optim::inverse::{cube_placement, sphere_grid};
use isopath_estimators::optim::views::Studio;
use isopath_estimators::optim::{LearningRate, Optimizer, Settings};
use isopath_sdf::{extract_mesh, mesh_chamfer, mesh_to_sdf, Aabb, GridSdf, ImplicitSurface, MeshToSdfOptions, TriMesh};

const BUNNY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data/meshes/bunny.obj");

struct Job {
    studio: Studio,
    reference: Arc<dyn ImplicitSurface>,
    reference_mesh: TriMesh,
    initial: GridSdf,
    settings: Settings,
}

fn job() -> Job {
    let placement = cube_placement(DVec3::ZERO, 0.5);
    let mesh = TriMesh::load_obj(BUNNY).expect("bunny.obj").normalized_into(&Aabb::cube(DVec3::ZERO, 0.5), 0.8);
    let reference: Arc<dyn ImplicitSurface> = Arc::new(mesh_to_sdf(&mesh, placement, &MeshToSdfOptions::cubic(32)));
    let studio = Studio { views: 4, distance: 1.6, size: (24, 24), ..Studio::default() };
    let settings = Settings {
        iterations: 24,
        batch: 2,
        spp: 2,
        render_spp: 2,
        seed: 5,
        stages: vec![(0, 12), (12, 16)],
        lr: LearningRate { base: 4e-2, decay: 0.01, reference_res: 32.0 },
        ..Settings::default()
    };
    Job { studio, reference, reference_mesh: mesh, initial: sphere_grid(12, placement, 0.3), settings }
}

fn optimizer(j: &Job) -> Optimizer {
    let views = j.studio.views_of(j.reference.clone(), Arc::new(j.initial.clone()), 16, 1);
    Optimizer::new(views, 0, j.initial.clone(), j.settings.clone()).expect("optimizer")
}

fn chamfer(g: &GridSdf, reference: &TriMesh) -> f64 {
    mesh_chamfer(&extract_mesh(g, &g.bounding_box(), [32; 3]), reference, 4000, 3)
}

#[test]
fn short_optimization_reduces_loss_and_chamfer_deterministically_and_resumes_exactly() {
    let j = job();
    let mut a = optimizer(&j);
    let loss0 = a.full_loss(8);
    let chamfer0 = chamfer(a.grid(), &j.reference_mesh);
    while !a.done() {
        a.step();
    }
    let loss1 = a.full_loss(8);
    let chamfer1 = chamfer(a.grid(), &j.reference_mesh);
    println!("loss {loss0:.4e} -> {loss1:.4e} ({:.2}x), chamfer {chamfer0:.4} -> {chamfer1:.4} ({:.2}x)", loss0 / loss1, chamfer0 / chamfer1);
    assert_eq!(a.grid().res(), [16; 3], "the coarse-to-fine schedule ends at 16³");
    assert!(loss1 < loss0 / 3.0, "loss {loss0} -> {loss1}: less than a 3x reduction");
    assert!(chamfer1 < chamfer0 / 2.0, "chamfer {chamfer0} -> {chamfer1}: less than a 2x reduction");

    // Interrupted before the stage change, checkpointed through a file, resumed.
    let mut b = optimizer(&j);
    for _ in 0..10 {
        b.step();
    }
    let dir = std::env::temp_dir().join(format!("isopath-optimize-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ckpt");
    b.checkpoint().save(&path).unwrap();
    drop(b);
    let views = j.studio.views_of(j.reference.clone(), Arc::new(j.initial.clone()), 16, 1);
    let mut b = Optimizer::resume(views, 0, j.settings.clone(), Checkpoint::load(&path).unwrap()).expect("resume");
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(b.iteration(), 10);
    while !b.done() {
        b.step();
    }
    assert_eq!(a.losses(), b.losses(), "resumed run's losses differ from the uninterrupted run");
    assert!(a.grid().data() == b.grid().data(), "resumed run's grid differs from the uninterrupted run");

    // A resume with another seed is refused.
    let other = Settings { seed: 6, ..j.settings.clone() };
    assert!(Optimizer::resume(b.views().to_vec(), 0, other, a.checkpoint()).is_err());
}
