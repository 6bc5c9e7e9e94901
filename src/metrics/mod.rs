//! Evaluation metrics of the paper (section 4.1), as pure functions: contact precision, recall
//! and F1; the penetration volume; the IBS difference.

pub mod zhao;

use crate::distance::SurfaceDistance;
use crate::geometry::Point3;

/// The paper's contact threshold: an anchor vertex within 2 mm of the object (or inside it) is
/// in contact.
pub const CONTACT_THRESHOLD: f64 = 0.002;

/// Which vertices are in contact with the object: within `threshold` of its surface, or inside.
pub fn contact_vertices(vertices: &[Point3<f64>], object: &SurfaceDistance, threshold: f64) -> Vec<bool> {
    use rayon::prelude::*;
    vertices
        .par_iter()
        .map(|v| {
            let c = object.closest(v);
            c.distance <= threshold || object.signed(v, c).inside
        })
        .collect()
}

/// Precision, recall and F1 of predicted contact vertices against the demo's (same anchor, same
/// vertex indices); `None` where undefined.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ContactScore {
    pub precision: Option<f64>,
    pub recall: Option<f64>,
    pub f1: Option<f64>,
}

/// Precision = |P and T| / |P|, recall = |P and T| / |T|, F1 their harmonic mean. Precision is
/// undefined with no predicted contact, recall and F1 with no contact in the demo (nothing to
/// find: such a run says nothing about contact, and is counted apart rather than as a perfect
/// 1); an empty prediction against a non-empty truth has F1 0.
pub fn contact_score(predicted: &[bool], truth: &[bool]) -> ContactScore {
    let both = predicted.iter().zip(truth).filter(|(p, t)| **p && **t).count() as f64;
    let (p, t) = (predicted.iter().filter(|x| **x).count() as f64, truth.iter().filter(|x| **x).count() as f64);
    let precision = (p > 0.0).then(|| both / p);
    let recall = (t > 0.0).then(|| both / t);
    let f1 = recall.map(|r| {
        let p = precision.unwrap_or(0.0);
        if p + r > 0.0 {
            2.0 * p * r / (p + r)
        } else {
            0.0
        }
    });
    ContactScore { precision, recall, f1 }
}

/// The paper's voxel edge for the penetration volume: 5 mm.
pub const PENETRATION_VOXEL: f64 = 0.005;

/// The most voxels [`penetration_volume`] tests (about 10 s on two cores): 1.3 m of overlap at
/// 5 mm.
pub const MAX_PENETRATION_VOXELS: f64 = (1u64 << 24) as f64;

/// The voxel grid of the penetration volume over a target box `target` and an anchor box
/// `anchor`: the edge (`voxel`, doubled until the voxels where the two boxes overlap are at most
/// [`MAX_PENETRATION_VOXELS`]), the grid's cells along each axis over the target's box, and the
/// range of cells along each axis that can reach the anchor's box.
fn penetration_grid(
    target: &(Point3<f64>, Point3<f64>),
    anchor: &(Point3<f64>, Point3<f64>),
    voxel: f64,
) -> (f64, [std::ops::Range<usize>; 3]) {
    let ((lo, hi), (alo, ahi)) = (target, anchor);
    let mut voxel = voxel;
    loop {
        // Cells whose centre lo + (i + 0.5) voxel can lie in [alo, ahi], one cell of margin each
        // side (the exact test is per centre).
        let range = [0, 1, 2].map(|k| {
            let n = ((hi[k] - lo[k]) / voxel).ceil().max(1.0);
            let first = ((alo[k] - lo[k]) / voxel - 1.5).floor().clamp(0.0, n);
            let last = ((ahi[k] - lo[k]) / voxel + 1.5).ceil().clamp(0.0, n);
            (first, last)
        });
        let cells: f64 = range.iter().map(|(a, b)| b - a).product();
        if cells.is_nan() || cells <= MAX_PENETRATION_VOXELS || !voxel.is_finite() {
            return (voxel, range.map(|(a, b)| a as usize..b as usize));
        }
        voxel *= 2.0;
    }
}

/// The voxel edge [`penetration_volume`] uses for these boxes: `voxel`, or coarser when the
/// boxes' overlap holds more than [`MAX_PENETRATION_VOXELS`] of it (a kilometre-sized target
/// against a kilometre-sized anchor).
pub fn penetration_voxel(target: &(Point3<f64>, Point3<f64>), anchor: &(Point3<f64>, Point3<f64>), voxel: f64) -> f64 {
    penetration_grid(target, anchor, voxel).0
}

