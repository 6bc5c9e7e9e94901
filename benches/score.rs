//! Benchmark: what each part of scoring costs, in process (medians of 7), for the built-in demo
//! (RINA's rigid result and DINA's hand) and the rigid YCB marker in the mug against the banana:
//! the demo's reference (the source's surface, its contact vertices, its penetration volume,
//! its IBS at the scores' density and its two descriptors), the target's samples, and for each
//! result its surface, contact, penetration volume, IBS and descriptors; then the scorer whole,
//! as `Analogy::run` uses it (its reference computed, and kept beside the interface).
//!
//! `cargo bench --bench score`.

#[path = "../tests/common/mod.rs"]
mod common;

use common::median;
use dina::demo::{Demo, MeshSource, Object, BUILTIN_DEMO};
use dina::distance::SurfaceDistance;
use dina::evaluate::ScoreLevel;
use dina::geometry::{Matrix4, Point3, Vector3};
use dina::interface::cache::InterfaceCache;
use dina::interface::compute_ibs;
use dina::metrics::{
    contact_vertices, ibs_descriptor, penetration_volume, CONTACT_THRESHOLD, IBS_CLIP, PENETRATION_VOXEL,
};
use dina::objective::articulated::{on_surface, SurfacePoint};
use dina::optimise::Silent;
use dina::pipeline::{Analogy, Options};
use std::time::Instant;

const RUNS: usize = 7;

