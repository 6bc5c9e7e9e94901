//! What the optimisers tell the world while they run: one [`Observer`] for both phases, RINA's
//! restarts (section 3.2, rigid) and DINA's deformable step. Called from the optimiser's threads;
//! the recorder's bridge is one implementation, [`Silent`] (recording off) another.

use crate::geometry::pose::RigidPose;
use crate::objective::articulated::HandPose;
use crate::objective::{LossTerms, PointForce};

/// One iteration of one RINA restart.
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub restart: usize,
    pub iteration: usize,
    pub pose: RigidPose,
    pub terms: LossTerms,
    /// d(T p, O_t) for every ITF point.
    pub itf_distance: Vec<f64>,
    /// Each point's pull and push at `pose`, from the evaluation the optimiser stepped on, when
    /// the observer asked for them ([`Observer::wants_forces`]); `None` otherwise.
    pub forces: Option<Vec<PointForce>>,
}

/// Why a restart stopped before its last iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// It ran all its iterations.
    Finished,
    /// No improvement for `patience` iterations.
    Converged,
    /// Its objective was above `prune_ratio` times the best restart's.
    Pruned,
    /// It reached the pose of a better restart.
    Merged,
    /// The run was interrupted (or asked to stop).
    Stopped,
}

/// A finished RINA restart: the best pose it visited and its loss terms.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RestartResult {
    pub restart: usize,
    #[serde(skip)]
    pub initial: RigidPose,
    #[serde(skip)]
    pub pose: RigidPose,
    /// Loss terms of the returned (best visited) pose; `None` for a restart that never ran (an
    /// interrupted run).
    #[serde(serialize_with = "terms_or_null")]
    pub terms: LossTerms,
    pub best_iteration: usize,
    pub iterations: usize,
    pub stopped: StopReason,
}

impl RestartResult {
    /// A restart that never evaluated its objective (interrupted before it began).
    pub fn never_ran(&self) -> bool {
        self.iterations == 0
    }
}

fn terms_or_null<S: serde::Serializer>(terms: &LossTerms, s: S) -> Result<S::Ok, S::Error> {
    use serde::Serialize;
    if terms.total.is_finite() {
        terms.serialize(s)
    } else {
        s.serialize_none()
    }
}

/// One DINA iteration.
#[derive(Clone, Debug)]
pub struct DinaSnapshot {
    pub iteration: usize,
    pub pose: HandPose,
    pub terms: LossTerms,
    pub itf_distance: Vec<f64>,
    /// The deformed hand's vertices, world coordinates.
    pub vertices: Vec<crate::geometry::Point3<f64>>,
    /// As [`Snapshot::forces`], on the deformed hand.
    pub forces: Option<Vec<PointForce>>,
}

/// Something that watches the optimisation, both phases.
pub trait Observer: Sync {
    fn restart_begins(&self, _restart: usize, _pose: &RigidPose) {}
    fn rina_iteration(&self, _snapshot: Snapshot) {}
    fn restart_ends(&self, _result: &RestartResult) {}
    fn dina_iteration(&self, _snapshot: DinaSnapshot) {}
    /// Both phases are done (the deformable one `None` when it did not run), before their
    /// results are scored: what shows the results can be made while the scores are.
    fn optimised(&self, _rina: &super::rina::RinaResult, _deformed: Option<&super::dina::ArticulatedResult>) {}
    /// Asked before every iteration: true stops all work where it is (an interrupted run); the
    /// result is then the best of what was reached.
    fn should_stop(&self) -> bool {
        false
    }
    /// False when the iterations are thrown away (recording off): the optimisers then skip
    /// keeping them for later.
    fn wants_iterations(&self) -> bool {
        true
    }
    /// Whether iteration `iteration`'s snapshot (of a RINA restart or of DINA) should carry each
    /// point's share of the gradient: the optimiser hands over what its own evaluation computed,
    /// so the force arrows cost no evaluation of their own.
    fn wants_forces(&self, _iteration: usize) -> bool {
        false
    }
}

/// An observer that ignores everything (recording off).
pub struct Silent;
impl Observer for Silent {
    fn wants_iterations(&self) -> bool {
        false
    }
}

/// Keeps one DINA run's iterations, to pass on to `inner` once it is known to be the one kept
/// (several DINA starts run side by side; only the winner's path is shown). Stopping is asked
/// of `inner` at once.
pub struct Buffered<'a> {
    pub inner: &'a dyn Observer,
    pub snapshots: std::sync::Mutex<Vec<DinaSnapshot>>,
}

impl<'a> Buffered<'a> {
    pub fn new(inner: &'a dyn Observer) -> Self {
        Self { inner, snapshots: std::sync::Mutex::new(Vec::new()) }
    }

    /// Passes the kept iterations on, in order.
    pub fn replay(self) {
        for s in self.snapshots.into_inner().unwrap_or_else(|e| e.into_inner()) {
            self.inner.dina_iteration(s);
        }
    }
}

impl Observer for Buffered<'_> {
    fn dina_iteration(&self, snapshot: DinaSnapshot) {
        if self.inner.wants_iterations() {
            self.snapshots.lock().unwrap_or_else(|e| e.into_inner()).push(snapshot);
        }
    }
    fn should_stop(&self) -> bool {
        self.inner.should_stop()
    }
    fn wants_iterations(&self) -> bool {
        self.inner.wants_iterations()
    }
    fn wants_forces(&self, iteration: usize) -> bool {
        self.inner.wants_forces(iteration)
    }
}
