//! The objective of the interaction analogy (paper section 3.2, Eqs. 2-4), for a rigid anchor:
//!
//! - L_ITF(T) = sum over ITF points p of | d(p, O_s) - d(T p, O_t) |  (Eq. 2);
//! - L_PEN(T) = sum over anchor points x_i inside O_t of (x_t - x_i) . n_t
//!   plus lambda times the sum over target samples x_j inside T O_a of (x_a - x_j) . n_a (Eq. 3),
//!   where x_t (x_a) is the nearest point of the other surface, n_t (n_a) its outward normal;
//! - total = w_itf L_ITF + w_pen L_PEN  (Eq. 4 with w_itf = w_pen = 1).
//!
//! Gradients are analytic, with respect to a left rotation increment delta (world axes) and the
//! translation t of [`RigidPose`]: for a point moved to x = R (p - c) + t with loss gradient g at
//! x, dL/dt = g and dL/d delta = (R (p - c)) x g. The distance gradient is the unit vector from
//! the nearest point (the nearest point moves along the surface, which does not change d to first
//! order); the penetration gradient is -n_t for anchor points and, for target samples, n_a for t
//! and (x_j - t) x n_a for delta. Both are checked against finite differences in the tests.

pub mod articulated;
pub mod contactopt;
pub mod landscape;

use crate::distance::SurfaceDistance;
use crate::geometry::pose::RigidPose;
use crate::geometry::{Point3, Vector3};

pub use crate::settings::objective::{ObjectiveConfig, Weights};

/// Per-point weights of L_ITF, w_k proportional to 1 / (d_k + falloff) and with a mean of 1 so
/// that the term keeps its balance against L_PEN; all 1 when `falloff` is 0 (Eq. 2). Why
/// 1 / d: what makes an interaction is where the anchor is close to the object (IBS descriptors
/// weigh by nearness for the same reason, Zhao et al. 2014), and an error of the same size
/// matters more, relative to the distance, near contact than far from it.
pub fn itf_weights(demo_distance: &[f64], falloff: f64) -> Vec<f64> {
    if falloff <= 0.0 || demo_distance.is_empty() {
        return vec![1.0; demo_distance.len()];
    }
    let raw: Vec<f64> = demo_distance.iter().map(|d| 1.0 / (d.max(0.0) + falloff)).collect();
    let mean = raw.iter().sum::<f64>() / raw.len() as f64;
    raw.into_iter().map(|w| w / mean).collect()
}

/// Loss terms at one pose. `pen` is the whole L_PEN (its target part already times lambda).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct LossTerms {
    pub itf: f64,
    pub pen: f64,
    pub pen_anchor: f64,
    pub pen_target: f64,
    pub total: f64,
}

/// Everything the rigid objective needs, all in world coordinates of the demo (the anchor)
/// and of the target.
pub struct RigidObjective<'a> {
    /// ITF points X_a on the anchor, and their demo distances d(p, O_s).
    pub itf_points: &'a [Point3<f64>],
    pub itf_demo: &'a [f64],
    /// Each ITF point's weight in L_ITF (`None`: all 1, as RINA's is). DINA's objective with its
    /// articulation held is a rigid one with weights ([`landscape::HeldArticulation`]).
    pub itf_weight: Option<&'a [f64]>,
    /// Anchor points tested for penetration into the target (its vertices, or a subset).
    pub anchor_points: &'a [Point3<f64>],
    /// The anchor surface, for target samples inside it.
    pub anchor: &'a SurfaceDistance,
    pub target: &'a SurfaceDistance,
    pub target_samples: &'a [Point3<f64>],
    pub weights: Weights,
}

/// What the previous evaluations learnt, to make the next one cheaper without changing its
/// result: the triangle each point found nearest (the next query only searches that far), and
/// for penetration points found outside, where they were and how far from the surface.
/// Distance is 1-Lipschitz, so a point that has moved less than that clearance cannot have
/// crossed the surface and needs no query.
#[derive(Clone, Debug)]
pub struct Hints {
    itf: Vec<u32>,
    anchor: Vec<u32>,
    target: Vec<u32>,
    anchor_clear: Vec<(Point3<f64>, f64)>,
    target_clear: Vec<(Point3<f64>, f64)>,
}

