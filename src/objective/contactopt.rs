//! ContactOpt's objective (Grady et al. 2021, "ContactOpt: Optimizing Contact to Improve
//! Grasps"), for the paper's C_RINA_C baseline (section 4.2): the hand is moved and articulated
//! so that its contact, and the object's, match target contact maps, without penetrating. As in
//! ContactOpt's public code (`diffcontact.py`, `optimize_pose.py`, `run_contactopt.py`):
//! - a contact capsule stands on every object point, along its normal from `caps_bot` (1 mm in)
//!   to `caps_top` (0.5 mm out), of radius `caps_rad` (1 mm); a point's soft contact with it is
//!   c = clamp(1 / (s + 1e-4), 0, 1), s its distance to the capsule's axis over the radius;
//! - the object's contact: each object point's capsule against its nearest hand vertex; the
//!   hand's: each hand vertex against the capsule of its nearest object point;
//! - each map's loss is the mean of |t - c| + 2 relu(t - c) (missing contact costs three times
//!   extra contact), weighted 2.5 (hand) and 1 (object);
//! - penetration: each hand vertex's depth behind its nearest object point's tangent plane,
//!   beyond 2 mm of allowed penetration, averaged and weighted 320.
//!
//! Nearest neighbours are found exactly (a k-d tree); the gradient follows the points with
//! the neighbours held, as ContactOpt's autograd does through its k-nearest-neighbour search.

use super::articulated::{ArticulatedObjective, HandPose};
use crate::geometry::{Point3, Vector3};
use crate::mesh::Mesh;

/// ContactOpt's settings (its `run_contactopt.py` defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct ContactSettings {
    pub caps_top: f64,
    pub caps_bot: f64,
    pub caps_rad: f64,
    pub w_contact_hand: f64,
    pub w_contact_object: f64,
    pub w_asymmetry: f64,
    pub w_penetration: f64,
    pub allowed_penetration: f64,
}

impl Default for ContactSettings {
    fn default() -> Self {
        Self {
            caps_top: 0.0005,
            caps_bot: -0.001,
            caps_rad: 0.001,
            w_contact_hand: 2.5,
            w_contact_object: 1.0,
            w_asymmetry: 2.0,
            w_penetration: 320.0,
            allowed_penetration: 0.002,
        }
    }
}

/// The capsules ContactOpt's `calc_dist_contact` uses to make contact maps from a hand and an
/// object (its `calculate_contact_capsule` defaults: the bottom 1.5 mm in).
pub fn map_settings() -> ContactSettings {
    ContactSettings { caps_bot: -0.0015, ..ContactSettings::default() }
}

/// Points with normals (an object's vertices, subsampled).
#[derive(Clone, Debug, Default)]
pub struct OrientedPoints {
    pub points: Vec<Point3<f64>>,
    pub normals: Vec<Vector3<f64>>,
}

/// `n` points drawn uniformly on `mesh`'s surface (by area, from `rng`), each with the normal
/// interpolated from the area-weighted vertex normals. ContactOpt takes 2048 vertices of its
/// densely scanned objects; points on the surface stand for them on any mesh (a coarse mesh's
/// vertices would leave its faces without contact capsules, and their tilted rim normals would
/// read as penetration).
pub fn object_points(mesh: &Mesh, n: usize, rng: &mut impl rand::Rng) -> OrientedPoints {
    let mut vertex_normals = vec![Vector3::zeros(); mesh.vertices.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
        let n = (b - a).cross(&(c - a)); // twice the area, outward for a counter-clockwise face
        for v in t {
            vertex_normals[*v as usize] += n;
        }
    }
    let samples = crate::sampling::sample_surface(mesh, n, rng);
    let normals = samples
        .triangle
        .iter()
        .zip(&samples.barycentric)
        .map(|(&t, b)| {
            let [i, j, k] = mesh.triangles[t as usize].map(|v| vertex_normals[v as usize]);
            (i * b[0] + j * b[1] + k * b[2]).try_normalize(1e-300).unwrap_or_else(Vector3::z)
        })
        .collect();
    OrientedPoints { points: samples.points, normals }
}

