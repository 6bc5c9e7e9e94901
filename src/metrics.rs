//! Evaluation metrics of the paper (section 4.1), as pure functions.

use crate::distance::SurfaceDistance;
use crate::geometry::Point3;

/// The paper's contact threshold: an anchor vertex within 2 mm of the object (or inside it) is
/// in contact.
pub const CONTACT_THRESHOLD: f64 = 0.002;

/// Which vertices are in contact with the object: within `threshold` of its surface, or inside.
pub fn contact_vertices(vertices: &[Point3<f64>], object: &SurfaceDistance, threshold: f64) -> Vec<bool> {
    vertices
        .iter()
        .map(|v| {
            let c = object.closest(v);
            c.distance <= threshold || object.signed(v, c).inside
        })
        .collect()
}

/// Precision, recall and F1 of predicted contact vertices against the demo's (same anchor, same
/// vertex indices).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ContactScore {
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
}

/// Precision = |P and T| / |P|, recall = |P and T| / |T|, F1 their harmonic mean. An empty set
/// on both sides scores 1 (nothing to find, nothing claimed); an empty prediction against a
/// non-empty truth scores 0.
pub fn contact_score(predicted: &[bool], truth: &[bool]) -> ContactScore {
    let both = predicted.iter().zip(truth).filter(|(p, t)| **p && **t).count() as f64;
    let (p, t) = (predicted.iter().filter(|x| **x).count() as f64, truth.iter().filter(|x| **x).count() as f64);
    if p == 0.0 && t == 0.0 {
        return ContactScore { precision: 1.0, recall: 1.0, f1: 1.0 };
    }
    let precision = if p > 0.0 { both / p } else { 0.0 };
    let recall = if t > 0.0 { both / t } else { 0.0 };
    let f1 = if precision + recall > 0.0 { 2.0 * precision * recall / (precision + recall) } else { 0.0 };
    ContactScore { precision, recall, f1 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_of_two_touching_spheres() {
        // A unit-ish sphere of radius 0.05 and vertices of a second one touching it at one point:
        // exactly the vertices within 2 mm of the first sphere count, checked by the analytic
        // distance |p - c| - r.
        let object = crate::builtin::sphere(0.05, 48, 96);
        let surface = SurfaceDistance::new(&object);
        let other = crate::builtin::sphere(0.05, 24, 48);
        let moved: Vec<Point3<f64>> =
            other.vertices.iter().map(|p| p + nalgebra::Vector3::new(0.1, 0.0, 0.0)).collect();
        let got = contact_vertices(&moved, &surface, CONTACT_THRESHOLD);
        for (p, g) in moved.iter().zip(&got) {
            let d = p.coords.norm() - 0.05;
            if (d - CONTACT_THRESHOLD).abs() > 2e-4 {
                // Away from the threshold the faceted sphere and the true one agree.
                assert_eq!(*g, d <= CONTACT_THRESHOLD, "{p:?} at {d}");
            }
        }
        assert!(got.iter().any(|g| *g));
    }

    #[test]
    fn scores_by_hand() {
        let t = [true, true, false, false];
        let p = [true, false, true, false];
        let s = contact_score(&p, &t);
        assert_eq!((s.precision, s.recall, s.f1), (0.5, 0.5, 0.5));
        assert_eq!(contact_score(&t, &t).f1, 1.0);
        assert_eq!(contact_score(&[false; 4], &t).f1, 0.0);
        assert_eq!(contact_score(&[false; 4], &[false; 4]).f1, 1.0);
    }
}
