//! The objective of DINA (paper section 3.2, Eqs. 2-4 with O'_a = T D(O_a)): the same L_ITF and
//! L_PEN as [`super::RigidObjective`], with the hand deformed by its articulation D and moved by
//! the global pose T. ITF points are attached to the hand's surface (a triangle and barycentric
//! coordinates), so they move with the skin.
//!
//! A vertex s(theta) of the skinned hand (model coordinates) is placed in the demo's world by
//! the demo's hand placement B, then moved by T: x = T(B s). Every term's gradient is first
//! gathered per vertex in world coordinates (an ITF point or the closest point of a triangle
//! spreads its gradient over the triangle's corners by barycentric weight), then pulled back:
//! to T as in the rigid case, and to theta through B, T and the skinning
//! ([`crate::hand::kinematics::articulation_gradient`]). Exact, checked against finite
//! differences in the tests.
//!
//! Target samples inside the hand need the deformed hand's surface: it is rebuilt only when a
//! sample may have crossed it. Distance is 1-Lipschitz and no point of the surface moves further
//! than its fastest vertex, so a sample whose clearance exceeds how far the hand's vertices have
//! travelled since it was last measured is still outside.

use super::{nearest, penetration, LossTerms, PointForce, Term, Weights, NO_HINT};
use crate::distance::SurfaceDistance;
use crate::geometry::pose::RigidPose;
use crate::geometry::{Point3, Vector3};
use crate::hand::{kinematics, HandModel};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// Queries per parallel task: a few hundred microseconds of work, far above rayon's overhead.
const QUERY_CHUNK: usize = 128;

/// A point fixed on the hand's surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    pub triangle: u32,
    pub barycentric: [f64; 3],
}

/// The global pose and the articulation (one angle per dof of the hand's pose space).
#[derive(Clone, Debug, PartialEq)]
pub struct HandPose {
    pub rigid: RigidPose,
    pub articulation: Vec<f64>,
}

pub use crate::geometry::pose::Placement;

pub struct ArticulatedObjective<'a> {
    pub hand: &'a HandModel,
    pub placement: Placement,
    /// ITF points on the hand, and their demo distances d(p, O_s).
    pub itf: &'a [SurfacePoint],
    pub itf_demo: &'a [f64],
    /// Each ITF point's weight in L_ITF ([`super::itf_weights`]; all 1 in the paper's Eq. 2).
    pub itf_weight: &'a [f64],
    /// Hand vertices tested for penetration into the target.
    pub pen_vertices: &'a [u32],
    pub target: &'a SurfaceDistance,
    pub target_samples: &'a [Point3<f64>],
    pub weights: Weights,
    /// Weight of an optional pull towards the demo's articulation, sum (theta - theta_demo)^2.
    /// 0 by default: the paper relies on the rigid-then-deformable split instead.
    pub regulariser: f64,
    /// Weight of W sum |theta - theta_demo|, the L1 pull of the one-step baseline the paper
    /// argues against (section 3.2, Figure 4); 0 in DINA.
    pub regulariser_l1: f64,
    pub demo_articulation: &'a [f64],
}

/// What earlier evaluations learnt (see [`super::Hints`]), for a deforming hand.
pub struct ArticulatedHints {
    itf: Vec<u32>,
    anchor: Vec<u32>,
    anchor_clear: Vec<(Point3<f64>, f64)>,
    target: Vec<u32>,
    /// Per target sample: the hand's travel when it was last found outside, and its clearance.
    target_clear: Vec<(f64, f64)>,
    /// Sum over evaluations of the largest vertex displacement: a bound on how far any point of
    /// the surface has moved since the start.
    travel: f64,
    last: Vec<Point3<f64>>,
    /// The deformed hand's surface, refitted to the vertices when a query needs it.
    surface: Option<SurfaceDistance>,
}

impl ArticulatedHints {
    pub fn new(objective: &ArticulatedObjective) -> Self {
        Self {
            itf: vec![NO_HINT; objective.itf.len()],
            anchor: vec![NO_HINT; objective.pen_vertices.len()],
            anchor_clear: vec![(Point3::origin(), -1.0); objective.pen_vertices.len()],
            target: vec![NO_HINT; objective.target_samples.len()],
            target_clear: vec![(0.0, -1.0); objective.target_samples.len()],
            travel: 0.0,
            last: Vec::new(),
            surface: None,
        }
    }
}

/// Loss terms, the gradient `[d delta (3), d t (3), d theta (dofs)]`, d(x, O_t) for every ITF
/// point, and the hand's vertices in world coordinates.
#[derive(Clone, Debug)]
pub struct ArticulatedEvaluation {
    pub terms: LossTerms,
    pub gradient: Vec<f64>,
    pub itf_distance: Vec<f64>,
    pub vertices: Vec<Point3<f64>>,
}