/// Exact nearest neighbours among fixed points: a k-d tree (median splits, leaves of up to 8
/// points), searched nearest side first with pruning by the splitting plane.
pub struct NearestPoints {
    points: Vec<Point3<f64>>,
    /// The points' indices in tree order; node k covers `order[lo..hi]`.
    order: Vec<u32>,
    nodes: Vec<Node>,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: u32,
    hi: u32,
    /// Split axis and value, and the two children (leaf: `children` is None).
    axis: usize,
    split: f64,
    children: Option<(u32, u32)>,
}

const LEAF: usize = 8;

impl NearestPoints {
    pub fn new(points: &[Point3<f64>]) -> Self {
        let mut t = Self { points: points.to_vec(), order: (0..points.len() as u32).collect(), nodes: Vec::new() };
        if !points.is_empty() {
            t.build(0, points.len());
        }
        t
    }

    fn build(&mut self, lo: usize, hi: usize) -> u32 {
        let id = self.nodes.len() as u32;
        self.nodes.push(Node { lo: lo as u32, hi: hi as u32, axis: 0, split: 0.0, children: None });
        if hi - lo <= LEAF {
            return id;
        }
        // Split the widest axis at the median.
        let slice = &self.order[lo..hi];
        let extent = |a: usize| {
            let (mn, mx) = slice.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(mn, mx), &i| {
                let x = self.points[i as usize][a];
                (mn.min(x), mx.max(x))
            });
            mx - mn
        };
        let axis = (0..3).max_by(|&a, &b| extent(a).total_cmp(&extent(b))).unwrap_or(0);
        let mid = (lo + hi) / 2;
        let points = &self.points;
        self.order[lo..hi].select_nth_unstable_by(mid - lo, |&a, &b| {
            points[a as usize][axis].total_cmp(&points[b as usize][axis]).then(a.cmp(&b))
        });
        let split = self.points[self.order[mid] as usize][axis];
        let left = self.build(lo, mid);
        let right = self.build(mid, hi);
        self.nodes[id as usize] = Node { lo: lo as u32, hi: hi as u32, axis, split, children: Some((left, right)) };
        id
    }

    fn search(&self, node: u32, q: &Point3<f64>, best: &mut Option<(f64, usize)>) {
        let n = self.nodes[node as usize];
        match n.children {
            None => {
                for &i in &self.order[n.lo as usize..n.hi as usize] {
                    let d2 = (self.points[i as usize] - q).norm_squared();
                    if best.is_none_or(|(b, j)| d2 < b || (d2 == b && (i as usize) < j)) {
                        *best = Some((d2, i as usize));
                    }
                }
            }
            Some((left, right)) => {
                let d = q[n.axis] - n.split;
                let (near, far) = if d < 0.0 { (left, right) } else { (right, left) };
                self.search(near, q, best);
                // Points on the far side are at least |d| away (ties at the plane included).
                if best.is_none_or(|(b, _)| d * d <= b) {
                    self.search(far, q, best);
                }
            }
        }
    }

    /// The index of the point nearest `q` (the lowest index among equals), or `None` when empty.
    pub fn nearest(&self, q: &Point3<f64>) -> Option<usize> {
        if self.points.is_empty() {
            return None;
        }
        let mut best = None;
        self.search(0, q, &mut best);
        best.map(|(_, i)| i)
    }
}

/// The distance from `q` to the contact capsule on point `m` with normal `n`, over the radius,
/// and its gradient with respect to `q`.
pub fn capsule_distance(
    q: &Point3<f64>,
    m: &Point3<f64>,
    n: &Vector3<f64>,
    s: &ContactSettings,
) -> (f64, Vector3<f64>) {
    let top = m + n * s.caps_top;
    let axis = n * (s.caps_bot - s.caps_top);
    let delta = q - top;
    let h = (delta.dot(&axis) / axis.norm_squared()).clamp(0.0, 1.0);
    let r = delta - axis * h;
    let d = r.norm();
    // The nearest point of the axis moves along it only, perpendicular to r: d' = r / |r|.
    (d / s.caps_rad, if d > 0.0 { r / (d * s.caps_rad) } else { Vector3::zeros() })
}

