//! An analogy problem: the demo interaction (anchor, source) described by its ITF, and a target
//! object, prepared for the objective of [`crate::objective`]. Everything is in world
//! coordinates: the anchor and source as placed in the demo, the target as the user gave it.

use crate::distance::SurfaceDistance;
use crate::geometry::order::{evenly_strided, evenly_strided_indices, spatially_ordered, z_order};
use crate::geometry::pose::{CentroidFrame, Placement};
use crate::geometry::Point3;
use crate::hand::HandModel;
use crate::interface::Interaction;
use crate::mesh::Mesh;
use crate::objective::articulated::{ArticulatedObjective, SurfacePoint};
use crate::objective::{itf_weights, ObjectiveConfig, RigidObjective, Weights};
use crate::sampling::{self, sample_surface};
use std::sync::Arc;

pub struct AnalogySetup {
    pub anchor: Mesh,
    pub source: Mesh,
    pub target: Mesh,
    /// The demo's IBS and ITF (section 3.1), shared by every analogy of the same demo.
    pub demo: Arc<Interaction>,
    pub anchor_surface: SurfaceDistance,
    pub target_surface: SurfaceDistance,
    pub anchor_points: Vec<Point3<f64>>,
    pub target_samples: Vec<Point3<f64>>,
    pub frame: CentroidFrame,
    pub objective: ObjectiveConfig,
    /// The points RINA's L_ITF sums over: the ITF, or an even stride of
    /// `objective.max_itf_points` when it is larger (or a variant's other selection).
    rina_points: PointSet,
    /// The points DINA's L_ITF sums over (`objective.dina_max_itf_points`).
    dina_points: PointSet,
    /// Their weights in DINA's L_ITF (`objective.dina_itf_falloff`).
    dina_weight: Vec<f64>,
}

/// The points an L_ITF sums over: where they are in the demo, their demo distance to the source,
/// and the anchor sample each is (None for points off the surface, BPS).
#[derive(Clone)]
struct PointSet {
    points: Vec<Point3<f64>>,
    demo: Vec<f64>,
    samples: Vec<Option<usize>>,
}

impl PointSet {
    /// An even stride of at most `n` ITF points, in z-order (neighbours in space close in
    /// memory).
    fn strided_itf(demo: &Interaction, n: usize) -> Self {
        let strided = evenly_strided_indices(demo.itf.len(), n);
        let points: Vec<Point3<f64>> = strided.iter().map(|&i| demo.itf.points[i]).collect();
        let used: Vec<usize> = z_order(&points).into_iter().map(|k| strided[k]).collect();
        Self {
            points: used.iter().map(|&i| demo.itf.points[i]).collect(),
            demo: used.iter().map(|&i| demo.itf.distance[i]).collect(),
            samples: used.iter().map(|&i| Some(demo.itf.indices[i] as usize)).collect(),
        }
    }
}

/// Which anchor points carry the distance features (the paper's Table 2): the ITF (ours), all
/// anchor samples, the anchor samples within 2 mm of the source (Contact), or a basis point set
/// around the anchor (BPS, Prokudin et al. 2019: fixed random points in the ball around the
/// anchor's bounding box, moving rigidly with it). Each is an even stride down to
/// `objective.max_itf_points` points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PointSelection {
    Itf,
    Anchor,
    Contact,
    Bps,
}

/// Cells along the longest side of the anchor's clearance grid (see
/// [`SurfaceDistance::with_clearance_grid`]).
const ANCHOR_GRID_CELLS: usize = 32;

/// Area-weighted centroid of a surface (independent of how densely it is meshed).
pub fn surface_centroid(mesh: &Mesh) -> Point3<f64> {
    let mut sum = nalgebra::Vector3::zeros();
    let mut area = 0.0;
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t);
        let w = mesh.triangle_area(t);
        sum += (a.coords + b.coords + c.coords) * (w / 3.0);
        area += w;
    }
    if area > 0.0 {
        Point3::from(sum / area)
    } else {
        crate::geometry::bounding_box(&mesh.vertices)
            .map(|(l, h)| nalgebra::center(&l, &h))
            .unwrap_or_else(Point3::origin)
    }
}