impl ArticulatedObjective<'_> {
    /// The hand's vertices in world coordinates at `pose`.
    pub fn vertices(&self, pose: &HandPose) -> Vec<Point3<f64>> {
        let frames = kinematics::frames(self.hand, &pose.articulation);
        kinematics::skin(self.hand, &frames).iter().map(|s| pose.rigid.apply(&self.placement.apply(s))).collect()
    }

    /// The ITF points in world coordinates, given the hand's world vertices.
    pub fn itf_points(&self, vertices: &[Point3<f64>]) -> Vec<Point3<f64>> {
        self.itf.iter().map(|p| on_surface(&self.hand.rest, vertices, p)).collect()
    }

    pub fn evaluate(&self, pose: &HandPose, hints: &mut ArticulatedHints) -> ArticulatedEvaluation {
        self.evaluate_with(pose, hints, |_| {})
    }

    /// Every point's pull (L_ITF) and push (L_PEN) on the deformed hand at `pose`, in the order
    /// the loss sums them (see [`super::PointForce`]).
    pub fn forces(&self, pose: &HandPose) -> Vec<PointForce> {
        let mut forces = Vec::new();
        self.evaluate_with(pose, &mut ArticulatedHints::new(self), |f| forces.push(f));
        forces
    }

    /// [`Self::evaluate`], handing each point's share of the gradient (before it is spread over
    /// its triangle's corners) to `sink` as it is added.
    pub fn evaluate_with(
        &self,
        pose: &HandPose,
        hints: &mut ArticulatedHints,
        sink: impl FnMut(PointForce),
    ) -> ArticulatedEvaluation {
        let frames = kinematics::frames(self.hand, &pose.articulation);
        let model = kinematics::skin(self.hand, &frames);
        let world: Vec<Point3<f64>> = model.iter().map(|s| pose.rigid.apply(&self.placement.apply(s))).collect();
        let (terms, gv, itf_distance) = self.on_vertices(&world, &pose.articulation, hints, sink);
        let mut gradient = self.pull_back(pose, &frames, &world, &gv);
        for (g, (t, d)) in gradient[6..].iter_mut().zip(pose.articulation.iter().zip(self.demo_articulation)) {
            // d|u|/du = sign(u), taken as 0 at u = 0 (the demo's angle).
            let sign = if t > d {
                1.0
            } else if t < d {
                -1.0
            } else {
                0.0
            };
            *g += 2.0 * self.regulariser * (t - d) + self.regulariser_l1 * sign;
        }
        ArticulatedEvaluation { terms, gradient, itf_distance, vertices: world }
    }

    /// The loss terms of the hand at its world `vertices` (skinned at `articulation`, which only
    /// the regularisers read), each vertex's gradient, and d(x, O_t) for every ITF point.
    fn on_vertices(
        &self,
        world: &[Point3<f64>],
        articulation: &[f64],
        hints: &mut ArticulatedHints,
        mut sink: impl FnMut(PointForce),
    ) -> (LossTerms, Vec<Vector3<f64>>, Vec<f64>) {
        let triangles = &self.hand.rest.triangles;
        let mut gv = vec![Vector3::zeros(); world.len()];
        let mut terms = LossTerms::default();
        let spread = |gv: &mut [Vector3<f64>], t: u32, b: &[f64; 3], g: Vector3<f64>| {
            for (k, &v) in triangles[t as usize].iter().enumerate() {
                gv[v as usize] += g * b[k];
            }
        };

        // L_ITF: w |d_demo - d(x, O_t)| for ITF points riding on the skin.
        let mut itf_distance = Vec::with_capacity(self.itf.len());
        if self.weights.itf != 0.0 {
            // The queries side by side (each exact, so the same answers on any thread count),
            // the sums below in the points' order, so the loss is the same bit for bit.
            let points: Vec<Point3<f64>> = self.itf.iter().map(|p| on_surface(&self.hand.rest, world, p)).collect();
            let found: Vec<_> = points
                .par_iter()
                .zip(hints.itf.par_iter_mut())
                .with_min_len(QUERY_CHUNK)
                .map(|(x, hint)| nearest(self.target, x, hint))
                .collect();
            for (k, p) in self.itf.iter().enumerate() {
                let (x, c) = (points[k], found[k]);
                let residual = c.distance - self.itf_demo[k];
                let w = self.itf_weight[k];
                terms.itf += w * residual.abs();
                itf_distance.push(c.distance);
                if c.distance > 0.0 && residual != 0.0 {
                    let g = (x - c.point) * (self.weights.itf * w * residual.signum() / c.distance);
                    spread(&mut gv, p.triangle, &p.barycentric, g);
                    sink(PointForce { term: Term::Itf, at: x, gradient: g });
                }
            }
        }

        if self.weights.pen != 0.0 {
            // Hand vertices inside the target: depth (x_t - x) . n_t, gradient -n_t.
            let bounds = *self.target.bounds();
            let inside: Vec<_> = self
                .pen_vertices
                .par_iter()
                .zip(hints.anchor.par_iter_mut().zip(hints.anchor_clear.par_iter_mut()))
                .with_min_len(QUERY_CHUNK)
                .map(|(&v, (hint, clear))| penetration(self.target, &bounds, &world[v as usize], hint, clear))
                .collect();
            for (&v, s) in self.pen_vertices.iter().zip(&inside) {
                let Some(s) = s else { continue };
                let x = world[v as usize];
                terms.pen_anchor += (s.closest.point - x).dot(&s.normal).max(0.0);
                gv[v as usize] -= s.normal * self.weights.pen;
                sink(PointForce { term: Term::PenAnchor, at: x, gradient: -s.normal * self.weights.pen });
            }
            // Target samples inside the deformed hand: depth (x_a - x_j) . n_a; moving the
            // surface point x_a changes it by n_a . dx_a.
            if !hints.last.is_empty() {
                hints.travel += world.iter().zip(&hints.last).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
            }
            let bounds = crate::geometry::bounding_box(world).unwrap_or((Point3::origin(), Point3::origin()));
            let mut fresh = false;
            let w = self.weights.pen * self.weights.lambda;
            for (k, x) in self.target_samples.iter().enumerate() {
                let (at, clearance) = hints.target_clear[k];
                if !(0..3).all(|a| x[a] >= bounds.0[a] && x[a] <= bounds.1[a]) || hints.travel - at < clearance {
                    continue;
                }
                if !fresh {
                    match &mut hints.surface {
                        Some(s) => s.set_vertices(world),
                        None => {
                            hints.surface = Some(SurfaceDistance::new(&Mesh::new(world.to_vec(), triangles.clone())))
                        }
                    }
                    fresh = true;
                }
                let Some(surface) = hints.surface.as_ref() else { continue };
                let s = surface.signed(x, nearest(surface, x, &mut hints.target[k]));
                if s.inside {
                    hints.target_clear[k] = (hints.travel, -1.0);
                    terms.pen_target += self.weights.lambda * (s.closest.point - x).dot(&s.normal).max(0.0);
                    spread(&mut gv, s.closest.triangle, &s.closest.barycentric, s.normal * w);
                    sink(PointForce { term: Term::PenTarget, at: s.closest.point, gradient: s.normal * w });
                } else {
                    hints.target_clear[k] = (hints.travel, s.closest.distance);
                }
            }
        }
        terms.pen = terms.pen_anchor + terms.pen_target;
        let (mut regulariser, mut l1) = (0.0, 0.0);
        for (t, d) in articulation.iter().zip(self.demo_articulation) {
            regulariser += (t - d).powi(2);
            l1 += (t - d).abs();
        }
        terms.total = self.weights.itf * terms.itf
            + self.weights.pen * terms.pen
            + self.regulariser * regulariser
            + self.regulariser_l1 * l1;
        hints.last = world.to_vec();
        (terms, gv, itf_distance)
    }
}