/// Soft contact of a normalised capsule distance, and its derivative.
pub fn soft_contact(sdf: f64) -> (f64, f64) {
    let c = 1.0 / (sdf + 1e-4);
    if c >= 1.0 {
        (1.0, 0.0)
    } else {
        (c, -c * c)
    }
}

/// ContactOpt's asymmetric L1 of a target and a contact value, and its derivative in the contact.
fn asymmetric(target: f64, c: f64, w: f64) -> (f64, f64) {
    let diff = target - c;
    let loss = diff.abs() + w * diff.max(0.0);
    let d = if diff > 0.0 {
        -(1.0 + w)
    } else if diff < 0.0 {
        1.0
    } else {
        0.0
    };
    (loss, d)
}

/// The contact maps of hand vertices against object points: (the object's, the hand's), each
/// in [0, 1], with `s`'s capsules (ContactOpt's `calc_dist_contact` with [`map_settings`]).
pub fn contact_maps(hand: &[Point3<f64>], object: &OrientedPoints, s: &ContactSettings) -> (Vec<f64>, Vec<f64>) {
    let (hand_tree, object_tree) = (NearestPoints::new(hand), NearestPoints::new(&object.points));
    let object_map = object
        .points
        .iter()
        .zip(&object.normals)
        .map(|(m, n)| hand_tree.nearest(m).map_or(0.0, |h| soft_contact(capsule_distance(&hand[h], m, n, s).0).0))
        .collect();
    let hand_map = hand
        .iter()
        .map(|q| {
            object_tree
                .nearest(q)
                .map_or(0.0, |o| soft_contact(capsule_distance(q, &object.points[o], &object.normals[o], s).0).0)
        })
        .collect();
    (object_map, hand_map)
}

/// ContactOpt's loss terms: the contact part (both maps, weighted) and the penetration part.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ContactTerms {
    pub contact: f64,
    pub penetration: f64,
    pub total: f64,
}

/// The objective of one optimisation: the hand (its skinning and pull-back), the object's points
/// (a k-d tree over them, built once) and the two target maps.
pub struct ContactObjective<'a> {
    pub hand: &'a ArticulatedObjective<'a>,
    pub object: &'a OrientedPoints,
    object_tree: NearestPoints,
    pub hand_target: &'a [f64],
    pub object_target: &'a [f64],
    pub settings: ContactSettings,
}

impl<'a> ContactObjective<'a> {
    pub fn new(
        hand: &'a ArticulatedObjective<'a>,
        object: &'a OrientedPoints,
        hand_target: &'a [f64],
        object_target: &'a [f64],
        settings: ContactSettings,
    ) -> Self {
        Self { hand, object, object_tree: NearestPoints::new(&object.points), hand_target, object_target, settings }
    }