const NO_HINT: u32 = u32::MAX;

impl Hints {
    pub fn new(objective: &RigidObjective) -> Self {
        Self {
            itf: vec![NO_HINT; objective.itf_points.len()],
            anchor: vec![NO_HINT; objective.anchor_points.len()],
            target: vec![NO_HINT; objective.target_samples.len()],
            anchor_clear: vec![(Point3::origin(), -1.0); objective.anchor_points.len()],
            target_clear: vec![(Point3::origin(), -1.0); objective.target_samples.len()],
        }
    }

    /// No hints, for a state that never evaluates.
    pub fn empty() -> Self {
        Self {
            itf: Vec::new(),
            anchor: Vec::new(),
            target: Vec::new(),
            anchor_clear: Vec::new(),
            target_clear: Vec::new(),
        }
    }
}

/// Loss terms, the gradient `[d delta (3), d t (3)]`, and d(T p, O_t) for every ITF point.
#[derive(Clone, Debug)]
pub struct Evaluation {
    pub terms: LossTerms,
    pub gradient: [f64; 6],
    pub itf_distance: Vec<f64>,
}

/// Which term of the loss a point's pull or push belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Term {
    /// An ITF point's |d_demo - d(x, O_t)| (L_ITF).
    Itf,
    /// An anchor point inside the target (L_PEN's first sum).
    PenAnchor,
    /// A target sample inside the anchor (L_PEN's second sum, times lambda).
    PenTarget,
}

/// One point's share of the gradient: where it acts (world) and the gradient of its own term
/// of the total loss with respect to moving the anchor's surface there. The force the
/// optimiser feels from it is `-gradient`; summed as a wrench about the pose's centre
/// (`sum g`, `sum (x - t) x g`) they make [`Evaluation::gradient`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointForce {
    pub term: Term,
    pub at: Point3<f64>,
    pub gradient: Vector3<f64>,
}

fn nearest(surface: &SurfaceDistance, p: &Point3<f64>, hint: &mut u32) -> crate::distance::Closest {
    let c = if *hint == NO_HINT { surface.closest(p) } else { surface.closest_near(p, *hint) };
    *hint = c.triangle;
    c
}

fn inside_box(p: &Point3<f64>, lo: &Point3<f64>, hi: &Point3<f64>) -> bool {
    (0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k])
}

/// The penetration query of point `x` against `surface`, skipped (None) when `x` is provably
/// outside: outside the bounding box, closer to where it was last seen outside than its
/// clearance there, or inside the clear ball of a grid node (when the surface has a grid).
fn penetration(
    surface: &SurfaceDistance,
    bounds: &(Point3<f64>, Point3<f64>),
    x: &Point3<f64>,
    hint: &mut u32,
    clear: &mut (Point3<f64>, f64),
) -> Option<crate::distance::SignedClosest> {
    if !inside_box(x, &bounds.0, &bounds.1) || (x - clear.0).norm() < clear.1 || surface.surely_outside(x) {
        return None;
    }
    let s = surface.signed(x, nearest(surface, x, hint));
    if s.inside {
        *clear = (*x, -1.0);
        Some(s)
    } else {
        *clear = (*x, s.closest.distance);
        None
    }
}

