//! DINA: gradients through the skinning
//! against finite differences, joint limits, and the acceptance runs on the built-in hand demo:
//! self-analogy with articulation (contact F1 at 2 mm >= 0.9 in 9 of 10 seeds) and a target
//! scaled by 0.8 (DINA's contact F1 above RINA's on average).

mod common;

use dina::demo::Demo;
use dina::evaluate::ScoreLevel;
use dina::geometry::pose::{uniform_rotation, RigidPose};
use dina::geometry::{Matrix4, Vector3};
use dina::interface::cache::InterfaceCache;
use dina::objective::articulated::{ArticulatedHints, HandPose};
use dina::optimise::Silent;
use dina::pipeline::{Analogy, Options};
use dina::sampling;

fn demo() -> Demo {
    Demo::load(&common::root().join("tests/demos/builtin_hand_on_can.toml")).unwrap()
}

fn random_rigid(seed: u64) -> Matrix4<f64> {
    let mut rng = sampling::rng(seed, 91);
    let r = uniform_rotation(&mut rng);
    let t = Vector3::new(0.25, -0.15, 0.1) * (seed as f64 * 0.61 + 0.3).sin();
    nalgebra::Isometry3::from_parts(t.into(), r).to_homogeneous()
}

/// The demo against `target_of(source)`, prepared by the library pipeline with the interface
/// drawn with `seed`.
fn case(target_of: impl Fn(&dina::mesh::Mesh) -> dina::mesh::Mesh, seed: u64, cache: &InterfaceCache) -> Analogy {
    let mut demo = demo();
    demo.interface.seed = seed;
    let loaded = dina::pipeline::load_demo(&demo, dina::mesh::load::DEFAULT_WELD_TOLERANCE).unwrap();
    let target = target_of(&loaded.source);
    Analogy::from_loaded(&demo, loaded.anchor, loaded.source, target, &Options::default(), cache).unwrap()
}

/// RINA from scratch, then DINA (the pipeline's steps): the contact F1 of RINA's and DINA's hands
/// on the target against the demo's contact on the source, and DINA's articulation.
fn f1s(c: &Analogy, seed: u64) -> (f64, f64, Vec<f64>) {
    let rina = c.rina(seed, &Silent);
    let dina = c.dina(&rina.best().pose, &Silent).expect("a hand demo");
    let scorer = c.scorer(ScoreLevel::Fast).unwrap();
    (
        scorer.rigid(&rina.best().pose).f1.expect("the demo has contact"),
        scorer.deformed(c.hand.as_ref().unwrap(), &dina.pose).f1.expect("the demo has contact"),
        dina.pose.articulation,
    )
}

#[test]
fn gradients_through_the_skinning_match_finite_differences() {
    // The demo's hand on the can, moved 3 mm into it and with the fingers turned a little, so
    // that L_ITF and both penetration terms are active.
    let c = case(|s| s.clone(), 0, &InterfaceCache::default());
    let hand = c.hand.as_ref().unwrap();
    // Both pulls to the demo's articulation: DINA's optional L2 and the one-step baseline's L1.
    let mut objective = c.setup.articulated_objective(hand, 0.3);
    objective.regulariser_l1 = 0.2;
    let mut articulation = hand.demo_articulation.clone();
    for (k, a) in articulation.iter_mut().enumerate() {
        *a += 0.05 * ((k as f64) * 1.3).sin();
    }
    hand.model.clamp(&mut articulation);
    let identity = RigidPose::identity_about(c.setup.frame.source);
    let pose = HandPose {
        rigid: identity.retract(&Vector3::new(0.02, -0.01, 0.015), &Vector3::new(-0.003, 0.001, 0.0)),
        articulation,
    };
    let eval = objective.evaluate(&pose, &mut ArticulatedHints::new(&objective));
    assert!(eval.terms.itf > 0.0 && eval.terms.pen_anchor > 0.0 && eval.terms.pen_target > 0.0, "{:?}", eval.terms);
    let f = |p: &HandPose| objective.evaluate(p, &mut ArticulatedHints::new(&objective)).terms.total;
    let h = 1e-7;
    let mut worst: f64 = 0.0;
    for k in 0..eval.gradient.len() {
        let fd = (f(&common::nudged(&pose, k, h)) - f(&common::nudged(&pose, k, -h))) / (2.0 * h);
        let scale = eval.gradient.iter().map(|g| g.abs()).fold(0.0, f64::max);
        let err = (fd - eval.gradient[k]).abs() / scale;
        worst = worst.max(err);
        assert!(err < 1e-3, "parameter {k}: finite difference {fd} vs analytic {}", eval.gradient[k]);
    }
    eprintln!("worst relative gradient error {worst:.2e}");
}

