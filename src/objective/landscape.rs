//! The loss landscape around a pose: the objective (L_ITF, L_PEN and the total, paper Eqs. 2-4)
//! along straight lines through the pose (1D slices along the anchor's six rigid degrees of
//! freedom) and over a plane (a 2D slice along the two directions of largest curvature). It
//! answers whether an optimiser's result is a minimum or a point on a slope that the iteration
//! budget cut short.
//!
//! Directions are in the anchor's own frame: rotation about, and translation along, R e_k for
//! the pose's rotation R. A direction u in R^6 is in units of the ranges (u = 1: the whole
//! rotation or translation range), so that curvatures in radians and in metres compare.

use super::articulated::ArticulatedObjective;
use super::{Hints, LossTerms, RigidObjective};
use crate::distance::SurfaceDistance;
use crate::geometry::pose::RigidPose;
use crate::geometry::{Point3, Vector3};
use crate::hand::kinematics;
use crate::mesh::Mesh;
use rayon::prelude::*;

/// The six rigid degrees of freedom, in the order of [`slices`].
pub const DOF_NAMES: [&str; 6] = ["rotate_x", "rotate_y", "rotate_z", "move_x", "move_y", "move_z"];

/// How far the slices reach on each side of the pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ranges {
    /// Radians.
    pub rotation: f64,
    /// Metres.
    pub translation: f64,
}

impl Ranges {
    /// Ranges that cover what the optimiser travelled: the largest rotation and translation
    /// between a start and its result, with floors (`min_rotation`, `min_translation`) for an
    /// optimiser that barely moved.
    pub fn covering(moves: &[(RigidPose, RigidPose)], min_rotation: f64, min_translation: f64) -> Self {
        let rotation = moves.iter().map(|(a, b)| a.rotation_error(b)).fold(min_rotation, f64::max);
        let translation =
            moves.iter().map(|(a, b)| (a.translation - b.translation).norm()).fold(min_translation, f64::max);
        Self { rotation: rotation.min(std::f64::consts::PI), translation }
    }
}

/// Something whose loss can be probed at rigid poses: the rigid objective, or the articulated
/// one with the articulation held.
pub trait Probe: Sync {
    type Hints: Send;
    fn hints(&self) -> Self::Hints;
    /// The loss terms and the gradient with respect to `[delta (3), t (3)]` at `pose`.
    fn probe(&self, pose: &RigidPose, hints: &mut Self::Hints) -> (LossTerms, [f64; 6]);
}

impl Probe for RigidObjective<'_> {
    type Hints = Hints;
    fn hints(&self) -> Hints {
        Hints::new(self)
    }
    fn probe(&self, pose: &RigidPose, hints: &mut Hints) -> (LossTerms, [f64; 6]) {
        let e = self.evaluate(pose, hints);
        (e.terms, e.gradient)
    }
}

/// DINA's objective at a fixed articulation, moved rigidly: the hand skinned once and placed in
/// the demo's world (B s), then probed as a rigid anchor with DINA's ITF points, weights and
/// penetration vertices, and the regularisers' constant added. The same loss as
/// [`ArticulatedObjective::evaluate`] up to rounding (the target samples are tested in the
/// hand's frame rather than the world's).
pub struct HeldArticulation<'a> {
    objective: &'a ArticulatedObjective<'a>,
    itf_points: Vec<Point3<f64>>,
    pen_points: Vec<Point3<f64>>,
    surface: SurfaceDistance,
    /// The regularisers' value at the held articulation.
    constant: f64,
}

