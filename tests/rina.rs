//! RINA: gradients against finite differences, and the
//! self-analogy acceptance on a built-in demo and on a real-mesh demo.

mod common;

use dina::analogy::AnalogySetup;
use dina::builtin::{mug, mug_on_peg_pose, peg_rack, MUG};
use dina::demo::{Demo, Object};
use dina::geometry::pose::{uniform_rotation, RigidPose};
use dina::geometry::{Matrix4, Point3, Vector3};
use dina::interface::cache::InterfaceCache;
use dina::interface::InterfaceSettings;
use dina::objective::{Hints, ObjectiveConfig, Weights};
use dina::optimise::rina::{run_rina, RinaSettings};
use dina::optimise::Silent;
use dina::pipeline::{Analogy, Options};
use dina::sampling;

fn random_rigid(seed: u64) -> Matrix4<f64> {
    let mut rng = sampling::rng(seed, 77);
    let r = uniform_rotation(&mut rng);
    let t = Vector3::new(0.3, -0.2, 0.15) * (seed as f64 * 0.37).sin();
    nalgebra::Isometry3::from_parts(t.into(), r).to_homogeneous()
}

/// The built-in mug on the peg rack against the mug moved by `target_transform` (the demo's
/// interface from `cache`).
fn builtin_setup(target_transform: &Matrix4<f64>, weights: Weights, cache: &InterfaceCache) -> AnalogySetup {
    let source = mug(&MUG).transformed(&mug_on_peg_pose(&MUG));
    let target = source.transformed(target_transform);
    let objective = ObjectiveConfig { weights, ..Default::default() };
    let interface = InterfaceSettings { anchor_samples: 3000, source_samples: 3000, seed: 1 };
    let rack = peg_rack();
    let demo = cache.get(&rack, &source, &interface).unwrap();
    AnalogySetup::new(rack, source, target, demo, 1, &objective, &|| false).expect("never stopped")
}

/// Central differences of the total loss along each of the 6 pose directions.
fn finite_difference(setup: &AnalogySetup, pose: &RigidPose, h: f64) -> [f64; 6] {
    let obj = setup.objective();
    let f = |p: &RigidPose| obj.evaluate(p, &mut Hints::new(&obj)).terms.total;
    let mut g = [0.0; 6];
    for k in 0..6 {
        let mut d = [0.0; 6];
        d[k] = h;
        let step = |s: f64| {
            pose.retract(&Vector3::new(s * d[0], s * d[1], s * d[2]), &Vector3::new(s * d[3], s * d[4], s * d[5]))
        };
        g[k] = (f(&step(1.0)) - f(&step(-1.0))) / (2.0 * h);
    }
    g
}

/// `truth` as a pose about the demo's pivot, nudged (about 3 degrees, 1-2 cm) until both
/// penetration terms are active (or not nudged further when `any` is set).
fn penetrating_pose(setup: &AnalogySetup, truth: &Matrix4<f64>, any: bool) -> RigidPose {
    let pivot = setup.frame.source;
    let (r, t) = dina::geometry::pose::rigid_parts(truth, 1e-9).unwrap();
    let exact = RigidPose {
        rotation: nalgebra::UnitQuaternion::from_rotation_matrix(&r),
        translation: r * pivot.coords + t,
        pivot,
    };
    let obj = setup.objective();
    (0..200)
        .map(|k| {
            let mut rng = sampling::rng(k, 5);
            let mut v = || nalgebra::Vector3::from_fn(|_, _| dina::geometry::pose::standard_normal(&mut rng));
            exact.retract(&(v() * 0.03), &(v() * 0.012))
        })
        .find(|p| {
            let t = obj.evaluate(p, &mut Hints::new(&obj)).terms;
            any || (t.pen_anchor > 0.0 && t.pen_target > 0.0)
        })
        .expect("a pose where both penetration terms are active")
}

