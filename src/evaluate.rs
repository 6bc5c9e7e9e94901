//! Scoring one analogy against its demo with the paper's metrics (section 4.1): contact
//! precision / recall / F1 (the demo's contact vertices are the truth: same anchor, same vertex
//! indices), the penetration volume V and |dV| against the demo's own, and the IBS difference.

use crate::analogy::{AnalogySetup, HandSetup};
use crate::distance::SurfaceDistance;
use crate::geometry::pose::RigidPose;
use crate::geometry::{Matrix4, Point3, Vector3};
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
    /// Chi-squared distance of our two-histogram IBS descriptors (0: the same interaction);
    /// `None` when not computed (`--score fast`) or when no IBS could be built.
    pub ibs_difference: Option<f64>,
    /// The IBS difference as in Zhao et al. 2014 ([15], `metrics::zhao`: PFH, direction and
    /// distance histograms of the importance-sampled IBS, and its Betti numbers); `None` as
    /// above. Records written before it existed read as `None`.
    #[serde(default)]
    pub ibs_zhao: Option<f64>,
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
    /// The demo's IBS described as Zhao et al. do (when the IBS scores are wanted).
    zhao: Option<crate::metrics::zhao::Descriptor>,
}

/// Whether Zhao et al.'s IBS difference is 1 when the Betti numbers b1 or b2 differ (the
/// reference code's `useTopo`). Off: the Betti numbers of an IBS of sampled surfaces count its
/// fragments and pinholes, and differ on near-identical interactions (the built-in demo's IBS has
/// b = (1, 0, 0), its DINA result's (1, 2, 0), at contact F1 0.89 and a geometric difference of
/// 0.04), so the rule would score such a result as far as an unrelated one.
pub const ZHAO_TOPOLOGY: bool = false;

/// Points moved back by the inverse of `moved`.
fn moved_back(moved: &RigidPose, points: &[Point3<f64>]) -> Vec<Point3<f64>> {
    points.iter().map(|p| moved.inverse_apply(p)).collect()
}

fn zhao_descriptor(
    ibs: &crate::interface::Ibs,
    anchor: &[Point3<f64>],
    other: &[Point3<f64>],
    up: &Vector3<f64>,
    seed: u64,
) -> crate::metrics::zhao::Descriptor {
    crate::metrics::zhao::descriptor(
        ibs,
        anchor,
        other,
        up,
        &mut crate::sampling::rng(seed, crate::sampling::stream::ZHAO),
    )
}

impl DemoReference {
    /// `anchor` (its surface, already prepared) and `source` as in the demo; `demo` their
    /// interaction; `up` the anchor's up axis in the demo's world; `zhao_seed` (when the IBS
    /// scores are wanted) draws the points of Zhao et al.'s descriptor.
    pub fn new(
        anchor: &SurfaceDistance,
        source: &Mesh,
        demo: &Interaction,
        up: &Vector3<f64>,
        zhao_seed: Option<u64>,
    ) -> Self {
        let s = SurfaceDistance::new(source);
        Self {
            contact: contact_vertices(&anchor.mesh().vertices, &s, CONTACT_THRESHOLD),
            penetration_cm3: interpenetration_cm3(anchor, &s),
            descriptor: ibs_descriptor(&demo.ibs, &demo.anchor_samples.points, up, IBS_CLIP),
            zhao: zhao_seed.map(|seed| {
                zhao_descriptor(&demo.ibs, &demo.anchor_samples.points, &demo.source_samples.points, up, seed)
            }),
        }
    }
}

/// How much of the demo's source is inside its anchor, cm^3 (the penetration measure).
pub fn interpenetration_cm3(anchor: &SurfaceDistance, source: &SurfaceDistance) -> f64 {
    crate::metrics::penetration_volume(source, anchor, PENETRATION_VOXEL) * 1e6
}

/// The warning for a demo (`what` names it: its file, or its two meshes) whose anchor and
/// source interpenetrate by `cm3` ([`interpenetration_cm3`]); `None` when they do not.
pub fn interpenetration_warning(what: &str, cm3: f64) -> Option<String> {
    (cm3 > 0.0).then(|| format!(
        "{what}: the demo's anchor and source interpenetrate ({cm3:.2} cm^3 of the source is inside the anchor): the ITF distances there are 0 and mean little, and an analogy that reproduces them penetrates too; fix the demo's placement"
    ))
}