impl<'a> HeldArticulation<'a> {
    pub fn new(objective: &'a ArticulatedObjective<'a>, articulation: &[f64]) -> Self {
        let frames = kinematics::frames(objective.hand, articulation);
        let placed: Vec<Point3<f64>> =
            kinematics::skin(objective.hand, &frames).iter().map(|s| objective.placement.apply(s)).collect();
        let (mut l2, mut l1) = (0.0, 0.0);
        for (t, d) in articulation.iter().zip(objective.demo_articulation) {
            l2 += (t - d).powi(2);
            l1 += (t - d).abs();
        }
        Self {
            objective,
            itf_points: objective.itf_points(&placed),
            pen_points: objective.pen_vertices.iter().map(|&v| placed[v as usize]).collect(),
            surface: SurfaceDistance::new(&Mesh::new(placed, objective.hand.rest.triangles.clone())),
            constant: objective.regulariser * l2 + objective.regulariser_l1 * l1,
        }
    }

    fn rigid(&self) -> RigidObjective<'_> {
        let o = self.objective;
        RigidObjective {
            itf_points: &self.itf_points,
            itf_demo: o.itf_demo,
            itf_weight: Some(o.itf_weight),
            anchor_points: &self.pen_points,
            anchor: &self.surface,
            target: o.target,
            target_samples: o.target_samples,
            weights: o.weights,
        }
    }
}

impl Probe for HeldArticulation<'_> {
    type Hints = Hints;
    fn hints(&self) -> Hints {
        Hints::new(&self.rigid())
    }
    fn probe(&self, pose: &RigidPose, hints: &mut Hints) -> (LossTerms, [f64; 6]) {
        let e = self.rigid().evaluate(pose, hints);
        (LossTerms { total: e.terms.total + self.constant, ..e.terms }, e.gradient)
    }
}

/// `pose` moved by `u` (in units of `ranges`, the anchor's own axes): the rotation R exp([w])
/// with w = R^T-frame axis times angle, i.e. a world rotation about R w, then the translation.
pub fn moved(pose: &RigidPose, ranges: &Ranges, u: &[f64; 6]) -> RigidPose {
    let r = pose.rotation;
    let delta = r * Vector3::new(u[0], u[1], u[2]) * ranges.rotation;
    let dt = r * Vector3::new(u[3], u[4], u[5]) * ranges.translation;
    pose.retract(&delta, &dt)
}

/// One 1D slice: the loss at `offsets` (units of the range, -1 to 1) along one direction.
#[derive(Clone, Debug, PartialEq)]
pub struct Slice {
    pub direction: [f64; 6],
    pub offsets: Vec<f64>,
    pub terms: Vec<LossTerms>,
}

impl Slice {
    /// The sample with the lowest total (the first of equals).
    pub fn lowest(&self) -> usize {
        (0..self.terms.len()).min_by(|&a, &b| self.terms[a].total.total_cmp(&self.terms[b].total)).unwrap_or(0)
    }
}

/// `samples` offsets from -1 to 1; an odd count has 0 (the pose itself) at its centre.
pub fn offsets(samples: usize) -> Vec<f64> {
    let n = samples.max(2);
    (0..n).map(|i| if 2 * i + 1 == n { 0.0 } else { -1.0 + 2.0 * i as f64 / (n - 1) as f64 }).collect()
}

/// The loss along `direction` through `pose`, walking from one end to the other (each
/// evaluation exact, so the values do not depend on the order or the hints).
pub fn slice<P: Probe>(probe: &P, pose: &RigidPose, ranges: &Ranges, direction: [f64; 6], samples: usize) -> Slice {
    let mut hints = probe.hints();
    let offsets = offsets(samples);
    let terms =
        offsets.iter().map(|&s| probe.probe(&moved(pose, ranges, &direction.map(|d| d * s)), &mut hints).0).collect();
    Slice { direction, offsets, terms }
}

/// The six slices along the anchor's own axes ([`DOF_NAMES`]' order), side by side.
pub fn slices<P: Probe>(probe: &P, pose: &RigidPose, ranges: &Ranges, samples: usize) -> Vec<Slice> {
    (0..6)
        .into_par_iter()
        .map(|k| {
            let mut d = [0.0; 6];
            d[k] = 1.0;
            slice(probe, pose, ranges, d, samples)
        })
        .collect()
}

