//! C_RINA_C (paper section 4.2): ContactOpt's optimisation (Grady et al. 2021) started from
//! RINA's result, the hand's target contact map taken from the demo and the object's from RINA's
//! result. The schedule is ContactOpt's (`run_contactopt.py` defaults): 8 restarts, each from the
//! start turned by random angles of N(0, 5 deg) about three axes and moved by N(0, 2 cm) per
//! axis, 250 iterations of Adam with AMSGrad at a rate of 0.01 (rotation in radians, the
//! articulation in its own units: MANO's PCA coefficients or joint angles), translation at 0.3
//! of it; the restart with the lowest final loss is kept.

use super::adam::Adam;
use super::Observer;
use crate::geometry::pose::{standard_normal, RigidPose};
use crate::geometry::Vector3;
use crate::objective::articulated::HandPose;
use crate::objective::contactopt::{ContactObjective, ContactTerms};

#[derive(Clone, Debug, PartialEq)]
pub struct ContactOptSettings {
    pub restarts: usize,
    pub iterations: usize,
    pub lr: f64,
    /// The translation's share of the rate (ContactOpt's `w_opt_trans`).
    pub translation_share: f64,
    pub restart_rotation_deg: f64,
    pub restart_translation: f64,
}

impl Default for ContactOptSettings {
    fn default() -> Self {
        Self {
            restarts: 8,
            iterations: 250,
            lr: 0.01,
            translation_share: 0.3,
            restart_rotation_deg: 5.0,
            restart_translation: 0.02,
        }
    }
}

/// One optimisation from `start`: the final pose and terms (ContactOpt keeps the last).
pub fn optimise_from(
    objective: &ContactObjective,
    start: HandPose,
    s: &ContactOptSettings,
    observer: &dyn Observer,
) -> (HandPose, ContactTerms, ContactTerms, usize) {
    let dofs = start.articulation.len();
    let mut pose = start;
    objective.hand.hand.clamp(&mut pose.articulation);
    let mut adam = Adam::amsgrad(6 + dofs);
    let mut lr =
        vec![s.lr, s.lr, s.lr, s.lr * s.translation_share, s.lr * s.translation_share, s.lr * s.translation_share];
    lr.resize(6 + dofs, s.lr);
    let (mut first, mut iterations) = (None, 0);
    for _ in 0..s.iterations.max(1) {
        if observer.should_stop() {
            break;
        }
        let (terms, gradient) = objective.evaluate(&pose);
        first.get_or_insert(terms);
        iterations += 1;
        let step = adam.step(&gradient, &lr);
        pose.rigid =
            pose.rigid.retract(&Vector3::new(step[0], step[1], step[2]), &Vector3::new(step[3], step[4], step[5]));
        for (angle, d) in pose.articulation.iter_mut().zip(&step[6..]) {
            *angle += d;
        }
        objective.hand.hand.clamp(&mut pose.articulation);
    }
    // The loss of the pose returned, after the last step.
    let (last, _) = objective.evaluate(&pose);
    (pose, first.unwrap_or(last), last, iterations)
}

/// `start` turned about its pivot by random angles and moved, as ContactOpt's restarts are.
pub fn perturbed(start: &RigidPose, s: &ContactOptSettings, rng: &mut impl rand::Rng) -> RigidPose {
    let deg = s.restart_rotation_deg.to_radians();
    let (z, y, x) = (standard_normal(rng) * deg, standard_normal(rng) * deg, standard_normal(rng) * deg);
    let turn = nalgebra::UnitQuaternion::from_euler_angles(x, y, z);
    let shift = Vector3::new(standard_normal(rng), standard_normal(rng), standard_normal(rng)) * s.restart_translation;
    RigidPose { rotation: turn * start.rotation, translation: start.translation + shift, pivot: start.pivot }
}

/// ContactOpt's result: the kept restart's pose, its iterations and ContactOpt's losses.
#[derive(Clone, Debug)]
pub struct ContactOptResult {
    pub pose: HandPose,
    pub iterations: usize,
    pub losses: ContactOptLosses,
}

/// ContactOpt's own losses: the kept restart's at its start and end, and every restart's final
/// total.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ContactOptLosses {
    pub start: ContactTerms,
    pub end: ContactTerms,
    pub restart_totals: Vec<f64>,
}

/// Every restart from `start` (in parallel; the result does not depend on the thread count),
/// the lowest final loss kept.
pub fn run_contactopt(
    objective: &ContactObjective,
    start: &HandPose,
    s: &ContactOptSettings,
    seed: u64,
    observer: &dyn Observer,
) -> ContactOptResult {
    use rayon::prelude::*;
    let mut rng = crate::sampling::rng(seed, crate::sampling::stream::CONTACTOPT);
    let starts: Vec<HandPose> = (0..s.restarts.max(1))
        .map(|_| HandPose { rigid: perturbed(&start.rigid, s, &mut rng), articulation: start.articulation.clone() })
        .collect();
    let runs: Vec<_> = starts.into_par_iter().map(|p| optimise_from(objective, p, s, observer)).collect();
    let restart_totals: Vec<f64> = runs.iter().map(|r| r.2.total).collect();
    let best = (0..runs.len()).min_by(|&a, &b| restart_totals[a].total_cmp(&restart_totals[b])).unwrap_or(0);
    let (pose, start, end, iterations) =
        runs.into_iter().nth(best).unwrap_or((start.clone(), Default::default(), Default::default(), 0));
    ContactOptResult { pose, iterations, losses: ContactOptLosses { start, end, restart_totals } }
}