/// Penetration volume V (section 4.1), cubic metres: the target's bounding box is cut into
/// cubes of edge `voxel` (starting at its lower corner); a cube counts when its centre is inside
/// the target and inside the anchor; V is their number times voxel^3. (The paper reports cm^3:
/// multiply by 1e6.) |dV| compares it with the demo's own V. Only the cubes that can reach the
/// anchor's box are visited (the others cannot count), and where those are more than
/// [`MAX_PENETRATION_VOXELS`] the edge is doubled until they are not ([`penetration_voxel`]).
pub fn penetration_volume(target: &SurfaceDistance, anchor: &SurfaceDistance, voxel: f64) -> f64 {
    let lo = target.bounds().0;
    let (alo, ahi) = *anchor.bounds();
    let (voxel, [ri, rj, rk]) = penetration_grid(target.bounds(), anchor.bounds(), voxel);
    // Slabs in parallel; a count is a sum of integers, the same in any order.
    use rayon::prelude::*;
    let count: usize = ri
        .into_par_iter()
        .map(|i| {
            let mut count = 0usize;
            for j in rj.clone() {
                // Along a row each search starts from the last one's nearest triangle (the
                // answer is the same, the search much shorter).
                let (mut near_anchor, mut near_target) = (None, None);
                for k in rk.clone() {
                    let c = lo + nalgebra::Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * voxel;
                    // Cheap rejections first: outside the anchor's box cannot be inside it.
                    if (0..3).any(|a| c[a] < alo[a] || c[a] > ahi[a]) {
                        continue;
                    }
                    if anchor.contains_near(&c, &mut near_anchor) && target.contains_near(&c, &mut near_target) {
                        count += 1;
                    }
                }
            }
            count
        })
        .sum();
    count as f64 * voxel.powi(3)
}

/// Bins of each histogram of the IBS descriptor.
pub const IBS_BINS: usize = 16;
/// The part of the IBS the descriptor looks at: within this distance (metres) of the anchor.
/// Further out the IBS depends on the bounding shell that closes the Voronoi diagram rather
/// than on the interaction (a test turns a scene and checks the descriptor does not change).
pub const IBS_CLIP: f64 = 0.02;
/// The distance histogram spans 0 to this.
pub const IBS_MAX_DISTANCE: f64 = IBS_CLIP;

/// The IBS descriptor, after Zhao et al. 2014 ("Indexing 3D scenes using the interaction bisector
/// surface"), reduced to its two distributions that need no learned codebook: over the IBS,
/// weighted by area, (1) the distance from the surface to the objects (the distance of a
/// triangle's centroid to its anchor sample, 16 bins over 0 to [`IBS_MAX_DISTANCE`]), and
/// (2) the direction: the angle between the triangle's normal (oriented from the anchor to the
/// other object) and the anchor's up axis (16 bins over 0 to 180 degrees). Only IBS triangles
/// whose corners are all within `clip` of their anchor sample count (the IBS runs out to the
/// bounding shell, and faces that reach it depend on it, not on the interaction). Both histograms
/// are normalised to sum 1. `up` is the anchor's +z in world coordinates, so descriptors of the
/// same anchor in different poses compare in its own frame.
pub fn ibs_descriptor(
    ibs: &crate::interface::Ibs,
    anchor_samples: &[Point3<f64>],
    up: &nalgebra::Vector3<f64>,
    clip: f64,
) -> [Vec<f64>; 2] {
    let mut dist = vec![0.0; IBS_BINS];
    let mut dir = vec![0.0; IBS_BINS];
    let up = up.try_normalize(1e-12).unwrap_or_else(nalgebra::Vector3::z);
    for (t, tri) in ibs.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|v| ibs.vertices[v as usize]);
        let cross = (b - a).cross(&(c - a));
        let area = 0.5 * cross.norm();
        let Some(normal) = cross.try_normalize(1e-18) else { continue };
        // Only the IBS near the anchor: every corner within `clip` of the triangle's anchor
        // sample (a larger face reaches out to the bounding shell and depends on it).
        let sample = anchor_samples[ibs.pairs[t][0] as usize];
        if [a, b, c].iter().any(|p| (p - sample).norm() > clip) {
            continue;
        }
        let d = (Point3::from((a.coords + b.coords + c.coords) / 3.0) - sample).norm();
        let bin = |x: f64, max: f64| ((x / max * IBS_BINS as f64) as usize).min(IBS_BINS - 1);
        dist[bin(d, IBS_MAX_DISTANCE)] += area;
        dir[bin(normal.dot(&up).clamp(-1.0, 1.0).acos(), std::f64::consts::PI)] += area;
    }
    for h in [&mut dist, &mut dir] {
        let s: f64 = h.iter().sum();
        if s > 0.0 {
            h.iter_mut().for_each(|x| *x /= s);
        }
    }
    [dist, dir]
}