#[test]
fn force_arrows_are_each_points_negative_gradient_and_sum_to_the_finite_difference_gradient() {
    use dina::objective::Term;
    let setup = builtin_setup(&random_rigid(3), Weights::default(), &InterfaceCache::default());
    let pose = penetrating_pose(&setup, &random_rigid(3), false);
    let obj = setup.objective();
    let forces = obj.forces(&pose);
    for term in [Term::Itf, Term::PenAnchor, Term::PenTarget] {
        assert!(forces.iter().any(|f| f.term == term), "{term:?} has no arrow at this pose");
    }
    // Their wrench about the pose's centre is the objective's gradient, by finite differences.
    let (mut t, mut delta) = (Vector3::zeros(), Vector3::zeros());
    for f in &forces {
        t += f.gradient;
        delta += (f.at.coords - pose.translation).cross(&f.gradient);
    }
    let fd = finite_difference(&setup, &pose, 1e-7);
    let wrench = [delta.x, delta.y, delta.z, t.x, t.y, t.z];
    let scale = fd.iter().map(|g| g.abs()).fold(1e-9, f64::max);
    for k in 0..6 {
        assert!((wrench[k] - fd[k]).abs() < 2e-3 * scale, "component {k}: arrows {wrench:?} vs FD {fd:?}");
    }
    // Each ITF arrow is the gradient of its own term w |d(x, O_t) - d_demo| in x.
    let mut checked = 0;
    for (k, p) in obj.itf_points.iter().enumerate() {
        let x = Point3::from(pose.rotation * (p - pose.pivot) + pose.translation);
        let Some(f) = forces.iter().find(|f| f.term == Term::Itf && f.at == x) else { continue };
        let term = |y: Point3<f64>| obj.weights.itf * (obj.target.closest(&y).distance - obj.itf_demo[k]).abs();
        let h = 1e-7;
        for a in 0..3 {
            let mut e = Vector3::zeros();
            e[a] = h;
            let fd = (term(x + e) - term(x - e)) / (2.0 * h);
            assert!((fd - f.gradient[a]).abs() < 1e-4, "ITF point {k} axis {a}: FD {fd} vs arrow {}", f.gradient[a]);
        }
        checked += 1;
    }
    assert!(checked > 20, "only {checked} ITF arrows checked");
}

#[test]
fn the_landscape_passes_through_rinas_result_and_is_lowest_there_unless_the_budget_cut_it_short() {
    use dina::objective::landscape::{landscape, Ranges};
    let cache = InterfaceCache::default();
    let setup = builtin_setup(&random_rigid(104), Weights::default(), &cache);
    let obj = setup.objective();
    let lowest_at_result = |settings: &RinaSettings| {
        let result = run_rina(&obj, &setup.frame, settings, 4, &Silent);
        let best = result.best();
        let moves: Vec<_> = result.restarts.iter().map(|r| (r.initial, r.pose)).collect();
        let ranges = Ranges::covering(&moves, 5f64.to_radians(), 0.005);
        let l = landscape(&obj, &best.pose, ranges, 21);
        let mut lowest = 0;
        for s in &l.slices {
            assert_eq!(s.offsets[10], 0.0);
            assert_eq!(s.terms[10].total, best.terms.total, "the slice passes through the recorded loss");
            if s.terms[s.lowest()].total >= s.terms[10].total {
                lowest += 1;
            }
        }
        let n = dina::objective::landscape::plane_samples(21);
        assert_eq!(l.plane.terms[(n / 2) * n + n / 2].total, best.terms.total, "the 2D slice too");
        lowest
    };
    assert_eq!(lowest_at_result(&RinaSettings::default()), 6, "a converged result is the lowest point of every slice");
    let cut = RinaSettings { iterations: 4, patience: 4, ..RinaSettings::default() };
    assert!(lowest_at_result(&cut) < 6, "after 4 iterations some slice still falls away from the result");
}

#[test]
fn gradients_match_finite_differences() {
    // A pose near the demo's, pushed into the target so that both penetration terms are active.
    for (weights, what) in [
        (Weights { itf: 1.0, pen: 0.0, lambda: 2.0 }, "L_ITF"),
        (Weights { itf: 0.0, pen: 1.0, lambda: 2.0 }, "L_PEN"),
        (Weights::default(), "total"),
    ] {
        let setup = builtin_setup(&random_rigid(3), weights, &InterfaceCache::default());
        let pose = penetrating_pose(&setup, &random_rigid(3), what == "L_ITF");
        let obj = setup.objective();
        let eval = obj.evaluate(&pose, &mut Hints::new(&obj));
        let fd = finite_difference(&setup, &pose, 1e-7);
        for k in 0..6 {
            let scale = eval.gradient.iter().map(|g| g.abs()).fold(1e-9, f64::max);
            assert!(
                (eval.gradient[k] - fd[k]).abs() < 2e-3 * scale,
                "{what} component {k}: analytic {:?} vs FD {:?}",
                eval.gradient,
                fd
            );
        }
    }
}

