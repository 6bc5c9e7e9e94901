//! DINA, the deformable step (paper section 3.2, "Rigid-to-deformable optimization"): from
//! RINA's best rigid pose, the global pose and the hand's articulation are optimised together on
//! L_ITF + L_PEN. Joint limits hold at every iteration (each step is projected back into them).
//! One sequential run: the same result on any thread count.

use super::adam::{cosine_schedule, Adam};
use super::observer::{DinaSnapshot, Observer};
use crate::geometry::Vector3;
use crate::objective::articulated::{ArticulatedHints, ArticulatedObjective, HandPose};
use crate::objective::LossTerms;

/// DINA's settings and their defaults (the paper gives none).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DinaSettings {
    /// Adam iterations.
    pub iterations: usize,
    /// Initial learning rates: radians per step (global rotation, joint angles), metres.
    pub lr_rotation: f64,
    pub lr_translation: f64,
    pub lr_articulation: f64,
    /// The rates decay (cosine) to this fraction at the last iteration.
    pub lr_final_fraction: f64,
    /// Stop when the best objective has not improved by `min_improvement` (relative) for
    /// `patience` iterations.
    pub patience: usize,
    pub min_improvement: f64,
    /// Weight of sum (theta - theta_demo)^2 (radians squared) added to the objective. 0, as the
    /// paper, which argues the two-step optimisation replaces such a regulariser (Figure 4).
    pub regulariser: f64,
}

impl Default for DinaSettings {
    fn default() -> Self {
        Self {
            iterations: 200,
            lr_rotation: 0.01,
            lr_translation: 0.001,
            lr_articulation: 0.04,
            lr_final_fraction: 0.05,
            patience: 40,
            min_improvement: 1e-5,
            regulariser: 0.0,
        }
    }
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct DinaResult {
    #[serde(skip)]
    pub pose: HandPose,
    /// Loss terms at the start (RINA's result) and of the returned (best visited) pose.
    pub start_terms: LossTerms,
    pub terms: LossTerms,
    pub best_iteration: usize,
    pub iterations: usize,
}

pub fn run_dina(
    objective: &ArticulatedObjective,
    start: HandPose,
    settings: &DinaSettings,
    observer: &dyn Observer,
) -> DinaResult {
    let dofs = start.articulation.len();
    let mut pose = start;
    objective.hand.clamp(&mut pose.articulation);
    let mut adam = Adam::new(6 + dofs);
    let mut hints = ArticulatedHints::new(objective);
    let mut best = (f64::INFINITY, pose.clone(), LossTerms::default(), 0);
    let mut start_terms = None;
    let mut last_improvement = (f64::INFINITY, 0);
    let mut iterations = 0;
    for it in 0..settings.iterations.max(1) {
        if observer.should_stop() {
            break;
        }
        let eval = objective.evaluate(&pose, &mut hints);
        iterations = it + 1;
        start_terms.get_or_insert(eval.terms);
        if eval.terms.total < best.0 {
            best = (eval.terms.total, pose.clone(), eval.terms, it);
        }
        if eval.terms.total < last_improvement.0 * (1.0 - settings.min_improvement) {
            last_improvement = (eval.terms.total, it);
        }
        observer.dina_iteration(DinaSnapshot {
            iteration: it,
            pose: pose.clone(),
            terms: eval.terms,
            itf_distance: eval.itf_distance,
            vertices: eval.vertices,
        });
        if it - last_improvement.1 >= settings.patience || it + 1 >= settings.iterations {
            break;
        }
        let s = cosine_schedule(it, settings.iterations, settings.lr_final_fraction);
        let (r, t, a) = (settings.lr_rotation * s, settings.lr_translation * s, settings.lr_articulation * s);
        let mut lr = vec![r, r, r, t, t, t];
        lr.resize(6 + dofs, a);
        let step = adam.step(&eval.gradient, &lr);
        pose.rigid =
            pose.rigid.retract(&Vector3::new(step[0], step[1], step[2]), &Vector3::new(step[3], step[4], step[5]));
        for (angle, d) in pose.articulation.iter_mut().zip(&step[6..]) {
            *angle += d;
        }
        objective.hand.clamp(&mut pose.articulation);
    }
    DinaResult {
        pose: best.1,
        start_terms: start_terms.unwrap_or_default(),
        terms: best.2,
        best_iteration: best.3,
        iterations,
    }
}