impl ArticulatedObjective<'_> {
    /// The gradient of a function of the hand's world vertices (`gv`, one vector per vertex at
    /// `pose`, whose kinematic `frames` and `world` vertices are given) with respect to the pose:
    /// the rotation step, the translation step (3 + 3, as [`RigidPose::retract`] takes them), then
    /// one number per dof. To T (x = R (y - c) + t), then to theta through R, B and the skinning.
    pub fn pull_back(
        &self,
        pose: &HandPose,
        frames: &kinematics::Frames,
        world: &[Point3<f64>],
        gv: &[Vector3<f64>],
    ) -> Vec<f64> {
        let rigid = rigid_gradient(&pose.rigid, world, gv);
        let to_model = (pose.rigid.rotation.to_rotation_matrix().matrix() * self.placement.rotation).transpose();
        let model_gradient: Vec<Vector3<f64>> = gv.iter().map(|g| to_model * g).collect();
        let dtheta = kinematics::articulation_gradient(self.hand, frames, &model_gradient);
        let mut gradient = rigid.to_vec();
        gradient.extend(dtheta);
        gradient
    }

    /// The kinematic frames and the world vertices at `pose`.
    pub fn posed(&self, pose: &HandPose) -> (kinematics::Frames, Vec<Point3<f64>>) {
        let frames = kinematics::frames(self.hand, &pose.articulation);
        let world =
            kinematics::skin(self.hand, &frames).iter().map(|s| pose.rigid.apply(&self.placement.apply(s))).collect();
        (frames, world)
    }
}

/// The gradient of a function of world vertices (`gv` at `world`) with respect to the rigid
/// pose's rotation step and translation step (x = R (y - c) + t moves by dt + delta x (x - t)).
pub fn rigid_gradient(rigid: &RigidPose, world: &[Point3<f64>], gv: &[Vector3<f64>]) -> [f64; 6] {
    let (mut grad_delta, mut grad_t) = (Vector3::zeros(), Vector3::zeros());
    for (x, g) in world.iter().zip(gv) {
        grad_t += g;
        grad_delta += (x.coords - rigid.translation).cross(g);
    }
    [grad_delta.x, grad_delta.y, grad_delta.z, grad_t.x, grad_t.y, grad_t.z]
}

/// The point at barycentric coordinates `p` of a triangle of `mesh`'s topology over `vertices`.
pub fn on_surface(mesh: &Mesh, vertices: &[Point3<f64>], p: &SurfacePoint) -> Point3<f64> {
    let [a, b, c] = mesh.triangles[p.triangle as usize].map(|i| vertices[i as usize].coords);
    Point3::from(a * p.barycentric[0] + b * p.barycentric[1] + c * p.barycentric[2])
}