/// Relative pose error of a RINA result against the truth: rotation angle (degrees) and the
/// displacement (metres) of the demo's ITF centroid.
fn pose_error(found: &RigidPose, truth: &Matrix4<f64>, itf: &[Point3<f64>]) -> (f64, f64) {
    let (r, _) = dina::geometry::pose::rigid_parts(truth, 1e-9).unwrap();
    let rot = found.rotation.to_rotation_matrix();
    let angle = (rot * r.inverse()).angle().to_degrees();
    let c = Point3::from(itf.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / itf.len() as f64);
    (angle, (found.apply(&c) - truth.transform_point(&c)).norm())
}

/// RINA from scratch on `solve(truth, seed)` for 10 seeds: the pose found, the ITF points.
fn self_analogy(
    solve: impl Fn(&Matrix4<f64>, u64) -> (dina::optimise::rina::RinaResult, Vec<Point3<f64>>),
    name: &str,
) {
    let mut ok = 0;
    let mut report = Vec::new();
    for seed in 0..10 {
        let truth = random_rigid(100 + seed);
        let (result, itf) = solve(&truth, seed);
        let (deg, m) = pose_error(&result.best().pose, &truth, &itf);
        report.push(format!("seed {seed}: {deg:.2} deg, {:.2} mm, loss {:.4}", m * 1000.0, result.best().terms.total));
        if deg < 2.0 && m < 0.002 {
            ok += 1;
        }
    }
    println!("{name}:\n{}", report.join("\n"));
    assert!(ok >= 9, "{name}: self-analogy recovered {ok}/10\n{}", report.join("\n"));
}

#[test]
fn self_analogy_builtin_mug_on_rack() {
    let cache = InterfaceCache::default();
    self_analogy(
        |t, seed| {
            let setup = builtin_setup(t, Weights::default(), &cache);
            let result = run_rina(&setup.objective(), &setup.frame, &RinaSettings::default(), seed, &Silent);
            (result, setup.demo.itf.points.clone())
        },
        "built-in mug on rack",
    );
}

fn data_dir() -> Option<std::path::PathBuf> {
    common::shared_data()
}

#[test]
fn self_analogy_ycb_mug_on_rack() {
    if data_dir().is_none() {
        return;
    }
    // Through the library pipeline, as `dina run` does it: the demo file, the target being the
    // demo's own mug moved.
    let demo = Demo::load(&common::root().join("tests/demos/ycb_mug_on_rack.toml")).unwrap();
    let cache = InterfaceCache::default();
    self_analogy(
        |t, seed| {
            let target = Object { mesh: demo.source.mesh.clone(), transform: t * demo.source.transform };
            let analogy = Analogy::prepare(&demo, &target, &Options::default(), &cache).unwrap();
            (analogy.rina(seed, &Silent), analogy.setup.demo.itf.points.clone())
        },
        "YCB mug on the rack",
    );
}

/// An observer told to stop from the start, counting the restarts that begin.
struct StoppedAtOnce(std::sync::atomic::AtomicUsize);

impl dina::optimise::Observer for StoppedAtOnce {
    fn should_stop(&self) -> bool {
        true
    }
    fn restart_begins(&self, _restart: usize, _pose: &RigidPose) {
        self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
}

#[test]
fn a_stop_during_the_setup_begins_no_restart_and_skips_the_screening() {
    let setup = builtin_setup(&Matrix4::identity(), Weights::default(), &InterfaceCache::default());
    // Many restarts (no screening: fewer candidates than restarts), then the default screening.
    for settings in [RinaSettings { restarts: 500, ..Default::default() }, RinaSettings::default()] {
        let stopped = StoppedAtOnce(Default::default());
        let result = run_rina(&setup.objective(), &setup.frame, &settings, 0, &stopped);
        assert_eq!(result.restarts.len(), settings.restarts);
        assert!(result.restarts.iter().all(|r| r.never_ran()), "a restart ran after the stop");
        assert_eq!(stopped.0.load(std::sync::atomic::Ordering::Relaxed), 0, "a restart began after the stop");
    }
}
