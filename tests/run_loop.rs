//! The core's run loop (`dina::pipeline::run`) without the recorder or the CLI: its followers see
//! every event in order and change nothing; one cancellation token interrupts it at a step; a
//! follower that fails stops the optimisers and fails the run.

mod common;

use dina::cancel::Cancel;
use dina::demo::overrides::Override;
use dina::demo::{Demo, MeshSource, Object};
use dina::evaluate::ScoreLevel;
use dina::interface::cache::InterfaceCache;
use dina::pipeline::run::{run, Follower, RunContext, RunError, RunEvent, Timeline};
use dina::pipeline::{Analogy, Options};
use std::time::Instant;

/// The built-in hand demo on its own can, turned and moved, with a short schedule.
fn analogy() -> Analogy {
    analogy_with(&["rina.restarts=3", "rina.iterations=30", "dina.iterations=25"])
}

/// RINA's restarts that run all their iterations: 3 x 400, more than the run loop's channel
/// holds ([`EVENTS_IN_FLIGHT`](dina::pipeline::run::EVENTS_IN_FLIGHT) events), so that a stop
/// must reach the optimisers to end the run early.
fn long_analogy() -> Analogy {
    let mut settings = vec!["rina.restarts=3", "rina.iterations=400", "rina.patience=100000", "rina.prune_ratio=0.0"];
    settings.extend(["rina.merge_translation=0.0", "rina.merge_itf_rms=0.0", "dina.iterations=25"]);
    analogy_with(&settings)
}

/// Events that may follow a stop: those already in the channel, and an iteration per restart.
const IN_FLIGHT: usize = dina::pipeline::run::EVENTS_IN_FLIGHT + 3 * 2;

fn analogy_with(settings: &[&str]) -> Analogy {
    let mut demo = Demo::load(&common::root().join("tests/demos/builtin_hand_on_can.toml")).unwrap();
    for s in settings {
        Override::parse(s).unwrap().apply(&mut demo).unwrap();
    }
    let transform =
        nalgebra::Isometry3::new(nalgebra::Vector3::new(0.1, -0.05, 0.02), nalgebra::Vector3::new(0.3, -0.2, 0.4))
            .to_homogeneous();
    let target = Object { mesh: MeshSource::Builtin("can".into()), transform };
    let options = Options { score: ScoreLevel::Fast, ..Options::default() };
    Analogy::prepare(&demo, &target, &options, &InterfaceCache::new(1)).unwrap()
}

fn context() -> RunContext<'static> {
    RunContext { target_name: "builtin:can", pool: None, started: Instant::now() }
}

/// Keeps the steps it saw; cancels `cancel` after `cancel_after` iterations, or reports a
/// failure after `fail_after`.
#[derive(Default)]
struct Watch {
    begins: usize,
    ends: usize,
    steps: Vec<i64>,
    /// The restart of each step (`None`: DINA's).
    restarts: Vec<Option<usize>>,
    cancel_after: Option<(usize, Cancel)>,
    fail_after: Option<usize>,
    done: bool,
    results: bool,
    ended_ok: Option<bool>,
    /// For each `Optimised` event: how many steps came before it, and whether it held DINA's.
    optimised: Vec<(usize, bool)>,
}

impl Follower for Watch {
    fn event(&mut self, analogy: &Analogy, event: &RunEvent) {
        let timeline = Timeline::of(analogy);
        match event {
            RunEvent::RestartBegins(..) => self.begins += 1,
            RunEvent::RestartEnds(_) => self.ends += 1,
            RunEvent::Optimised(o) => self.optimised.push((self.steps.len(), o.dina.is_some())),
            e => {
                self.steps.push(timeline.event_step(e).unwrap());
                self.restarts.push(match e {
                    RunEvent::RinaIteration(s) => Some(s.restart),
                    _ => None,
                });
            }
        }
        if let Some((n, cancel)) = &self.cancel_after {
            if self.steps.len() >= *n {
                cancel.cancel();
            }
        }
    }
    fn failure(&self) -> Option<String> {
        self.fail_after.filter(|&n| self.steps.len() >= n).map(|_| "the disk is full".to_string())
    }
    fn optimiser_done(&mut self) {
        self.done = true;
    }
    fn results(&mut self, _: &Analogy, _: &dina::pipeline::Outcome, _: Option<i64>) {
        self.results = true;
    }
    fn end(&mut self, end: Result<&str, &RunError>) -> Result<(), dina::pipeline::run::FollowerError> {
        self.ended_ok = Some(end.is_ok());
        Ok(())
    }
}

