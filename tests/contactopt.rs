//! C_RINA_C (the paper's Table 1): ContactOpt's objective against finite differences, and the
//! variant through the library pipeline on the built-in demo (it must keep the hand on the
//! target, and its result must not depend on the thread count).

mod common;

use dina::demo::Demo;
use dina::evaluate::ScoreLevel;
use dina::geometry::pose::RigidPose;
use dina::geometry::Vector3;
use dina::interface::cache::InterfaceCache;
use dina::objective::articulated::HandPose;
use dina::objective::contactopt::{contact_maps, map_settings, object_points, ContactObjective};
use dina::optimise::Silent;
use dina::pipeline::{variant, Analogy, Options};

fn analogy(variant_name: &str) -> Analogy {
    let demo = Demo::load(&common::root().join("tests/demos/builtin_hand_on_can.toml")).unwrap();
    let target = dina::demo::Object {
        mesh: dina::demo::MeshSource::Builtin("slim_can".into()),
        transform: nalgebra::Matrix4::new_translation(&Vector3::new(0.2, 0.0, 0.05)),
    };
    let options = Options { variant: variant(variant_name).unwrap(), ..Options::default() };
    Analogy::prepare(&demo, &target, &options, &InterfaceCache::default()).unwrap()
}

#[test]
fn contactopt_gradient_matches_finite_differences() {
    let a = analogy("c_rina_c");
    let hand = a.hand.as_ref().unwrap();
    let objective = a.setup.articulated_objective(hand, 0.0);
    let mut rng = dina::sampling::rng(1, 2);
    let source = object_points(&a.setup.source, 2048, &mut rng);
    let target = object_points(&a.setup.target, 2048, &mut rng);
    // The demo hand's contact map on the demo; the object's from the demo hand moved onto the
    // target (translated like it) and 1 mm further in, so that contact and penetration act.
    let identity = RigidPose::identity_about(a.setup.frame.source);
    let at = |rigid: RigidPose| HandPose { rigid, articulation: hand.demo_articulation.clone() };
    let hand_target = contact_maps(&objective.vertices(&at(identity)), &source, &map_settings()).1;
    let on_target = identity.retract(&Vector3::zeros(), &Vector3::new(0.2, 0.0, 0.05));
    let object_target = contact_maps(&objective.vertices(&at(on_target)), &target, &map_settings()).0;
    let contact = ContactObjective::new(&objective, &target, &hand_target, &object_target, Default::default());
    let mut articulation = hand.demo_articulation.clone();
    for (k, x) in articulation.iter_mut().enumerate() {
        *x += 0.04 * ((k as f64) * 0.7).cos();
    }
    hand.model.clamp(&mut articulation);
    let pose = HandPose {
        rigid: on_target.retract(&Vector3::new(0.01, 0.02, -0.01), &Vector3::new(0.001, -0.0015, 0.0)),
        articulation,
    };
    let (terms, gradient) = contact.evaluate(&pose);
    assert!(terms.contact > 0.0 && terms.penetration > 0.0, "{terms:?}");
    let f = |p: &HandPose| contact.evaluate(p).0.total;
    let h = 1e-7;
    let scale = gradient.iter().map(|g| g.abs()).fold(0.0, f64::max);
    let mut bad = Vec::new();
    for (k, g) in gradient.iter().enumerate() {
        let fd = (f(&common::nudged(&pose, k, h)) - f(&common::nudged(&pose, k, -h))) / (2.0 * h);
        if (fd - g).abs() > 1e-3 * scale {
            bad.push((k, fd, *g));
        }
    }
    // The nearest neighbours and the clamps switch at isolated poses; a parameter may straddle
    // one, but not more than one in ten.
    assert!(bad.len() * 10 <= gradient.len(), "finite differences differ: {bad:?}");
}

#[test]
fn c_rina_c_keeps_the_hand_on_the_target_and_ignores_the_thread_count() {
    let a = analogy("c_rina_c");
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| a.run(&Silent))
    };
    let (one, two) = (run(1), run(2));
    let d = one.dina.as_ref().expect("C_RINA_C ran");
    assert_eq!(d.pose, two.dina.as_ref().unwrap().pose);
    // ContactOpt's own losses fall; the result's terms are DINA's objective at its two ends.
    let c = d.contactopt.as_ref().expect("ContactOpt's losses kept");
    assert_eq!(c.restart_totals.len(), 8, "ContactOpt's 8 restarts");
    assert!(c.end.total < c.start.total, "{:?} -> {:?}", c.start, c.end);
    let objective = a.dina_objective(a.hand.as_ref().unwrap());
    let at = |p| objective.evaluate(p, &mut dina::objective::articulated::ArticulatedHints::new(&objective)).terms;
    assert_eq!(d.terms, at(&d.pose));
    let scorer = a.scorer(ScoreLevel::Fast).unwrap();
    let f1 = scorer.deformed(a.hand.as_ref().unwrap(), &d.pose).f1.unwrap();
    let rina = one.rina_scores.unwrap().f1.unwrap();
    eprintln!("C_RINA_C F1 {f1:.3}, RINA {rina:.3}");
    assert!(f1 > 0.5, "C_RINA_C lost the grasp: F1 {f1:.3} (RINA {rina:.3})");
}