/// The Hessian of the total at `pose` (units of the ranges), by central differences of the
/// analytic gradient with step `h`, made symmetric. L_ITF and L_PEN are piecewise smooth, so
/// this is the curvature at the scale `h`.
pub fn hessian<P: Probe>(probe: &P, pose: &RigidPose, ranges: &Ranges, h: f64) -> nalgebra::Matrix6<f64> {
    let scale =
        [ranges.rotation, ranges.rotation, ranges.rotation, ranges.translation, ranges.translation, ranges.translation];
    let columns: Vec<[f64; 6]> = (0..6)
        .into_par_iter()
        .map(|j| {
            let mut hints = probe.hints();
            let mut u = [0.0; 6];
            u[j] = h;
            let plus = probe.probe(&moved(pose, ranges, &u), &mut hints).1;
            u[j] = -h;
            let minus = probe.probe(&moved(pose, ranges, &u), &mut hints).1;
            // The gradient is in world axes (delta, t); in units of the ranges along the
            // anchor's axes it is R^T g times the range.
            let r = pose.rotation.inverse();
            let unit = |g: &[f64; 6]| {
                let a = r * Vector3::new(g[0], g[1], g[2]);
                let b = r * Vector3::new(g[3], g[4], g[5]);
                [a.x, a.y, a.z, b.x, b.y, b.z]
            };
            let (p, m) = (unit(&plus), unit(&minus));
            std::array::from_fn(|i| (p[i] - m[i]) * scale[i] / (2.0 * h))
        })
        .collect();
    let hm = nalgebra::Matrix6::from_fn(|i, j| columns[j][i]);
    (hm + hm.transpose()) * 0.5
}

/// The two directions of largest curvature (unit vectors in units of the ranges), the larger
/// first, from a symmetric Hessian. Ties break towards the lower axis, so the choice is
/// deterministic.
pub fn principal_directions(hessian: &nalgebra::Matrix6<f64>) -> ([f64; 6], [f64; 6]) {
    let eigen = nalgebra::SymmetricEigen::new(*hessian);
    let mut order: Vec<usize> = (0..6).collect();
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]).then(a.cmp(&b)));
    let column = |k: usize| {
        let v = eigen.eigenvectors.column(k);
        // A sign convention: the largest component positive.
        let big = (0..6).max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs())).unwrap_or(0);
        let s = if v[big] < 0.0 { -1.0 } else { 1.0 };
        std::array::from_fn(|i| v[i] * s)
    };
    (column(order[0]), column(order[1]))
}

/// A 2D slice: the loss over the plane spanned by `a` and `b` through the pose, on a
/// `samples` x `samples` grid of offsets (-1 to 1 each); row i is offset i along `b`.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    pub a: [f64; 6],
    pub b: [f64; 6],
    pub offsets: Vec<f64>,
    /// `terms[i * n + j]`: at offset j along `a` and i along `b`.
    pub terms: Vec<LossTerms>,
}

pub fn plane<P: Probe>(
    probe: &P,
    pose: &RigidPose,
    ranges: &Ranges,
    a: [f64; 6],
    b: [f64; 6],
    samples: usize,
) -> Plane {
    let offsets = offsets(samples);
    let rows: Vec<Vec<LossTerms>> = offsets
        .par_iter()
        .map(|&sb| {
            let mut hints = probe.hints();
            offsets
                .iter()
                .map(|&sa| {
                    let u = std::array::from_fn(|k| a[k] * sa + b[k] * sb);
                    probe.probe(&moved(pose, ranges, &u), &mut hints).0
                })
                .collect()
        })
        .collect();
    Plane { a, b, offsets, terms: rows.into_iter().flatten().collect() }
}

/// Everything the landscape view shows about one result.
#[derive(Clone, Debug, PartialEq)]
pub struct Landscape {
    pub ranges: Ranges,
    pub slices: Vec<Slice>,
    pub plane: Plane,
}