#[test]
fn self_analogy_with_articulation_recovers_the_contacts() {
    let mut good = 0;
    let mut scores = Vec::new();
    for seed in 0..10 {
        let c = case(|s| s.transformed(&random_rigid(seed)), seed, &InterfaceCache::default());
        let (rina, dina, articulation) = f1s(&c, seed);
        for (a, d) in articulation.iter().zip(&c.hand.as_ref().unwrap().model.dofs) {
            assert!(*a >= d.lower && *a <= d.upper, "{} outside its limits", d.name);
        }
        scores.push((rina, dina));
        if dina >= 0.9 {
            good += 1;
        }
    }
    eprintln!("contact F1 (RINA, DINA) per seed: {scores:.3?}");
    assert!(good >= 9, "{good} of 10 seeds reach F1 0.9: {scores:.3?}");
}

#[test]
fn on_a_smaller_target_dina_beats_rina() {
    let (mut rina_sum, mut dina_sum) = (0.0, 0.0);
    let mut scores = Vec::new();
    for seed in 0..10 {
        let scale = Matrix4::new_scaling(0.8);
        let c = case(|s| s.transformed(&(random_rigid(seed) * scale)), seed, &InterfaceCache::default());
        let (rina, dina, _) = f1s(&c, seed);
        scores.push((rina, dina));
        rina_sum += rina;
        dina_sum += dina;
    }
    eprintln!("contact F1 (RINA, DINA) per seed, target x0.8: {scores:.3?}");
    assert!(dina_sum > rina_sum, "mean F1: DINA {} vs RINA {}", dina_sum / 10.0, rina_sum / 10.0);
}

/// The one-step baseline of the paper's Figure 4 (`one_step@W`): pose and articulation together
/// from RINA's initial poses. A strong L1 pull keeps the joint angles at the demo's; none lets
/// them move; both start from one of RINA's restarts and end in the joint limits.
#[test]
fn one_step_starts_from_rinas_restarts_and_its_weight_holds_the_fingers() {
    let cache = InterfaceCache::default();
    let departure = |w: &str| {
        let mut demo = demo();
        demo.rina.restarts = 3;
        demo.dina.iterations = 60;
        let target = dina::demo::Object {
            mesh: dina::demo::MeshSource::Builtin("slim_can".into()),
            transform: Matrix4::identity(),
        };
        let options =
            Options { variant: dina::pipeline::variant(&format!("one_step@{w}")).unwrap(), ..Options::default() };
        let a = Analogy::prepare(&demo, &target, &options, &cache).unwrap();
        let outcome = a.run(&Silent);
        let d = outcome.dina.as_ref().expect("one_step deforms a hand");
        assert!(outcome.rina.restarts.iter().any(|r| r.restart == d.from_restart));
        assert_eq!(d.starts.len(), 3, "one start per RINA restart");
        let hand = a.hand.as_ref().unwrap();
        for (x, dof) in d.pose.articulation.iter().zip(&hand.model.dofs) {
            assert!(*x >= dof.lower - 1e-12 && *x <= dof.upper + 1e-12, "{} outside its limits", dof.name);
        }
        d.pose.articulation.iter().zip(&hand.demo_articulation).map(|(x, y)| (x - y).abs()).sum::<f64>()
    };
    let (held, free) = (departure("100"), departure("0"));
    assert!(free > 0.1 && held < free / 4.0, "L1 weight 100: {held} rad in all; weight 0: {free}");
}

