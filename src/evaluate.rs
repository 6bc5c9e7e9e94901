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
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
    /// Penetration volume, cm^3, and its difference from the demo's.
    pub penetration_cm3: f64,
    pub dv_cm3: f64,
    /// Chi-squared distance of the IBS descriptors (0: the same interaction).
    pub ibs_difference: f64,
}

/// What the scores compare against, computed once per demo.
pub struct DemoReference {
    contact: Vec<bool>,
    penetration_cm3: f64,
    descriptor: [Vec<f64>; 2],
}

impl DemoReference {
    /// `anchor` and `source` as in the demo; `demo` their interaction; `up` the anchor's up axis
    /// in the demo's world.
    pub fn new(anchor: &Mesh, source: &Mesh, demo: &Interaction, up: &Vector3<f64>) -> Self {
        let (a, s) = (SurfaceDistance::new(anchor), SurfaceDistance::new(source));
        Self {
            contact: contact_vertices(&anchor.vertices, &s, CONTACT_THRESHOLD),
            penetration_cm3: crate::metrics::penetration_volume(&s, &a, PENETRATION_VOXEL) * 1e6,
            descriptor: ibs_descriptor(&demo.ibs, &demo.anchor_samples.points, up, IBS_CLIP),
        }
    }
}

/// Scores a result: the anchor's vertices where the analogy put them (same indices as the
/// demo's), its surface samples there (for the IBS), the target, its samples, and the anchor's
/// up axis in the result.
pub fn score(
    reference: &DemoReference,
    anchor: &Mesh,
    anchor_samples: &[Point3<f64>],
    target: &SurfaceDistance,
    target_samples: &[Point3<f64>],
    up: &Vector3<f64>,
) -> Scores {
    let contact: ContactScore =
        contact_score(&contact_vertices(&anchor.vertices, target, CONTACT_THRESHOLD), &reference.contact);
    let penetration_cm3 =
        crate::metrics::penetration_volume(target, &SurfaceDistance::new(anchor), PENETRATION_VOXEL) * 1e6;
    let ibs_difference = match compute_ibs(anchor_samples, target_samples) {
        Ok(ibs) => ibs_difference(&reference.descriptor, &ibs_descriptor(&ibs, anchor_samples, up, IBS_CLIP)),
        Err(_) => f64::NAN,
    };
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
    reference: DemoReference,
    target: SurfaceDistance,
    target_samples: Vec<Point3<f64>>,
    up: Vector3<f64>,
}

impl<'a> Scorer<'a> {
    /// `up` is the anchor's up axis in the demo.
    pub fn new(setup: &'a AnalogySetup, up: &Vector3<f64>, seed: u64) -> Self {
        let n = setup.demo.anchor_samples.points.len().max(1);
        Self {
            setup,
            reference: DemoReference::new(&setup.anchor, &setup.source, &setup.demo, up),
            target: SurfaceDistance::new(&setup.target),
            target_samples: crate::sampling::sample_surface(
                &setup.target,
                n,
                &mut crate::sampling::rng(seed, SCORE_STREAM),
            )
            .points,
            up: *up,
        }
    }

    /// The anchor moved rigidly by `pose` (RINA's result).
    pub fn rigid(&self, pose: &RigidPose) -> Scores {
        let anchor = self.setup.anchor.transformed(&pose.matrix());
        let samples: Vec<_> = self.setup.demo.anchor_samples.points.iter().map(|p| pose.apply(p)).collect();
        score(&self.reference, &anchor, &samples, &self.target, &self.target_samples, &(pose.rotation * self.up))
    }

    /// The hand deformed and placed by `pose` (DINA's result), its samples riding on the skin.
    pub fn deformed(&self, hand: &HandSetup, pose: &HandPose) -> Scores {
        let vertices = self.setup.articulated_objective(hand, 0.0).vertices(pose);
        let s = &self.setup.demo.anchor_samples;
        let samples: Vec<_> = (0..s.points.len())
            .map(|i| {
                let p = SurfacePoint { triangle: s.triangle[i], barycentric: s.barycentric[i] };
                on_surface(&hand.model.rest, &vertices, &p)
            })
            .collect();
        let mesh = Mesh::new(vertices, hand.model.rest.triangles.clone());
        score(&self.reference, &mesh, &samples, &self.target, &self.target_samples, &(pose.rigid.rotation * self.up))
    }
}