impl AnalogySetup {
    /// Prepares the demo (`anchor`, `source`, described by `demo`, their interaction) against
    /// `target`; `seed` draws the target's samples for L_PEN. `None` when `stop` said so while
    /// the surfaces were built (seconds for a scan of millions of triangles).
    pub fn new(
        anchor: Mesh,
        source: Mesh,
        target: Mesh,
        demo: Arc<Interaction>,
        seed: u64,
        objective: &ObjectiveConfig,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Option<Self> {
        let target_samples = spatially_ordered(
            &sample_surface(&target, objective.pen_target_samples, &mut sampling::rng(seed, sampling::stream::TARGET))
                .points,
        );
        let frame = CentroidFrame { source: surface_centroid(&source), target: surface_centroid(&target) };
        let rina_points = PointSet::strided_itf(&demo, objective.max_itf_points);
        let dina_points = PointSet::strided_itf(&demo, objective.dina_max_itf_points);
        let dina_weight = itf_weights(&dina_points.demo, objective.dina_itf_falloff);
        let anchor_points = spatially_ordered(&evenly_strided(&anchor.vertices, objective.pen_anchor_points));
        // The two surfaces side by side (each about 10 ms on a 16k-triangle scan, the anchor's
        // grid 15 more): a rigid run's preparation is on its critical path.
        let (anchor_surface, target_surface) = rayon::join(
            // The anchor is the same for every target of a demo: its clearance grid pays off.
            || SurfaceDistance::new(&anchor).with_clearance_grid(ANCHOR_GRID_CELLS),
            || SurfaceDistance::new_until(&target, stop),
        );
        let target_surface = target_surface?;
        Some(Self {
            rina_points,
            dina_points,
            dina_weight,
            anchor_surface,
            target_surface,
            anchor_points,
            target_samples,
            frame,
            objective: objective.clone(),
            demo,
            anchor,
            source,
            target,
        })
    }

    /// The ITF points L_ITF uses, as placed in the demo, and their demo distances to the source.
    pub fn itf_points(&self) -> (&[Point3<f64>], &[f64]) {
        (&self.rina_points.points, &self.rina_points.demo)
    }

    /// The ITF points DINA's L_ITF uses, as placed in the demo, and their demo distances.
    pub fn dina_itf_points(&self) -> (&[Point3<f64>], &[f64]) {
        (&self.dina_points.points, &self.dina_points.demo)
    }

    pub fn objective(&self) -> RigidObjective<'_> {
        RigidObjective {
            itf_points: &self.rina_points.points,
            itf_demo: &self.rina_points.demo,
            itf_weight: None,
            anchor_points: &self.anchor_points,
            anchor: &self.anchor_surface,
            target: &self.target_surface,
            target_samples: &self.target_samples,
            weights: self.objective.weights,
        }
    }
}

/// The hand of a deformable analogy: the model, its demo placement and articulation, and the
/// ITF points attached to its surface (the triangles and barycentric coordinates of the demo's
/// anchor samples, which were drawn on this hand's mesh in the demo pose).
pub struct HandSetup {
    pub model: HandModel,
    pub placement: Placement,
    pub demo_articulation: Vec<f64>,
    pub itf: Vec<SurfacePoint>,
    pub pen_vertices: Vec<u32>,
}

