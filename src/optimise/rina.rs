//! RINA, the rigid interaction analogy (paper section 3.2): the anchor's rigid pose on the target
//! that minimises L_ITF + L_PEN, from several random initialisations.
//!
//! Initialisation, as the paper: the target's centroid is moved onto the source's (we move the
//! anchor by the opposite offset, so the target stays where the user put it), then the anchor is
//! rotated uniformly on SO(3) about that centroid and translated by N(0, sigma^2) per axis.
//! Restarts run in parallel (rayon), each from its own seeded stream and each sequential, so
//! the result for a seed is the same on any thread count. Each restart returns the best pose it
//! visited; the restart with the lowest objective wins (ties to the lower index).

use super::adam::{cosine_schedule, Adam};
use crate::geometry::pose::{spread_rotations, standard_normal, uniform_rotation, RigidPose};
use crate::geometry::{Point3, Vector3};
use crate::objective::{Hints, LossTerms, RigidObjective};
use crate::sampling;
use nalgebra::UnitQuaternion;
use rayon::prelude::*;

/// RINA's settings, with their defaults (the paper gives the restart count and the
/// initialisation; the rest is ours).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RinaSettings {
    /// Random initialisations (paper: 10).
    pub restarts: usize,
    /// Adam iterations per restart.
    pub iterations: usize,
    /// Initial learning rates: radians per step for the rotation, metres for the translation.
    pub lr_rotation: f64,
    pub lr_translation: f64,
    /// The learning rates decay (cosine) to this fraction at the last iteration.
    pub lr_final_fraction: f64,
    /// Standard deviation (metres) of each initial translation component. The paper writes
    /// N(0, 0.01); we read 0.01 as the standard deviation (1 cm), see the README.
    pub translation_std: f64,
    /// Stop a restart when its best objective has not improved by `min_improvement`
    /// (relative) for `patience` iterations.
    pub patience: usize,
    pub min_improvement: f64,
    /// How the restarts' rotations are drawn: `spread` (default: evenly spread over SO(3), one
    /// random offset for all, each still uniform on SO(3)) or `independent` (i.i.d. uniform).
    pub init: RotationInit,
    /// Beyond the paper: score this many rotations (spread over SO(3)) by L_ITF at the
    /// centroid-aligned position, and start the restarts from the best ones. 0 follows the paper
    /// exactly (every restart from its own uniform rotation).
    pub screen: usize,
    /// ITF points used for screening (an even stride over the ITF).
    pub screen_points: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RotationInit {
    Spread,
    Independent,
}

impl Default for RinaSettings {
    fn default() -> Self {
        Self {
            restarts: 10,
            iterations: 100,
            lr_rotation: 0.08,
            lr_translation: 0.008,
            lr_final_fraction: 0.01,
            translation_std: 0.01,
            patience: 30,
            min_improvement: 1e-5,
            init: RotationInit::Spread,
            screen: 256,
            screen_points: 128,
        }
    }
}

/// Where a restart starts from: the centroid alignment of the paper.
#[derive(Clone, Copy, Debug)]
pub struct CentroidFrame {
    /// Source centroid in the demo (the pivot the anchor rotates about).
    pub source: Point3<f64>,
    /// Target centroid, where the source centroid is moved.
    pub target: Point3<f64>,
}

/// One iteration of one restart, for observers (the recorder).
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub restart: usize,
    pub iteration: usize,
    pub pose: RigidPose,
    pub terms: LossTerms,
    /// d(T p, O_t) for every ITF point.
    pub itf_distance: Vec<f64>,
}

/// Something that watches the optimisation. Called from the optimiser's threads.
pub trait Observer: Sync {
    fn restart_begins(&self, _restart: usize, _pose: &RigidPose) {}
    fn iteration(&self, _snapshot: Snapshot) {}
    fn restart_ends(&self, _result: &RestartResult) {}
}

/// An observer that ignores everything (recording off).
pub struct Silent;
impl Observer for Silent {}

#[derive(Clone, Debug, serde::Serialize)]
pub struct RestartResult {
    pub restart: usize,
    #[serde(skip)]
    pub initial: RigidPose,
    #[serde(skip)]
    pub pose: RigidPose,
    /// Loss terms of the returned (best visited) pose.
    pub terms: LossTerms,
    pub best_iteration: usize,
    pub iterations: usize,
}

#[derive(Clone, Debug)]
pub struct RinaResult {
    pub restarts: Vec<RestartResult>,
    pub best: usize,
}

impl RinaResult {
    pub fn best(&self) -> &RestartResult {
        &self.restarts[self.best]
    }
}

/// Random stream of restart `k`'s initialisation (streams 1-3 are the samplers').
const RESTART_STREAM: u64 = 1000;

