//! DINA, the deformable step (paper section 3.2, "Rigid-to-deformable optimization"): from
//! RINA's best rigid pose, the global pose and the hand's articulation are optimised together on
//! L_ITF + L_PEN. Joint limits hold at every iteration (each step is projected back into them).
//! One sequential run per start: the same result on any thread count.
//!
//! Beyond the paper (which starts from RINA's single best pose), DINA can start from the best K
//! distinct RINA results ([`distinct_starts`]) and keep the start that ends lowest on the same
//! objective: RINA's ranking is made with the demo's articulation, and a basin that is second
//! for the rigid hand can be first once the fingers move.

use super::adam::{cosine_schedule, Adam};
use super::observer::{Buffered, DinaSnapshot, Observer};
use crate::geometry::Vector3;
use crate::objective::articulated::{ArticulatedHints, ArticulatedObjective, HandPose};
use crate::objective::LossTerms;

pub use crate::settings::dina::DinaSettings;

/// The hand after an articulated optimisation: DINA's (the paper's deformable step), or a
/// baseline's in its place (the one-step variant, ContactOpt), whichever the variant ran.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ArticulatedResult {
    #[serde(skip)]
    pub pose: HandPose,
    /// L_ITF and L_PEN (DINA's objective) at the start (RINA's result) and of the returned
    /// (best visited) pose, whichever method optimised it.
    pub start_terms: LossTerms,
    pub terms: LossTerms,
    pub best_iteration: usize,
    pub iterations: usize,
    /// The RINA restart the kept result started from.
    pub from_restart: usize,
    /// Every start tried (one entry per start; the kept one is `from_restart`'s).
    pub starts: Vec<DinaStart>,
    /// ContactOpt's own losses, when ContactOpt made this result (it minimises them, not DINA's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contactopt: Option<super::contactopt::ContactOptLosses>,
}

/// One DINA start: the RINA restart it began at, and its objective before and after.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DinaStart {
    pub restart: usize,
    pub start_total: f64,
    pub total: f64,
    pub iterations: usize,
}

impl DinaStart {
    /// The start at RINA restart `restart` that made `r`.
    pub fn of(restart: usize, r: &ArticulatedResult) -> Self {
        Self { restart, start_total: r.start_terms.total, total: r.terms.total, iterations: r.iterations }
    }
}

/// The RINA restarts DINA starts from: the `k` best that ran (lowest objective first, ties to
/// the lower index), each farther than `translation` (metres) or `rotation_deg` from every one
/// already taken, and none that RINA merged into a better one (it describes the same
/// interaction). Always holds RINA's best first.
pub fn distinct_starts(
    restarts: &[crate::optimise::RestartResult],
    k: usize,
    translation: f64,
    rotation_deg: f64,
) -> Vec<usize> {
    use crate::optimise::StopReason;
    let mut order: Vec<usize> = (0..restarts.len()).filter(|&i| restarts[i].terms.total.is_finite()).collect();
    order.sort_by(|&a, &b| restarts[a].terms.total.total_cmp(&restarts[b].terms.total).then(a.cmp(&b)));
    let mut picked: Vec<usize> = Vec::new();
    for i in order {
        if picked.len() >= k.max(1) {
            break;
        }
        let (p, merged) = (&restarts[i].pose, restarts[i].stopped == StopReason::Merged);
        let near = picked.iter().any(|&j| {
            let q = &restarts[j].pose;
            (p.translation - q.translation).norm() <= translation && p.rotation_error(q) <= rotation_deg.to_radians()
        });
        if picked.is_empty() || (!near && !merged) {
            picked.push(i);
        }
    }
    picked
}