impl AnalogySetup {
    /// Replaces the ITF points of L_ITF by another selection (for the evaluation's variants).
    /// Points keep their demo distance to the source. BPS points are not on the anchor's
    /// surface: a hand's deformation does not move them ([`Self::hand`] leaves them out).
    pub fn select_points(&mut self, selection: PointSelection, seed: u64) {
        if selection == PointSelection::Itf {
            return;
        }
        let source = SurfaceDistance::new(&self.source);
        let samples = &self.demo.anchor_samples.points;
        let n = self.objective.max_itf_points;
        let (points, owners): (Vec<Point3<f64>>, Vec<Option<usize>>) = match selection {
            PointSelection::Itf => return,
            PointSelection::Anchor => {
                evenly_strided_indices(samples.len(), n).into_iter().map(|i| (samples[i], Some(i))).unzip()
            }
            PointSelection::Contact => {
                let near: Vec<usize> = (0..samples.len())
                    .filter(|&i| source.closest(&samples[i]).distance <= crate::metrics::CONTACT_THRESHOLD)
                    .collect();
                evenly_strided_indices(near.len(), n).into_iter().map(|k| (samples[near[k]], Some(near[k]))).unzip()
            }
            PointSelection::Bps => {
                let (lo, hi) = self.anchor.bounds().unwrap_or_default();
                let centre = nalgebra::center(&lo, &hi);
                let radius = 0.5 * (hi - lo).norm() * 1.2;
                let mut rng = sampling::rng(seed, sampling::stream::BPS);
                (0..n.min(samples.len()))
                    .map(|_| {
                        // Uniform in the ball: a direction and the cube root of a uniform radius.
                        let d = nalgebra::Vector3::from_fn(|_, _| crate::geometry::pose::standard_normal(&mut rng));
                        let r: f64 = rand::Rng::random(&mut rng);
                        (centre + d.normalize() * radius * r.cbrt(), None)
                    })
                    .unzip()
            }
        };
        let demo = points.iter().map(|p| source.closest(p).distance).collect();
        self.rina_points = PointSet { points, demo, samples: owners };
        // The variants compare point sets: DINA uses the same one.
        self.dina_points = self.rina_points.clone();
        self.dina_weight = itf_weights(&self.dina_points.demo, self.objective.dina_itf_falloff);
    }

    /// Attaches the hand whose demo-pose mesh is `self.anchor`.
    pub fn hand(&self, hand: crate::demo::DemoHand) -> HandSetup {
        let crate::demo::DemoHand { model, placement, articulation: demo_articulation } = hand;
        let samples = &self.demo.anchor_samples;
        let itf = self
            .dina_points
            .samples
            .iter()
            .zip(&self.dina_points.points)
            .map(|(owner, p)| match owner {
                Some(s) => SurfacePoint { triangle: samples.triangle[*s], barycentric: samples.barycentric[*s] },
                // An off-surface point (BPS) can only follow the deformation through the nearest
                // surface point; the evaluation keeps BPS rigid instead.
                None => {
                    let c = self.anchor_surface.closest(p);
                    SurfacePoint { triangle: c.triangle, barycentric: c.barycentric }
                }
            })
            .collect();
        let pen_vertices = evenly_strided_indices(model.rest.vertices.len(), self.objective.pen_anchor_points)
            .into_iter()
            .map(|v| v as u32)
            .collect();
        HandSetup { model, placement, demo_articulation, itf, pen_vertices }
    }

    /// RINA's ITF point count over DINA's: what turns a sum over DINA's points into one over as
    /// many points as RINA's.
    pub fn dina_point_ratio(&self) -> f64 {
        if self.dina_points.points.is_empty() {
            1.0
        } else {
            self.rina_points.points.len() as f64 / self.dina_points.points.len() as f64
        }
    }

    /// DINA's L_ITF weight relative to RINA's: [`Self::dina_point_ratio`], so that a denser DINA
    /// sample keeps RINA's balance of L_ITF against L_PEN (1 with
    /// `objective.dina_itf_rescale = false`).
    pub fn dina_itf_scale(&self) -> f64 {
        if self.objective.dina_itf_rescale {
            self.dina_point_ratio()
        } else {
            1.0
        }
    }

    /// The DINA objective: L_ITF + L_PEN on the deformable hand.
    pub fn articulated_objective<'a>(&'a self, hand: &'a HandSetup, regulariser: f64) -> ArticulatedObjective<'a> {
        ArticulatedObjective {
            hand: &hand.model,
            placement: hand.placement,
            itf: &hand.itf,
            itf_demo: &self.dina_points.demo,
            itf_weight: &self.dina_weight,
            pen_vertices: &hand.pen_vertices,
            target: &self.target_surface,
            target_samples: &self.target_samples,
            weights: Weights {
                itf: self.objective.weights.itf * self.dina_itf_scale(),
                pen: self.objective.weights.pen * self.objective.dina_pen_scale,
                ..self.objective.weights
            },
            regulariser,
            regulariser_l1: 0.0,
            demo_articulation: &hand.demo_articulation,
        }
    }
}