/// Scores a result: the anchor's vertices where the analogy put them (same indices as the
/// demo's), its surface samples there (for the IBS, when `with_ibs`), the target, its samples,
/// the anchor's up axis in the demo, and `moved`, the rigid map that took the demo's anchor to
/// the result: the result's IBS is built with everything moved back by its inverse, where the
/// demo's anchor was, as the demo's own IBS is, so that its bounding shell, and with it its far
/// faces and the points drawn on it, depend on the interaction, not on where it is;
/// `zhao_seed` as the reference's.
#[allow(clippy::too_many_arguments)]
pub fn score(
    reference: &DemoReference,
    anchor: &Mesh,
    anchor_samples: &[Point3<f64>],
    target: &SurfaceDistance,
    target_samples: &[Point3<f64>],
    up: &Vector3<f64>,
    moved: &RigidPose,
    with_ibs: bool,
    zhao_seed: u64,
) -> Scores {
    // The IBS (a sequential Delaunay) beside the contact and penetration queries.
    let ((contact, penetration_cm3), (ibs_difference, ibs_zhao)) = rayon::join(
        || {
            let contact: ContactScore =
                contact_score(&contact_vertices(&anchor.vertices, target, CONTACT_THRESHOLD), &reference.contact);
            let v = crate::metrics::penetration_volume(target, &SurfaceDistance::new(anchor), PENETRATION_VOXEL);
            (contact, v * 1e6)
        },
        || {
            if !with_ibs {
                return (None, None);
            }
            let (a, o) = (moved_back(moved, anchor_samples), moved_back(moved, target_samples));
            let Ok(ibs) = compute_ibs(&a, &o) else { return (None, None) };
            let ours = ibs_difference(&reference.descriptor, &ibs_descriptor(&ibs, &a, up, IBS_CLIP));
            let zhao = reference.zhao.as_ref().map(|demo| {
                let result = zhao_descriptor(&ibs, &a, &o, up, zhao_seed);
                crate::metrics::zhao::difference(demo, &result, ZHAO_TOPOLOGY)
            });
            (Some(ours), zhao)
        },
    );
    Scores {
        precision: contact.precision,
        recall: contact.recall,
        f1: contact.f1,
        penetration_cm3,
        dv_cm3: (penetration_cm3 - reference.penetration_cm3).abs(),
        ibs_difference,
        ibs_zhao,
    }
}

/// Scores the results of one analogy: the demo's reference and the target (sampled as densely
/// as the demo, for the IBS), prepared once.
pub struct Scorer<'a> {
    setup: &'a AnalogySetup,
    pub reference: DemoReference,
    target_samples: Vec<Point3<f64>>,
    up: Vector3<f64>,
    with_ibs: bool,
    seed: u64,
}

impl<'a> Scorer<'a> {
    /// `placement` is the anchor's world placement in the demo (its +z the up axis); `with_ibs`
    /// adds the IBS differences.
    pub fn new(setup: &'a AnalogySetup, placement: &Matrix4<f64>, seed: u64, with_ibs: bool) -> Self {
        let n = setup.demo.anchor_samples.points.len().max(1);
        let up = placement.fixed_view::<3, 3>(0, 0) * Vector3::z();
        Self {
            setup,
            reference: DemoReference::new(
                &setup.anchor_surface,
                &setup.source,
                &setup.demo,
                &up,
                with_ibs.then_some(seed),
            ),
            target_samples: if with_ibs {
                crate::sampling::sample_surface(
                    &setup.target,
                    n,
                    &mut crate::sampling::rng(seed, crate::sampling::stream::SCORE),
                )
                .points
            } else {
                Vec::new()
            },
            up,
            with_ibs,
            seed,
        }
    }

    /// `moved` is the rigid map that took the demo's anchor to this result.
    fn score(&self, anchor: &Mesh, samples: &[Point3<f64>], moved: &RigidPose) -> Scores {
        let target = &self.setup.target_surface;
        score(&self.reference, anchor, samples, target, &self.target_samples, &self.up, moved, self.with_ibs, self.seed)
    }

    /// The anchor moved rigidly by `pose` (RINA's result).
    pub fn rigid(&self, pose: &RigidPose) -> Scores {
        let anchor = self.setup.anchor.transformed(&pose.matrix());
        let samples: Vec<_> = if self.with_ibs {
            self.setup.demo.anchor_samples.points.iter().map(|p| pose.apply(p)).collect()
        } else {
            Vec::new()
        };
        self.score(&anchor, &samples, pose)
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
        self.score(&mesh, &samples, &pose.rigid)
    }
}