/// The median wall time (ms) of `f` over [`RUNS`] calls.
fn time<T>(mut f: impl FnMut() -> T) -> f64 {
    let mut v = Vec::new();
    for _ in 0..RUNS {
        let t = Instant::now();
        std::hint::black_box(f());
        v.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    median(v)
}

fn row(what: &str, ms: f64) {
    println!("  {what:<52} {ms:8.2} ms");
}

/// The parts of scoring one result: the anchor's vertices and surface samples where the result
/// put them, moved back by `back` (the rigid map's inverse) for the IBS.
#[allow(clippy::too_many_arguments)]
fn result_parts(
    what: &str,
    mesh: &dina::mesh::Mesh,
    samples: &[Point3<f64>],
    back: &dina::geometry::pose::RigidPose,
    target: &SurfaceDistance,
    target_samples: &[Point3<f64>],
    up: &Vector3<f64>,
    seed: u64,
) {
    println!(" {what}:");
    row("surface of the result (BVH)", time(|| SurfaceDistance::new(mesh)));
    let surface = SurfaceDistance::new(mesh);
    row("contact vertices", time(|| contact_vertices(&mesh.vertices, target, CONTACT_THRESHOLD)));
    row("penetration volume", time(|| penetration_volume(target, &surface, PENETRATION_VOXEL)));
    let a: Vec<_> = samples.iter().map(|p| back.inverse_apply(p)).collect();
    let o: Vec<_> = target_samples.iter().map(|p| back.inverse_apply(p)).collect();
    row(&format!("IBS ({} + {} samples)", a.len(), o.len()), time(|| compute_ibs(&a, &o).unwrap()));
    let ibs = compute_ibs(&a, &o).unwrap();
    row("our descriptor", time(|| ibs_descriptor(&ibs, &a, up, IBS_CLIP)));
    row(
        "Zhao's descriptor",
        time(|| {
            dina::metrics::zhao::descriptor(
                &ibs,
                &a,
                &o,
                up,
                &mut dina::sampling::rng(seed, dina::sampling::stream::ZHAO),
            )
        }),
    );
}

fn case(name: &str, demo: &Demo, target: &Object) {
    let cache = InterfaceCache::new(4);
    let analogy = Analogy::prepare(demo, target, &Options::default(), &cache).expect("prepare");
    let setup = &analogy.setup;
    let seed = analogy.demo.interface.seed;
    let up = analogy.demo.anchor.transform().fixed_view::<3, 3>(0, 0) * Vector3::z();
    println!("{name}:");
    println!(" the demo's reference:");
    row("surface of the source (BVH)", time(|| SurfaceDistance::new(&setup.source)));
    let source = SurfaceDistance::new(&setup.source);
    row(
        "contact vertices",
        time(|| contact_vertices(&setup.anchor_surface.mesh().vertices, &source, CONTACT_THRESHOLD)),
    );
    row("penetration volume", time(|| penetration_volume(&source, &setup.anchor_surface, PENETRATION_VOXEL)));
    let d = &setup.demo;
    // The scores' IBS: the demo's first n samples per object ([score] samples), as the scorer
    // takes them.
    let n = analogy.demo.score.samples_of(d.anchor_samples.points.len());
    let demo_samples = dina::evaluate::DemoSamples::new(setup, n, None);
    let (da, ds) = (&demo_samples.anchor.points[..], &demo_samples.source[..]);
    row(&format!("its IBS ({} + {} samples)", da.len(), ds.len()), time(|| compute_ibs(da, ds).unwrap()));
    let demo_ibs = compute_ibs(da, ds).unwrap();
    row("our descriptor", time(|| ibs_descriptor(&demo_ibs, da, &up, IBS_CLIP)));
    row(
        "Zhao's descriptor",
        time(|| {
            dina::metrics::zhao::descriptor(
                &demo_ibs,
                da,
                ds,
                &up,
                &mut dina::sampling::rng(seed, dina::sampling::stream::ZHAO),
            )
        }),
    );
    row(
        &format!("target samples ({n})"),
        time(|| {
            dina::sampling::sample_surface(
                &setup.target,
                n,
                &mut dina::sampling::rng(seed, dina::sampling::stream::SCORE),
            )
        }),
    );
    let target_samples =
        dina::sampling::sample_surface(&setup.target, n, &mut dina::sampling::rng(seed, dina::sampling::stream::SCORE))
            .points;
    let outcome = {
        let mut quiet = analogy.options.clone();
        quiet.score = ScoreLevel::None;
        Analogy { options: quiet, ..Analogy::prepare(demo, target, &Options::default(), &cache).expect("prepare") }
            .run(&Silent)
    };
    let pose = *outcome.rigid_pose();
    let rigid = setup.anchor.transformed(&pose.matrix());
    let rigid_samples: Vec<_> = da.iter().map(|p| pose.apply(p)).collect();
    result_parts("RINA's result", &rigid, &rigid_samples, &pose, &setup.target_surface, &target_samples, &up, seed);
    if let (Some(hand), Some(dina)) = (&analogy.hand, &outcome.dina) {
        let vertices = setup.articulated_objective(hand, 0.0).vertices(&dina.pose);
        let s = &demo_samples.anchor;
        let samples: Vec<_> = (0..s.points.len())
            .map(|i| {
                on_surface(
                    &hand.model.rest,
                    &vertices,
                    &SurfacePoint { triangle: s.triangle[i], barycentric: s.barycentric[i] },
                )
            })
            .collect();
        let mesh = dina::mesh::Mesh::new(vertices, hand.model.rest.triangles.clone());
        let back = dina.pose.rigid;
        result_parts("DINA's result", &mesh, &samples, &back, &setup.target_surface, &target_samples, &up, seed);
    }
    println!(" the scorer whole:");
    let placement = analogy.demo.anchor.transform();
    row(
        "Scorer::new, the demo's reference computed",
        time(|| dina::evaluate::Scorer::new(setup, placement, n, seed, false, true, None)),
    );
    row("Scorer::new, the reference kept (in memory)", time(|| analogy.scorer(ScoreLevel::All)));
    let scorer = analogy.scorer(ScoreLevel::All).expect("scorer");
    row("scoring RINA's result", time(|| scorer.rigid(&pose)));
    if let (Some(hand), Some(dina)) = (&analogy.hand, &outcome.dina) {
        row("scoring DINA's result", time(|| scorer.deformed(hand, &dina.pose)));
    }
}

fn main() {
    println!("threads: {}", rayon::current_num_threads());
    let builtin = Demo::parse(BUILTIN_DEMO, std::path::Path::new("builtin:demo")).expect("demo");
    let axis = nalgebra::Unit::new_normalize(Vector3::new(1.0, 2.0, 0.5));
    let transform: Matrix4<f64> = nalgebra::Isometry3::from_parts(
        Vector3::new(0.3, 0.1, 0.05).into(),
        nalgebra::UnitQuaternion::from_axis_angle(&axis, 50f64.to_radians()),
    )
    .to_homogeneous();
    let target = Object { mesh: MeshSource::Builtin("slim_can".into()), transform };
    case("built-in demo (the built-in hand on the can -> the slim can)", &builtin, &target);
    let Some(data) = common::shared_data() else { return };
    let demo = Demo::load(&common::root().join("tests/demos/ycb_marker_in_mug.toml")).expect("demo");
    let t = dina::geometry::transform::parse_matrix4(common::BENCH_TARGET_TRANSFORM).expect("transform");
    let target = Object { mesh: MeshSource::File(data.join("objects/ycb/011_banana.obj")), transform: t };
    case("rigid: YCB marker in mug -> YCB banana", &demo, &target);
}