/// One setting of the pipeline, as the paper's Table 2 compares them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variant {
    pub name: &'static str,
    pub points: crate::analogy::PointSelection,
    pub itf: bool,
    pub pen: bool,
    /// DINA after RINA (hand anchors; rigid anchors stop after RINA whatever this says).
    pub deform: bool,
    pub about: &'static str,
}

pub const VARIANTS: [Variant; 7] = {
    use crate::analogy::PointSelection::*;
    [
        Variant {
            name: "dina",
            points: Itf,
            itf: true,
            pen: true,
            deform: true,
            about: "ours: ITF, L_ITF + L_PEN, RINA then DINA",
        },
        Variant { name: "rina", points: Itf, itf: true, pen: true, deform: false, about: "RINA alone" },
        Variant { name: "only_itf", points: Itf, itf: true, pen: false, deform: true, about: "only L_ITF" },
        Variant { name: "only_pen", points: Itf, itf: false, pen: true, deform: true, about: "only L_PEN" },
        Variant {
            name: "anchor",
            points: Anchor,
            itf: true,
            pen: true,
            deform: true,
            about: "all anchor samples instead of the ITF",
        },
        Variant {
            name: "contact",
            points: Contact,
            itf: true,
            pen: true,
            deform: true,
            about: "anchor samples within 2 mm of the source",
        },
        Variant {
            name: "bps",
            points: Bps,
            itf: true,
            pen: true,
            deform: false,
            about: "a basis point set around the anchor (rigid: off-surface points cannot follow the hand's joints)",
        },
    ]
};

pub fn variant(name: &str) -> Option<Variant> {
    VARIANTS.iter().copied().find(|v| v.name == name)
}

/// A demo and a target, loaded.
pub struct PairInputs {
    pub demo: crate::demo::Demo,
    pub anchor: Mesh,
    pub hand: Option<crate::demo::DemoHand>,
    pub source: Mesh,
    pub target: Mesh,
}

/// Runs one variant on one pair with one seed (the demo's sampling and RINA's restarts); the
/// scores of the variant's final result (DINA's when it deforms, else RINA's).
pub fn run_variant(pair: &PairInputs, v: &Variant, seed: u64) -> Result<Scores, crate::interface::IbsError> {
    let d = &pair.demo;
    let mut objective = d.objective.clone();
    objective.weights.itf = if v.itf { d.objective.weights.itf } else { 0.0 };
    objective.weights.pen = if v.pen { d.objective.weights.pen } else { 0.0 };
    let interface = crate::interface::InterfaceSettings {
        anchor_samples: d.interface.samples,
        source_samples: d.interface.samples,
        seed,
    };
    let mut setup =
        AnalogySetup::new(pair.anchor.clone(), pair.source.clone(), pair.target.clone(), &interface, &objective)?;
    setup.select_points(v.points, seed);
    let silent = crate::optimise::rina::Silent;
    let rina = crate::optimise::rina::run_rina(&setup.objective(), &setup.frame, &d.rina, seed, &silent);
    let pose = rina.best().pose;
    let up = d.anchor.transform().fixed_view::<3, 3>(0, 0) * Vector3::z();
    let deform = v.deform && v.points != crate::analogy::PointSelection::Bps;
    match (&pair.hand, deform) {
        (Some(demo_hand), true) => {
            let hand = setup.hand(demo_hand.clone());
            let obj = setup.articulated_objective(&hand, d.dina.regulariser);
            let start = HandPose { rigid: pose, articulation: hand.demo_articulation.clone() };
            let result = crate::optimise::dina::run_dina(&obj, start, &d.dina, &silent);
            Ok(Scorer::new(&setup, &up, seed).deformed(&hand, &result.pose))
        }
        _ => Ok(Scorer::new(&setup, &up, seed).rigid(&pose)),
    }
}
