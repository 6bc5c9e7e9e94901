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
use super::observer::{Observer, RestartResult, Silent, Snapshot, StopReason};
use crate::geometry::pose::CentroidFrame;
use crate::geometry::pose::{spread_rotations, standard_normal, uniform_rotation, RigidPose};
use crate::geometry::Vector3;
use crate::objective::{Hints, LossTerms, RigidObjective};
use crate::sampling;
use nalgebra::UnitQuaternion;
use rayon::prelude::*;

pub use crate::settings::rina::{RinaSettings, RotationInit};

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

/// The initial rotations of all restarts, before screening.
fn candidate_rotations(n: usize, settings: &RinaSettings, seed: u64) -> Vec<UnitQuaternion<f64>> {
    match settings.init {
        RotationInit::Independent => {
            (0..n).map(|k| uniform_rotation(&mut sampling::rng(seed, sampling::stream::RESTARTS + k as u64))).collect()
        }
        RotationInit::Spread => {
            spread_rotations(n, &uniform_rotation(&mut sampling::rng(seed, sampling::stream::RESTARTS - 1)))
        }
    }
}

/// The initial poses of all restarts: rotations (screened when `settings.screen > 0`) about the
/// source centroid, placed on the target centroid, plus N(0, sigma^2) translation noise. The
/// screening gives up soon after `observer` says stop (the run then begins no restart).
pub fn initial_poses(
    objective: &RigidObjective,
    frame: &CentroidFrame,
    settings: &RinaSettings,
    seed: u64,
    observer: &dyn Observer,
) -> Vec<RigidPose> {
    let at = |rotation| RigidPose { rotation, translation: frame.target.coords, pivot: frame.source };
    let rotations = if settings.screen > settings.restarts {
        let candidates = candidate_rotations(settings.screen, settings, seed);
        let picked = crate::geometry::order::evenly_strided_indices(objective.itf_points.len(), settings.screen_points);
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
            .map(|r| {
                if observer.should_stop() {
                    return f64::INFINITY;
                }
                coarse.evaluate(&at(*r), &mut crate::objective::Hints::new(&coarse)).terms.itf
            })
            .collect();
        let best_first = |scores: &[f64]| {
            let mut order: Vec<usize> = (0..scores.len()).collect();
            order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]).then(a.cmp(&b)));
            order
        };
        // The most promising few take a short optimisation on the coarse objective, and are
        // ranked again by where it took them: a candidate 20 degrees from the right basin can
        // score worse than one sitting in a wrong one.
        let shortlist: Vec<usize> = best_first(&scores).into_iter().take(settings.restarts * 3).collect();
        let quick =
            RinaSettings { iterations: settings.screen_iterations.max(1), patience: usize::MAX, ..settings.clone() };
        let refined: Vec<(f64, UnitQuaternion<f64>)> = shortlist
            .par_iter()
            .map(|&i| {
                let mut state = RestartState::new(&coarse, at(candidates[i]), i);
                while !state.done && !observer.should_stop() {
                    state.step(&coarse, &quick, &Silent);
                }
                (state.best.0, state.best.1.rotation)
            })
            .collect();
        let order = best_first(&refined.iter().map(|r| r.0).collect::<Vec<_>>());
        order.iter().take(settings.restarts).map(|&k| refined[k].1).collect()
    } else {
        candidate_rotations(settings.restarts, settings, seed)
    };
    rotations
        .into_iter()
        .enumerate()
        .map(|(k, rotation)| {
            let mut rng = sampling::rng(seed, sampling::stream::RESTARTS + 500 + k as u64);
            let noise = Vector3::from_fn(|_, _| settings.translation_std * standard_normal(&mut rng));
            RigidPose { translation: frame.target.coords + noise, ..at(rotation) }
        })
        .collect()
}

/// Runs every restart and picks the best. Restarts advance in rounds of `round` iterations,
/// in parallel; after each round, restarts whose best objective is above `prune_ratio` times
/// the best of all stop early (they are in a worse basin and rarely catch up). Decisions depend
/// only on the losses, so the result is the same for any thread count.
pub fn run_rina(
    objective: &RigidObjective,
    frame: &CentroidFrame,
    settings: &RinaSettings,
    seed: u64,
    observer: &dyn Observer,
) -> RinaResult {
    let starts = initial_poses(objective, frame, settings, seed, observer);
    // Each state holds its own search hints (about 145 kB at the defaults): with many restarts
    // their setup takes seconds, and a stop there leaves the rest unbegun.
    let mut states: Vec<RestartState> = Vec::with_capacity(starts.len());
    for (k, &start) in starts.iter().enumerate() {
        if observer.should_stop() {
            states.push(RestartState::unbegun(start, k));
            continue;
        }
        observer.restart_begins(k, &start);
        states.push(RestartState::new(objective, start, k));
    }
    let round = settings.round.max(1);
    while states.iter().any(|s| !s.done) {
        states.par_iter_mut().filter(|s| !s.done).for_each(|s| {
            for _ in 0..round {
                if s.done || observer.should_stop() {
                    break;
                }
                s.step(objective, settings, observer);
            }
        });
        if observer.should_stop() {
            break;
        }
        if settings.prune_ratio > 0.0 {
            let best = states.iter().map(|s| s.best.0).fold(f64::INFINITY, f64::min);
            for s in states.iter_mut().filter(|s| !s.done) {
                if s.best.0 > settings.prune_ratio * best && s.iteration >= settings.prune_after {
                    s.stop(StopReason::Pruned);
                }
            }
        }
        if settings.merge_translation > 0.0 || settings.merge_itf_rms > 0.0 {
            merge_converged(&mut states, settings);
        }
    }
    let restarts: Vec<RestartResult> = states.into_iter().map(|s| s.result()).collect();
    for r in &restarts {
        observer.restart_ends(r);
    }
    let best = (0..restarts.len())
        .min_by(|&a, &b| restarts[a].terms.total.total_cmp(&restarts[b].terms.total).then(a.cmp(&b)))
        .unwrap_or(0);
    RinaResult { restarts, best }
}