impl RigidObjective<'_> {
    pub fn evaluate(&self, pose: &RigidPose, hints: &mut Hints) -> Evaluation {
        self.evaluate_with(pose, hints, |_| {})
    }

    /// Every point's pull (L_ITF) and push (L_PEN) at `pose`, in the order the loss sums them.
    pub fn forces(&self, pose: &RigidPose) -> Vec<PointForce> {
        let mut forces = Vec::new();
        self.evaluate_with(pose, &mut Hints::new(self), |f| forces.push(f));
        forces
    }

    /// [`Self::evaluate`], handing each point's share of the gradient to `sink` as it is added.
    pub fn evaluate_with(&self, pose: &RigidPose, hints: &mut Hints, mut sink: impl FnMut(PointForce)) -> Evaluation {
        let mut grad_delta = Vector3::zeros();
        let mut grad_t = Vector3::zeros();
        let mut terms = LossTerms::default();
        let mut accumulate = |q: Vector3<f64>, g: Vector3<f64>| {
            grad_t += g;
            grad_delta += q.cross(&g);
        };

        // L_ITF: |d_demo - d(T p, O_t)|, gradient sign(residual) times the unit distance gradient.
        let mut itf_distance = Vec::with_capacity(self.itf_points.len());
        if self.weights.itf != 0.0 {
            for (k, p) in self.itf_points.iter().enumerate() {
                let q = pose.rotation * (p - pose.pivot);
                let x = Point3::from(q + pose.translation);
                let c = nearest(self.target, &x, &mut hints.itf[k]);
                let residual = c.distance - self.itf_demo[k];
                // A weight of 1 leaves every product as it is, bit for bit.
                let w = self.itf_weight.map_or(1.0, |w| w[k]);
                terms.itf += w * residual.abs();
                itf_distance.push(c.distance);
                if c.distance > 0.0 && residual != 0.0 {
                    let g = (x - c.point) * (self.weights.itf * w * residual.signum() / c.distance);
                    accumulate(q, g);
                    sink(PointForce { term: Term::Itf, at: x, gradient: g });
                }
            }
        }

        if self.weights.pen != 0.0 {
            // Anchor points inside the target: depth (x_t - x) . n_t, gradient -n_t.
            let bounds = *self.target.bounds();
            for (k, p) in self.anchor_points.iter().enumerate() {
                let q = pose.rotation * (p - pose.pivot);
                let x = Point3::from(q + pose.translation);
                if let Some(s) = penetration(self.target, &bounds, &x, &mut hints.anchor[k], &mut hints.anchor_clear[k])
                {
                    let depth = (s.closest.point - x).dot(&s.normal).max(0.0);
                    terms.pen_anchor += depth;
                    let g = -s.normal * self.weights.pen;
                    accumulate(q, g);
                    sink(PointForce { term: Term::PenAnchor, at: x, gradient: g });
                }
            }
            // Target samples inside the moved anchor, measured in the anchor's own frame.
            let bounds = *self.anchor.bounds();
            for (k, x) in self.target_samples.iter().enumerate() {
                let y = pose.inverse_apply(x);
                if let Some(s) = penetration(self.anchor, &bounds, &y, &mut hints.target[k], &mut hints.target_clear[k])
                {
                    let depth = (s.closest.point - y).dot(&s.normal).max(0.0);
                    terms.pen_target += self.weights.lambda * depth;
                    let n = pose.rotation * s.normal;
                    let w = self.weights.pen * self.weights.lambda;
                    grad_t += n * w;
                    grad_delta += (x.coords - pose.translation).cross(&n) * w;
                    sink(PointForce { term: Term::PenTarget, at: *x, gradient: n * w });
                }
            }
        }
        terms.pen = terms.pen_anchor + terms.pen_target;
        terms.total = self.weights.itf * terms.itf + self.weights.pen * terms.pen;
        Evaluation {
            terms,
            gradient: [grad_delta.x, grad_delta.y, grad_delta.z, grad_t.x, grad_t.y, grad_t.z],
            itf_distance,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::itf_weights;

    #[test]
    fn itf_weights_fall_off_with_distance_and_average_one() {
        let d = [0.0, 0.001, 0.004, 0.02, 0.05];
        assert_eq!(itf_weights(&d, 0.0), vec![1.0; 5]);
        let w = itf_weights(&d, 0.004);
        assert!((w.iter().sum::<f64>() / 5.0 - 1.0).abs() < 1e-12);
        assert!(w.windows(2).all(|p| p[0] > p[1]), "{w:?}");
        // The ratio of two weights is the inverse ratio of (d + falloff), by brute force.
        assert!((w[0] / w[2] - (0.004 + 0.004) / 0.004).abs() < 1e-12);
        assert!(itf_weights(&[], 0.004).is_empty());
    }
}