    /// The terms at `pose` and their gradient (rotation step, translation step, dofs).
    pub fn evaluate(&self, pose: &HandPose) -> (ContactTerms, Vec<f64>) {
        let s = &self.settings;
        let (frames, world) = self.hand.posed(pose);
        let mut gv = vec![Vector3::zeros(); world.len()];
        let (nh, no) = (world.len().max(1) as f64, self.object.points.len().max(1) as f64);
        let mut terms = ContactTerms::default();
        // The hand's contact and its penetration, each vertex against its nearest object point.
        for (v, x) in world.iter().enumerate() {
            let Some(o) = self.object_tree.nearest(x) else { continue };
            let (m, n) = (&self.object.points[o], &self.object.normals[o]);
            let (sdf, dsdf) = capsule_distance(x, m, n, s);
            let (c, dc) = soft_contact(sdf);
            let (loss, dl) = asymmetric(self.hand_target.get(v).copied().unwrap_or(0.0), c, s.w_asymmetry);
            terms.contact += s.w_contact_hand * loss / nh;
            gv[v] += dsdf * (s.w_contact_hand * dl * dc / nh);
            let depth = -(x - m).dot(n) - s.allowed_penetration;
            if depth > 0.0 {
                terms.penetration += s.w_penetration * depth / nh;
                gv[v] -= n * (s.w_penetration / nh);
            }
        }
        // The object's contact: each object point's capsule against its nearest hand vertex.
        let hand_tree = NearestPoints::new(&world);
        for (k, (m, n)) in self.object.points.iter().zip(&self.object.normals).enumerate() {
            let Some(h) = hand_tree.nearest(m) else { continue };
            let (sdf, dsdf) = capsule_distance(&world[h], m, n, s);
            let (c, dc) = soft_contact(sdf);
            let (loss, dl) = asymmetric(self.object_target.get(k).copied().unwrap_or(0.0), c, s.w_asymmetry);
            terms.contact += s.w_contact_object * loss / no;
            gv[h] += dsdf * (s.w_contact_object * dl * dc / no);
        }
        terms.total = terms.contact + terms.penetration;
        (terms, self.hand.pull_back(pose, &frames, &world, &gv))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tree_nearest_equals_brute_force() {
        let mut rng = crate::sampling::rng(1, 2);
        use rand::Rng;
        let pts: Vec<Point3<f64>> = (0..500)
            .map(|_| Point3::new(rng.random::<f64>() * 0.1, rng.random::<f64>() * 0.05, rng.random()))
            .collect();
        let tree = NearestPoints::new(&pts);
        for _ in 0..300 {
            let q = Point3::new(rng.random::<f64>() * 0.3 - 0.1, rng.random::<f64>() * 0.2, rng.random::<f64>() * 1.5);
            let brute = (0..pts.len())
                .min_by(|&a, &b| (pts[a] - q).norm_squared().total_cmp(&(pts[b] - q).norm_squared()))
                .unwrap();
            assert_eq!(tree.nearest(&q), Some(brute));
        }
        assert_eq!(NearestPoints::new(&[]).nearest(&Point3::origin()), None);
    }

    #[test]
    fn capsule_distance_and_its_gradient() {
        let s = ContactSettings::default();
        let (m, n) = (Point3::origin(), Vector3::z());
        // 2 mm to the side of the axis, between its ends: 2 radii.
        let (d, g) = capsule_distance(&Point3::new(0.002, 0.0, 0.0), &m, &n, &s);
        assert!((d - 2.0).abs() < 1e-12 && (g - Vector3::x() * 1000.0).norm() < 1e-9);
        // Above the top (0.5 mm): the distance to the top.
        let (d, _) = capsule_distance(&Point3::new(0.0, 0.0, 0.0035), &m, &n, &s);
        assert!((d - 3.0).abs() < 1e-9);
        // Finite differences of the gradient.
        let q = Point3::new(0.0013, -0.0021, 0.0007);
        let (_, g) = capsule_distance(&q, &m, &Vector3::new(0.3, 0.4, 0.866).normalize(), &s);
        for a in 0..3 {
            let mut e = Vector3::zeros();
            e[a] = 1e-8;
            let f = |p: Point3<f64>| capsule_distance(&p, &m, &Vector3::new(0.3, 0.4, 0.866).normalize(), &s).0;
            let fd = (f(q + e) - f(q - e)) / 2e-8;
            assert!((fd - g[a]).abs() < 1e-4 * g.norm(), "{a}: {fd} vs {}", g[a]);
        }
        assert_eq!(soft_contact(0.5), (1.0, 0.0));
        let (c, dc) = soft_contact(3.0);
        assert!((c - 1.0 / 3.0001).abs() < 1e-12 && (dc + c * c).abs() < 1e-12);
    }
}