/// Restarts that have reached the same pose are one: a running restart whose current pose is
/// within `merge_translation` and `merge_rotation_deg` of a better running one's stops there
/// (it would only repeat the better one's remaining iterations). Decided on losses and poses
/// in restart order, so the same on any thread count.
fn merge_converged(states: &mut [RestartState], settings: &RinaSettings) {
    let mut order: Vec<usize> = (0..states.len()).filter(|&k| !states[k].done).collect();
    order.sort_by(|&a, &b| states[a].best.0.total_cmp(&states[b].best.0).then(a.cmp(&b)));
    let max_angle = settings.merge_rotation_deg.to_radians();
    for (i, &k) in order.iter().enumerate() {
        let same = order[..i].iter().any(|&better| {
            let (p, q) = (&states[k].pose, &states[better].pose);
            let same_pose =
                (p.translation - q.translation).norm() < settings.merge_translation && p.rotation_error(q) < max_angle;
            let (a, b) = (&states[k].itf_distance, &states[better].itf_distance);
            let same_itf = settings.merge_itf_rms > 0.0
                && !a.is_empty()
                && a.len() == b.len()
                && a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>()
                    < settings.merge_itf_rms.powi(2) * a.len() as f64;
            !states[better].done && (same_pose || same_itf)
        });
        if same && states[k].iteration >= settings.prune_after {
            states[k].stop(StopReason::Merged);
        }
    }
}

/// One restart's optimiser state: Adam on (delta, t), the best pose visited, stopping.
struct RestartState {
    restart: usize,
    start: RigidPose,
    pose: RigidPose,
    adam: Adam,
    hints: Hints,
    best: (f64, RigidPose, LossTerms, usize),
    last_improvement: (f64, usize),
    iteration: usize,
    done: bool,
    stopped: StopReason,
    /// d(T p, O_t) of every ITF point at the last evaluation.
    itf_distance: Vec<f64>,
}

impl RestartState {
    fn new(objective: &RigidObjective, start: RigidPose, restart: usize) -> Self {
        Self::with_hints(start, restart, Hints::new(objective))
    }

    fn with_hints(start: RigidPose, restart: usize, hints: Hints) -> Self {
        Self {
            restart,
            start,
            pose: start,
            adam: Adam::new(6),
            hints,
            best: (f64::INFINITY, start, LossTerms::default(), 0),
            last_improvement: (f64::INFINITY, 0),
            iteration: 0,
            done: false,
            stopped: StopReason::Stopped,
            itf_distance: Vec::new(),
        }
    }

    /// A restart that never begins (the run stopped during the setup): no hints, already done.
    fn unbegun(start: RigidPose, restart: usize) -> Self {
        Self { done: true, ..Self::with_hints(start, restart, Hints::empty()) }
    }

    fn stop(&mut self, reason: StopReason) {
        self.done = true;
        self.stopped = reason;
    }

    fn step(&mut self, objective: &RigidObjective, settings: &RinaSettings, observer: &dyn Observer) {
        let it = self.iteration;
        let mut forces = observer.wants_forces(it).then(Vec::new);
        let eval = match &mut forces {
            Some(f) => objective.evaluate_with(&self.pose, &mut self.hints, |p| f.push(p)),
            None => objective.evaluate(&self.pose, &mut self.hints),
        };
        self.iteration += 1;
        if eval.terms.total < self.best.0 {
            self.best = (eval.terms.total, self.pose, eval.terms, it);
        }
        if eval.terms.total < self.last_improvement.0 * (1.0 - settings.min_improvement) {
            self.last_improvement = (eval.terms.total, it);
        }
        if settings.merge_itf_rms > 0.0 {
            // Kept only for merging restarts by their ITF distances.
            self.itf_distance.clone_from(&eval.itf_distance);
        }
        observer.rina_iteration(Snapshot {
            restart: self.restart,
            iteration: it,
            pose: self.pose,
            terms: eval.terms,
            itf_distance: eval.itf_distance,
            forces,
        });
        if it + 1 >= settings.iterations {
            self.stop(StopReason::Finished);
            return;
        }
        if it - self.last_improvement.1 >= settings.patience {
            self.stop(StopReason::Converged);
            return;
        }
        let s = cosine_schedule(it, settings.iterations, settings.lr_final_fraction);
        let (lr_r, lr_t) = (settings.lr_rotation * s, settings.lr_translation * s);
        let step = self.adam.step(&eval.gradient, &[lr_r, lr_r, lr_r, lr_t, lr_t, lr_t]);
        self.pose =
            self.pose.retract(&Vector3::new(step[0], step[1], step[2]), &Vector3::new(step[3], step[4], step[5]));
    }

    fn result(self) -> RestartResult {
        // A restart stopped before its first iteration (an interrupted run) can never win.
        let unvisited = LossTerms { total: f64::INFINITY, ..LossTerms::default() };
        RestartResult {
            restart: self.restart,
            initial: self.start,
            pose: self.best.1,
            terms: if self.iteration == 0 { unvisited } else { self.best.2 },
            best_iteration: self.best.3,
            iterations: self.iteration,
            stopped: self.stopped,
        }
    }
}