/// The initial rotations of all restarts, before screening.
fn candidate_rotations(n: usize, settings: &RinaSettings, seed: u64) -> Vec<UnitQuaternion<f64>> {
    match settings.init {
        RotationInit::Independent => {
            (0..n).map(|k| uniform_rotation(&mut sampling::rng(seed, RESTART_STREAM + k as u64))).collect()
        }
        RotationInit::Spread => spread_rotations(n, &uniform_rotation(&mut sampling::rng(seed, RESTART_STREAM - 1))),
    }
}

/// The initial poses of all restarts: rotations (screened when `settings.screen > 0`) about the
/// source centroid, placed on the target centroid, plus N(0, sigma^2) translation noise.
pub fn initial_poses(
    objective: &RigidObjective,
    frame: &CentroidFrame,
    settings: &RinaSettings,
    seed: u64,
) -> Vec<RigidPose> {
    let at = |rotation| RigidPose { rotation, translation: frame.target.coords, pivot: frame.source };
    let rotations = if settings.screen > settings.restarts {
        let candidates = candidate_rotations(settings.screen, settings, seed);
        let picked = crate::analogy::evenly_strided_indices(objective.itf_points.len(), settings.screen_points);
        let demo: Vec<f64> = picked.iter().map(|&i| objective.itf_demo[i]).collect();
        let points: Vec<_> = picked.iter().map(|&i| objective.itf_points[i]).collect();
        let coarse = RigidObjective {
            itf_points: &points,
            itf_demo: &demo,
            weights: crate::objective::Weights { pen: 0.0, ..objective.weights },
            ..*objective
        };
        let scores: Vec<f64> = candidates
            .par_iter()
            .map(|r| coarse.evaluate(&at(*r), &mut crate::objective::Hints::new(&coarse)).terms.itf)
            .collect();
        let mut order: Vec<usize> = (0..candidates.len()).collect();
        order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]).then(a.cmp(&b)));
        order.iter().take(settings.restarts).map(|&i| candidates[i]).collect()
    } else {
        candidate_rotations(settings.restarts, settings, seed)
    };
    rotations
        .into_iter()
        .enumerate()
        .map(|(k, rotation)| {
            let mut rng = sampling::rng(seed, RESTART_STREAM + 500 + k as u64);
            let noise = Vector3::from_fn(|_, _| settings.translation_std * standard_normal(&mut rng));
            RigidPose { translation: frame.target.coords + noise, ..at(rotation) }
        })
        .collect()
}

/// Runs every restart and picks the best.
pub fn run_rina(
    objective: &RigidObjective,
    frame: &CentroidFrame,
    settings: &RinaSettings,
    seed: u64,
    observer: &dyn Observer,
) -> RinaResult {
    let starts = initial_poses(objective, frame, settings, seed);
    let restarts: Vec<RestartResult> = starts
        .par_iter()
        .enumerate()
        .map(|(k, &start)| {
            observer.restart_begins(k, &start);
            let result = optimise_restart(objective, start, settings, k, observer);
            observer.restart_ends(&result);
            result
        })
        .collect();
    let best = (0..restarts.len())
        .min_by(|&a, &b| restarts[a].terms.total.total_cmp(&restarts[b].terms.total).then(a.cmp(&b)))
        .unwrap_or(0);
    RinaResult { restarts, best }
}

/// Adam on (delta, t) from `start`, returning the best pose visited.
pub fn optimise_restart(
    objective: &RigidObjective,
    start: RigidPose,
    settings: &RinaSettings,
    restart: usize,
    observer: &dyn Observer,
) -> RestartResult {
    let mut hints = Hints::new(objective);
    let mut adam = Adam::<6>::default();
    let mut pose = start;
    let mut best = (f64::INFINITY, start, LossTerms::default(), 0usize);
    let mut last_improvement = (f64::INFINITY, 0usize);
    let mut iterations = 0;
    for it in 0..settings.iterations.max(1) {
        let eval = objective.evaluate(&pose, &mut hints);
        iterations = it + 1;
        if eval.terms.total < best.0 {
            best = (eval.terms.total, pose, eval.terms, it);
        }
        if eval.terms.total < last_improvement.0 * (1.0 - settings.min_improvement) {
            last_improvement = (eval.terms.total, it);
        }
        observer.iteration(Snapshot {
            restart,
            iteration: it,
            pose,
            terms: eval.terms,
            itf_distance: eval.itf_distance,
        });
        if it - last_improvement.1 >= settings.patience || it + 1 == settings.iterations {
            break;
        }
        let s = cosine_schedule(it, settings.iterations, settings.lr_final_fraction);
        let (lr_r, lr_t) = (settings.lr_rotation * s, settings.lr_translation * s);
        let step = adam.step(&eval.gradient, &[lr_r, lr_r, lr_r, lr_t, lr_t, lr_t]);
        pose = pose.retract(&Vector3::new(step[0], step[1], step[2]), &Vector3::new(step[3], step[4], step[5]));
    }
    RestartResult { restart, initial: start, pose: best.1, terms: best.2, best_iteration: best.3, iterations }
}
