//! Scoring one analogy against its demo with the paper's metrics (section 4.1): contact
//! precision / recall / F1 (the demo's contact vertices are the truth: same anchor, same vertex
//! indices), the penetration volume V and |dV| against the demo's own, and the IBS difference.

use crate::analogy::{AnalogySetup, HandSetup};
use crate::distance::SurfaceDistance;
use crate::geometry::pose::RigidPose;
use crate::geometry::{Point3, Vector3};
use crate::interface::{compute_ibs, Interaction};
use crate::mesh::Mesh;
use crate::metrics::{
    contact_score, contact_vertices, ibs_descriptor, ibs_difference, ContactScore, CONTACT_THRESHOLD, IBS_CLIP,
    PENETRATION_VOXEL,
};
use crate::objective::articulated::{on_surface, HandPose, SurfacePoint};

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scores {
    /// Contact precision, recall and F1 at 2 mm; `None` where undefined (no predicted contact
    /// for precision; no contact in the demo for recall and F1).
    pub precision: Option<f64>,
    pub recall: Option<f64>,
    pub f1: Option<f64>,
    /// Penetration volume, cm^3, and its difference from the demo's.
    pub penetration_cm3: f64,
    pub dv_cm3: f64,
    /// Chi-squared distance of the IBS descriptors (0: the same interaction); `None` when not
    /// computed (`--score fast`) or when no IBS could be built.
    pub ibs_difference: Option<f64>,
}

/// How much of the scoring to do: nothing, the contact and penetration scores (a few ms), or
/// those and the IBS difference (an IBS of the result: tens of ms).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScoreLevel {
    None,
    Fast,
    #[default]
    All,
}

impl std::str::FromStr for ScoreLevel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Self::None),
            "fast" => Ok(Self::Fast),
            "all" => Ok(Self::All),
            _ => Err(format!("'{s}': the score levels are none, fast and all")),
        }
    }
}

/// What the scores compare against, computed once per demo.
pub struct DemoReference {
    contact: Vec<bool>,
    /// The demo's own penetration volume V (cm^3): the anchor and source overlapping.
    pub penetration_cm3: f64,
    descriptor: [Vec<f64>; 2],
}

impl DemoReference {
    /// `anchor` (its surface, already prepared) and `source` as in the demo; `demo` their
    /// interaction; `up` the anchor's up axis in the demo's world.
    pub fn new(anchor: &SurfaceDistance, source: &Mesh, demo: &Interaction, up: &Vector3<f64>) -> Self {
        let s = SurfaceDistance::new(source);
        Self {
            contact: contact_vertices(&anchor.mesh().vertices, &s, CONTACT_THRESHOLD),
            penetration_cm3: crate::metrics::penetration_volume(&s, anchor, PENETRATION_VOXEL) * 1e6,
            descriptor: ibs_descriptor(&demo.ibs, &demo.anchor_samples.points, up, IBS_CLIP),
        }
    }
}

/// Scores a result: the anchor's vertices where the analogy put them (same indices as the
/// demo's), its surface samples there (for the IBS, when `with_ibs`), the target, its samples,
/// and the anchor's up axis in the result.
pub fn score(
    reference: &DemoReference,
    anchor: &Mesh,
    anchor_samples: &[Point3<f64>],
    target: &SurfaceDistance,
    target_samples: &[Point3<f64>],
    up: &Vector3<f64>,
    with_ibs: bool,
) -> Scores {
    // The IBS (a sequential Delaunay) beside the contact and penetration queries.
    let ((contact, penetration_cm3), ibs_difference) = rayon::join(
        || {
            let contact: ContactScore =
                contact_score(&contact_vertices(&anchor.vertices, target, CONTACT_THRESHOLD), &reference.contact);
            let v = crate::metrics::penetration_volume(target, &SurfaceDistance::new(anchor), PENETRATION_VOXEL);
            (contact, v * 1e6)
        },
        || {
            with_ibs
                .then(|| compute_ibs(anchor_samples, target_samples).ok())
                .flatten()
                .map(|ibs| ibs_difference(&reference.descriptor, &ibs_descriptor(&ibs, anchor_samples, up, IBS_CLIP)))
        },
    );
    Scores {
        precision: contact.precision,
        recall: contact.recall,
        f1: contact.f1,
        penetration_cm3,
        dv_cm3: (penetration_cm3 - reference.penetration_cm3).abs(),
        ibs_difference,
    }
}

/// Random stream of the target samples the scores' IBS uses.
const SCORE_STREAM: u64 = 7;

/// Scores the results of one analogy: the demo's reference and the target (sampled as densely
/// as the demo, for the IBS), prepared once.
pub struct Scorer<'a> {
    setup: &'a AnalogySetup,
    pub reference: DemoReference,
    target_samples: Vec<Point3<f64>>,
    up: Vector3<f64>,
    with_ibs: bool,
}

impl<'a> Scorer<'a> {
    /// `up` is the anchor's up axis in the demo; `with_ibs` adds the IBS difference.
    pub fn new(setup: &'a AnalogySetup, up: &Vector3<f64>, seed: u64, with_ibs: bool) -> Self {
        let n = setup.demo.anchor_samples.points.len().max(1);
        Self {
            setup,
            reference: DemoReference::new(&setup.anchor_surface, &setup.source, &setup.demo, up),
            target_samples: if with_ibs {
                crate::sampling::sample_surface(&setup.target, n, &mut crate::sampling::rng(seed, SCORE_STREAM)).points
            } else {
                Vec::new()
            },
            up: *up,
            with_ibs,
        }
    }

    fn score(&self, anchor: &Mesh, samples: &[Point3<f64>], up: &Vector3<f64>) -> Scores {
        let target = &self.setup.target_surface;
        score(&self.reference, anchor, samples, target, &self.target_samples, up, self.with_ibs)
    }

    /// The anchor moved rigidly by `pose` (RINA's result).
    pub fn rigid(&self, pose: &RigidPose) -> Scores {
        let anchor = self.setup.anchor.transformed(&pose.matrix());
        let samples: Vec<_> = if self.with_ibs {
            self.setup.demo.anchor_samples.points.iter().map(|p| pose.apply(p)).collect()
        } else {
            Vec::new()
        };
        self.score(&anchor, &samples, &(pose.rotation * self.up))
    }

    /// The hand deformed and placed by `pose` (DINA's result), its samples riding on the skin.
    pub fn deformed(&self, hand: &HandSetup, pose: &HandPose) -> Scores {
        let vertices = self.setup.articulated_objective(hand, 0.0).vertices(pose);
        let s = &self.setup.demo.anchor_samples;
        let n = if self.with_ibs { s.points.len() } else { 0 };
        let samples: Vec<_> = (0..n)
            .map(|i| {
                let p = SurfacePoint { triangle: s.triangle[i], barycentric: s.barycentric[i] };
                on_surface(&hand.model.rest, &vertices, &p)
            })
            .collect();
        let mesh = Mesh::new(vertices, hand.model.rest.triangles.clone());
        self.score(&mesh, &samples, &(pose.rigid.rotation * self.up))
    }
}