#[test]
fn dinas_force_arrows_sum_to_its_rigid_gradient_and_its_landscape_passes_through_its_result() {
    use dina::objective::landscape::{slices, HeldArticulation, Ranges};
    let c = case(|s| s.transformed(&random_rigid(5)), 1, &InterfaceCache::default());
    let hand = c.hand.as_ref().unwrap();
    let rina = c.rina(1, &Silent);
    let d = c.dina(&rina.best().pose, &Silent).expect("a hand demo");
    let objective = c.dina_objective(hand);
    // The arrows' wrench about the pose's centre against finite differences of the objective
    // in the six rigid directions, at DINA's result nudged 2 mm into the target.
    let pose =
        HandPose { rigid: d.pose.rigid.retract(&Vector3::zeros(), &Vector3::new(0.0, 0.0, -0.002)), ..d.pose.clone() };
    let forces = objective.forces(&pose);
    let (mut t, mut delta) = (Vector3::zeros(), Vector3::zeros());
    for f in &forces {
        t += f.gradient;
        delta += (f.at.coords - pose.rigid.translation).cross(&f.gradient);
    }
    let wrench = [delta.x, delta.y, delta.z, t.x, t.y, t.z];
    let f = |p: &HandPose| objective.evaluate(p, &mut ArticulatedHints::new(&objective)).terms.total;
    let h = 1e-7;
    let fd: Vec<f64> =
        (0..6).map(|k| (f(&common::nudged(&pose, k, h)) - f(&common::nudged(&pose, k, -h))) / (2.0 * h)).collect();
    let scale = fd.iter().map(|g| g.abs()).fold(1e-9, f64::max);
    for k in 0..6 {
        assert!((wrench[k] - fd[k]).abs() < 2e-3 * scale, "component {k}: arrows {wrench:?} vs FD {fd:?}");
    }
    // The slices at the result, with the articulation held, pass through the loss DINA reports
    // (up to rounding: the held hand tests the target's samples in its own frame).
    let probe = HeldArticulation::new(&objective, &d.pose.articulation);
    let ranges = Ranges { rotation: 2f64.to_radians(), translation: 0.002 };
    for s in slices(&probe, &d.pose.rigid, &ranges, 9) {
        let (at, reported) = (s.terms[4], d.terms);
        for (a, b) in [(at.total, reported.total), (at.itf, reported.itf), (at.pen, reported.pen)] {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-6), "slice {a} vs DINA's {b}");
        }
    }
}

/// An observer that asks for the forces every `every`-th iteration and keeps the snapshots.
struct KeepForces {
    every: usize,
    rina: std::sync::Mutex<Vec<dina::optimise::Snapshot>>,
    dina: std::sync::Mutex<Vec<dina::optimise::DinaSnapshot>>,
}

impl dina::optimise::Observer for KeepForces {
    fn rina_iteration(&self, s: dina::optimise::Snapshot) {
        self.rina.lock().unwrap().push(s);
    }
    fn dina_iteration(&self, s: dina::optimise::DinaSnapshot) {
        self.dina.lock().unwrap().push(s);
    }
    fn wants_forces(&self, iteration: usize) -> bool {
        iteration.is_multiple_of(self.every)
    }
}

/// `a` and `b` are the same points' shares of the gradient, up to the rounding of a nearest
/// point found from the previous iteration's hint instead of from scratch.
fn same_forces(a: &[dina::objective::PointForce], b: &[dina::objective::PointForce], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: how many");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(x.term == y.term && x.at == y.at, "{what}, force {k}: {x:?} vs {y:?}");
        assert!(
            (x.gradient - y.gradient).norm() <= 1e-12 * y.gradient.norm().max(1.0),
            "{what}, force {k}: {x:?} vs {y:?}"
        );
    }
}

#[test]
fn the_forces_the_optimisers_hand_over_are_their_objectives_at_the_snapshots_pose() {
    let c = case(|s| s.transformed(&random_rigid(2)), 1, &InterfaceCache::default());
    let hand = c.hand.as_ref().unwrap();
    let keep = KeepForces { every: 7, rina: Default::default(), dina: Default::default() };
    let rina = c.rina(3, &keep);
    c.dina(&rina.best().pose, &keep).expect("a hand demo");
    let (rina_snapshots, dina_snapshots) = (keep.rina.into_inner().unwrap(), keep.dina.into_inner().unwrap());
    let rigid = c.setup.objective();
    let mut with = 0;
    for s in &rina_snapshots {
        let what = format!("restart {} iteration {}", s.restart, s.iteration);
        assert_eq!(s.forces.is_some(), s.iteration.is_multiple_of(7), "{what}");
        if let Some(f) = &s.forces {
            same_forces(f, &rigid.forces(&s.pose), &what);
            with += 1;
        }
    }
    let articulated = c.dina_objective(hand);
    for s in &dina_snapshots {
        let what = format!("DINA iteration {}", s.iteration);
        assert_eq!(s.forces.is_some(), s.iteration.is_multiple_of(7), "{what}");
        if let Some(f) = &s.forces {
            assert!(!f.is_empty(), "{what}");
            same_forces(f, &articulated.forces(&s.pose), &what);
            with += 1;
        }
    }
    assert!(with > 10 && !dina_snapshots.is_empty(), "only {with} snapshots with forces");
    // Several DINA starts run side by side, each buffered: the kept one's iterations carry them.
    let two = KeepForces { every: 7, rina: Default::default(), dina: Default::default() };
    let r = &rina.restarts;
    c.dina_from(&[(r[0].restart, r[0].pose), (r[1].restart, r[1].pose)], &two).expect("a hand demo");
    let kept = two.dina.into_inner().unwrap();
    assert!(kept.iter().any(|s| s.forces.is_some()), "no forces through two starts");
    assert!(kept.iter().all(|s| s.forces.is_some() == s.iteration.is_multiple_of(7)));
}