#[test]
fn followers_see_every_step_in_order_and_change_nothing() {
    let a = analogy();
    let mut watch = Watch::default();
    let finished = run(&a, &mut [&mut watch], &Cancel::new(), context()).unwrap();
    let alone = a.run(&dina::optimise::Silent);
    // The same result with a follower as without one.
    assert_eq!(finished.outcome.rina.best().terms.total, alone.rina.best().terms.total);
    let (d, e) = (finished.outcome.dina.as_ref().unwrap(), alone.dina.as_ref().unwrap());
    assert_eq!(d.terms.total, e.terms.total);
    assert_eq!(d.pose.articulation, e.pose.articulation);
    // Every restart begins and ends; each restart's steps climb within its own range (restarts
    // advance side by side), then DINA's follow RINA's result.
    assert_eq!((watch.begins, watch.ends), (3, 3));
    let timeline = Timeline::of(&a);
    for who in [Some(0), Some(1), Some(2), None] {
        let steps: Vec<i64> =
            watch.steps.iter().zip(&watch.restarts).filter(|(_, r)| **r == who).map(|(s, _)| *s).collect();
        assert!(!steps.is_empty(), "no step of {who:?}");
        assert!(steps.windows(2).all(|w| w[0] < w[1]), "{who:?}: {steps:?}");
        let (lo, hi) = match who {
            Some(k) => (timeline.step(k, 0), timeline.step(k + 1, 0)),
            None => (timeline.dina_step(0), i64::MAX),
        };
        assert!(steps.iter().all(|s| (lo..hi).contains(s)), "{who:?}: {steps:?}");
    }
    let first_dina = watch.restarts.iter().position(|r| r.is_none()).unwrap();
    assert!(watch.restarts[first_dina..].iter().all(|r| r.is_none()), "a RINA step after DINA began");
    assert!(watch.done && watch.results && watch.ended_ok == Some(true));
    // The unscored outcome once, after every step.
    assert_eq!(watch.optimised, [(watch.steps.len(), true)]);
    assert_eq!(finished.interrupted_at, None);
    let report: serde_json::Value = serde_json::from_str(&finished.report_json).unwrap();
    assert_eq!(report["interrupted"], false);
    assert_eq!(report["target"], "builtin:can");
    assert!(report["scores"]["dina"]["f1"].is_number());
}

#[test]
fn a_cancelled_run_stops_at_a_step_and_keeps_the_best_reached() {
    let a = long_analogy();
    let cancel = Cancel::new();
    let mut watch = Watch { cancel_after: Some((10, cancel.clone())), ..Watch::default() };
    let finished = run(&a, &mut [&mut watch], &cancel, context()).unwrap();
    let at = finished.interrupted_at.expect("interrupted");
    assert_eq!(at, *watch.steps.iter().max().unwrap());
    // Stopped long before the 1200 iterations of RINA alone.
    assert!(watch.steps.len() <= 10 + IN_FLIGHT, "{} steps after a cancel at 10", watch.steps.len());
    assert!(finished.outcome.dina.is_none());
    assert_eq!(watch.optimised, [(watch.steps.len(), false)]);
    assert!(finished.report.interrupted);
    assert!(finished.outcome.rina.best().terms.total.is_finite());
}

#[test]
fn a_failing_follower_stops_the_optimisers_and_fails_the_run() {
    let a = long_analogy();
    let mut watch = Watch { fail_after: Some(5), ..Watch::default() };
    let error = run(&a, &mut [&mut watch], &Cancel::new(), context()).err().expect("a failed run");
    let RunError::Follower { what, step } = &error else { panic!("{error}") };
    assert_eq!(what, "the disk is full");
    assert_eq!(*step, *watch.steps.iter().max().unwrap());
    assert!(watch.steps.len() <= 5 + IN_FLIGHT, "{} steps after a failure at 5", watch.steps.len());
    assert!(error.to_string().ends_with(&format!("the optimisation stopped at step {step}")));
    assert!(!watch.results && watch.ended_ok == Some(false));
}
