//! Scoring one analogy against its demo with the paper's metrics (section 4.1): contact
//! precision / recall / F1 (the demo's contact vertices are the truth: same anchor, same vertex
//! indices), the penetration volume V and |dV| against the demo's own, and the IBS difference.

use crate::distance::SurfaceDistance;
use crate::geometry::{Point3, Vector3};
use crate::interface::{compute_ibs, Interaction};
use crate::mesh::Mesh;
use crate::metrics::{
    contact_score, contact_vertices, ibs_descriptor, ibs_difference, ContactScore, CONTACT_THRESHOLD, IBS_CLIP,
    PENETRATION_VOXEL,
};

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