/// The IBS difference: the chi-squared distance, 1/2 sum (a - b)^2 / (a + b), between two
/// descriptors' histograms, summed over the distance and the direction histograms (0 for equal
/// descriptors, at most 2).
pub fn ibs_difference(a: &[Vec<f64>; 2], b: &[Vec<f64>; 2]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            0.5 * x.iter().zip(y).filter(|(p, q)| *p + *q > 0.0).map(|(p, q)| (p - q).powi(2) / (p + q)).sum::<f64>()
        })
        .sum()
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
        assert_eq!((s.precision, s.recall, s.f1), (Some(0.5), Some(0.5), Some(0.5)));
        assert_eq!(contact_score(&t, &t).f1, Some(1.0));
        assert_eq!(contact_score(&[false; 4], &t).f1, Some(0.0));
        assert_eq!(contact_score(&[false; 4], &t).precision, None);
        assert_eq!(contact_score(&[false; 4], &[false; 4]).f1, None, "no contact to find: undefined");
        assert_eq!(contact_score(&t, &[false; 4]).precision, Some(0.0));
    }

    #[test]
    fn penetration_volume_of_a_cube_in_a_cube_and_of_touching_spheres() {
        use nalgebra::Vector3;
        // A 4 cm cube wholly inside a 10 cm cube: eight 5 mm voxels per side, 64 cm^3.
        let small = SurfaceDistance::new(&crate::builtin::cuboid(Vector3::new(0.02, 0.02, 0.02), 4));
        let big = SurfaceDistance::new(&crate::builtin::cuboid(Vector3::new(0.05, 0.05, 0.05), 4));
        let v = penetration_volume(&small, &big, PENETRATION_VOXEL);
        assert!((v * 1e6 - 64.0).abs() < 1e-9, "{} cm^3", v * 1e6);
        // Half of the small cube pushed out of the big one: half the voxels.
        let shifted = crate::builtin::cuboid(Vector3::new(0.02, 0.02, 0.02), 4)
            .transformed(&crate::geometry::Matrix4::new_translation(&Vector3::new(0.05, 0.0, 0.0)));
        let v = penetration_volume(&SurfaceDistance::new(&shifted), &big, PENETRATION_VOXEL);
        assert!((v * 1e6 - 32.0).abs() < 1e-9, "{} cm^3", v * 1e6);
        // Two touching spheres do not penetrate.
        let a = crate::builtin::sphere(0.03, 48, 96);
        let b = a.transformed(&crate::geometry::Matrix4::new_translation(&Vector3::new(0.06, 0.0, 0.0)));
        assert_eq!(penetration_volume(&SurfaceDistance::new(&a), &SurfaceDistance::new(&b), PENETRATION_VOXEL), 0.0);
    }

    #[test]
    fn the_penetration_grid_visits_only_the_anchors_box_and_is_bounded() {
        use nalgebra::Vector3;
        let b = |lo: f64, hi: f64| (Point3::new(lo, lo, lo), Point3::new(hi, hi, hi));
        // A 1 km target box and a 20 cm anchor: 5 mm voxels, about 44 cells a side, not 2 x 10^5.
        let (voxel, range) = penetration_grid(&b(-500.0, 500.0), &b(0.0, 0.2), PENETRATION_VOXEL);
        assert_eq!(voxel, PENETRATION_VOXEL);
        assert!(range.iter().all(|r| r.len() <= 44 && r.len() >= 40), "{range:?}");
        // A 1 km anchor on it: coarsened until the bound holds, and said so by its edge.
        let (voxel, range) = penetration_grid(&b(-500.0, 500.0), &b(-500.0, 500.0), PENETRATION_VOXEL);
        assert!(voxel > 1.0 && range.iter().map(|r| r.len() as f64).product::<f64>() <= MAX_PENETRATION_VOXELS);
        assert_eq!(penetration_voxel(&b(-500.0, 500.0), &b(-500.0, 500.0), PENETRATION_VOXEL), voxel);
        // The volume of two overlapping cubes, one of them far larger than the other, is the same
        // whether the grid starts at the large cube's corner or not: only whole 5 mm cells count.
        let small = SurfaceDistance::new(&crate::builtin::cuboid(Vector3::new(0.02, 0.02, 0.02), 4));
        let huge = SurfaceDistance::new(&crate::builtin::cuboid(Vector3::new(400.0, 400.0, 400.0), 4));
        let v = penetration_volume(&huge, &small, PENETRATION_VOXEL);
        assert!((v * 1e6 - 64.0).abs() < 1e-6, "{} cm^3", v * 1e6);
    }

    #[test]
    fn penetration_volume_of_overlapping_spheres_against_brute_force() {
        use nalgebra::Vector3;
        // Spheres of 3 cm, centres 3 cm apart; brute force: the same voxel centres, tested
        // against the exact spheres |p - c| < r (the meshes are fine enough that only centres
        // within 0.1 mm of a surface could disagree, and none is).
        let r = 0.03;
        let a = crate::builtin::sphere(r, 96, 192);
        let offset = Vector3::new(0.03, 0.004, 0.0);
        let b = a.transformed(&crate::geometry::Matrix4::new_translation(&offset));
        let (sa, sb) = (SurfaceDistance::new(&a), SurfaceDistance::new(&b));
        let v = penetration_volume(&sa, &sb, PENETRATION_VOXEL);
        let (lo, hi) = *sa.bounds();
        let n = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / PENETRATION_VOXEL).ceil() as usize);
        let mut count = 0;
        for i in 0..n[0] {
            for j in 0..n[1] {
                for k in 0..n[2] {
                    let c = lo + Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * PENETRATION_VOXEL;
                    if c.coords.norm() < r && (c.coords - offset).norm() < r {
                        count += 1;
                    }
                }
            }
        }
        assert!(count > 0);
        assert!((v - count as f64 * PENETRATION_VOXEL.powi(3)).abs() < 1e-12, "{v} vs {count} voxels");
    }

    #[test]
    fn ibs_difference_ignores_the_pose_and_sees_a_moved_object() {
        use crate::interface::compute_ibs;
        let (rack, ring) = crate::builtin::default_scene();
        let a = crate::sampling::sample_surface(&rack, 1500, &mut crate::sampling::rng(1, 1)).points;
        let s = crate::sampling::sample_surface(&ring, 1500, &mut crate::sampling::rng(1, 2)).points;
        let ibs = compute_ibs(&a, &s).unwrap();
        let up = nalgebra::Vector3::z();
        let d0 = ibs_descriptor(&ibs, &a, &up, IBS_CLIP);
        // The same scene turned: the descriptor, taken in the anchor's frame, barely changes
        // (the bounding shell, aligned with the world's axes, still reaches a few faces; the
        // difference is under 1 % of what moving the ring by 1 cm does).
        let m = nalgebra::Isometry3::new(nalgebra::Vector3::new(0.1, 0.2, 0.0), nalgebra::Vector3::new(0.3, -0.2, 0.9));
        let turn = |p: &Vec<Point3<f64>>| p.iter().map(|x| m.transform_point(x)).collect::<Vec<_>>();
        let (a2, s2) = (turn(&a), turn(&s));
        let ibs2 = compute_ibs(&a2, &s2).unwrap();
        let d1 = ibs_descriptor(&ibs2, &a2, &(m.rotation * up), IBS_CLIP);
        assert!(ibs_difference(&d0, &d1) < 0.002, "{}", ibs_difference(&d0, &d1));
        // Moved 1 cm away, the distance histogram shifts: a clearly positive difference.
        let away: Vec<Point3<f64>> = s.iter().map(|p| p + nalgebra::Vector3::new(0.0, 0.0, 0.01)).collect();
        let d2 = ibs_descriptor(&compute_ibs(&a, &away).unwrap(), &a, &up, IBS_CLIP);
        assert!(ibs_difference(&d0, &d2) > 0.05, "{}", ibs_difference(&d0, &d2));
        assert!(ibs_difference(&d0, &d0) == 0.0);
    }
}