/// The 2D slice's samples per side for `samples` per 1D slice: about half, odd (so that the
/// pose is a sample), at least 3. The plane costs its square, so it is coarser than the lines.
pub fn plane_samples(samples: usize) -> usize {
    (samples / 2).max(3) | 1
}

/// The landscape at `pose`: the six 1D slices, `samples` per side, and the 2D slice along the
/// two directions of largest curvature, [`plane_samples`] per side. Costs 6 `samples` + 12 +
/// [`plane_samples`]^2 evaluations.
pub fn landscape<P: Probe>(probe: &P, pose: &RigidPose, ranges: Ranges, samples: usize) -> Landscape {
    let slices = slices(probe, pose, &ranges, samples);
    let h = hessian(probe, pose, &ranges, 2.0 / samples.max(2) as f64);
    let (a, b) = principal_directions(&h);
    Landscape { ranges, slices, plane: plane(probe, pose, &ranges, a, b, plane_samples(samples)) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quadratic bowl in pose space, to check the directions and the slices by hand.
    struct Bowl(nalgebra::Matrix6<f64>);
    impl Probe for Bowl {
        type Hints = ();
        fn hints(&self) {}
        fn probe(&self, pose: &RigidPose, _: &mut ()) -> (LossTerms, [f64; 6]) {
            // Coordinates of the pose: the rotation vector and the translation (world axes).
            let w = pose.rotation.scaled_axis();
            let x = nalgebra::Vector6::new(w.x, w.y, w.z, pose.translation.x, pose.translation.y, pose.translation.z);
            let g = self.0 * x;
            let total = 0.5 * x.dot(&g);
            (LossTerms { itf: total, total, ..Default::default() }, std::array::from_fn(|i| g[i]))
        }
    }

    #[test]
    fn offsets_are_symmetric_with_the_pose_at_the_centre() {
        let o = offsets(5);
        assert_eq!(o, vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
        assert_eq!(offsets(4).len(), 4);
        assert_eq!(offsets(0), vec![-1.0, 1.0]);
    }

    #[test]
    fn the_bowls_slices_are_lowest_at_its_bottom_and_the_curvature_finds_its_steep_axes() {
        let h = nalgebra::Matrix6::from_diagonal(&nalgebra::Vector6::new(1.0, 2.0, 3.0, 400.0, 900.0, 100.0));
        let bowl = Bowl(h);
        let pose = RigidPose::identity_about(Point3::origin());
        let pose = RigidPose { translation: Vector3::zeros(), ..pose };
        let ranges = Ranges { rotation: 0.2, translation: 0.05 };
        for s in slices(&bowl, &pose, &ranges, 9) {
            assert_eq!(s.lowest(), 4, "the bottom is at the centre");
            assert_eq!(s.terms[4].total, 0.0);
        }
        // In units of the ranges the curvatures are 0.04, 0.08, 0.12, 1.0, 2.25, 0.25: the two
        // largest are move_y then move_x.
        let hess = hessian(&bowl, &pose, &ranges, 0.1);
        for (i, expected) in [0.04, 0.08, 0.12, 1.0, 2.25, 0.25].iter().enumerate() {
            assert!((hess[(i, i)] - expected).abs() < 1e-6, "{i}: {}", hess[(i, i)]);
        }
        let (a, b) = principal_directions(&hess);
        assert!((a[4] - 1.0).abs() < 1e-9 && (b[3] - 1.0).abs() < 1e-9, "{a:?} {b:?}");
        // Off the bottom, the slice through the pose is lowest towards it.
        let off = pose.retract(&Vector3::zeros(), &Vector3::new(0.02, 0.0, 0.0));
        let s = &slices(&bowl, &off, &ranges, 11)[3];
        assert!(s.offsets[s.lowest()] < 0.0, "the slope leads back to the bottom");
    }
}