/// DINA from several starts (`(restart, pose)`, best first), side by side; the lowest final
/// objective wins, ties to the earlier start. With one start this is [`run_dina`] itself. The
/// observer sees the winner's iterations only, once all have ended.
pub fn run_dina_starts(
    objective: &ArticulatedObjective,
    starts: &[(usize, HandPose)],
    settings: &DinaSettings,
    observer: &dyn Observer,
) -> ArticulatedResult {
    use rayon::prelude::*;
    if let [(restart, start)] = starts {
        let mut r = run_dina(objective, start.clone(), settings, observer);
        r.from_restart = *restart;
        r.starts = vec![DinaStart::of(*restart, &r)];
        return r;
    }
    let runs: Vec<(ArticulatedResult, Buffered)> = starts
        .par_iter()
        .map(|(restart, start)| {
            let buffer = Buffered::new(observer);
            let mut r = run_dina(objective, start.clone(), settings, &buffer);
            r.from_restart = *restart;
            (r, buffer)
        })
        .collect();
    let best = (0..runs.len())
        .min_by(|&a, &b| runs[a].0.terms.total.total_cmp(&runs[b].0.terms.total).then(a.cmp(&b)))
        .unwrap_or(0);
    let all: Vec<DinaStart> = runs.iter().map(|(r, _)| DinaStart::of(r.from_restart, r)).collect();
    let (mut kept, buffer) = runs.into_iter().nth(best).expect("at least one start");
    buffer.replay();
    kept.starts = all;
    kept
}

pub fn run_dina(
    objective: &ArticulatedObjective,
    start: HandPose,
    settings: &DinaSettings,
    observer: &dyn Observer,
) -> ArticulatedResult {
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
        let mut forces = observer.wants_forces(it).then(Vec::new);
        let eval = match &mut forces {
            Some(f) => objective.evaluate_with(&pose, &mut hints, |p| f.push(p)),
            None => objective.evaluate(&pose, &mut hints),
        };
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
            forces,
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
    ArticulatedResult {
        pose: best.1,
        start_terms: start_terms.unwrap_or_default(),
        terms: best.2,
        best_iteration: best.3,
        iterations,
        from_restart: 0,
        starts: Vec::new(),
        contactopt: None,
    }
}

#[cfg(test)]
mod tests {
    use super::distinct_starts;
    use crate::geometry::pose::RigidPose;
    use crate::geometry::{Point3, Vector3};
    use crate::objective::LossTerms;
    use crate::optimise::{RestartResult, StopReason};

    fn restart(k: usize, total: f64, x: f64, stopped: StopReason) -> RestartResult {
        let pose = RigidPose {
            rotation: nalgebra::UnitQuaternion::identity(),
            translation: Vector3::new(x, 0.0, 0.0),
            pivot: Point3::origin(),
        };
        RestartResult {
            restart: k,
            initial: pose,
            pose,
            terms: LossTerms { total, ..LossTerms::default() },
            best_iteration: 0,
            iterations: if total.is_finite() { 10 } else { 0 },
            stopped,
        }
    }

    #[test]
    fn starts_are_the_best_distinct_restarts() {
        use StopReason::*;
        let r = [
            restart(0, 3.0, 0.0, Finished),
            restart(1, 1.0, 0.1, Finished),
            restart(2, 1.5, 0.1005, Converged), // within 1 mm of restart 1: the same pose
            restart(3, 2.0, 0.3, Merged),       // merged into a better one by RINA
            restart(4, f64::INFINITY, 0.5, Stopped), // never ran
            restart(5, 2.5, 0.2, Pruned),
        ];
        assert_eq!(distinct_starts(&r, 1, 0.001, 1.0), vec![1]);
        assert_eq!(distinct_starts(&r, 3, 0.001, 1.0), vec![1, 5, 0]);
        assert_eq!(distinct_starts(&r, 10, 0.001, 1.0), vec![1, 5, 0]);
        // A turn beyond the angle threshold is distinct even at the same position.
        let mut turned = r.clone();
        turned[2].pose.rotation = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, 5f64.to_radians());
        assert_eq!(distinct_starts(&turned, 2, 0.001, 1.0), vec![1, 2]);
    }
}
