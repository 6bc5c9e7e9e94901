//! The IBS descriptor and distance of Zhao, Wang and Komura 2014 ("Indexing 3D scenes using the
//! interaction bisector surface", [15] in the DINA paper, which computes its IBS difference "as
//! in [15]"). The paper itself is not in our reference store; its settings here follow the public
//! code of the same group that implements it ("according to Xi's IBS paper", the ICON code of Hu
//! et al. 2015), and where that code takes a parameter from a settings file we do not have, the
//! choice is named below.
//!
//! The descriptor of an IBS between a central object (for DINA: the anchor) and another:
//! - each IBS triangle gets an importance weight: its area, times a distance weight
//!   `(1 - d / (D/2))^20` (d from the triangle's centroid to the other object's sample it
//!   bisects, D the scene's bounding-box diagonal), times an angle weight `1 - angle / 60 deg`
//!   (the angle between the triangle's normal and the direction to that sample; a triangle
//!   facing away counts as d = 0);
//! - points are sampled on the IBS with probability proportional to that weight, and described
//!   by three histograms: the point feature histogram (PFH: 125 bins of the (alpha, phi, theta)
//!   angles between a point's normal and every other point's, over 1000 points; the mean and the
//!   standard deviation of those histograms, 250 numbers), the direction histogram (10 bins of
//!   the angle between the normal and the up axis, 5000 points) and the distance histogram (10
//!   bins of the distance from a point to its central-object sample, up to the two objects'
//!   bounding-box diagonal over 8, 5000 points);
//! - its topology: the Betti numbers b0, b1, b2 of the IBS (components, holes, closed shells;
//!   a shell with at most 10 boundary edges counts as closed, as in that code).
//!
//! The distance of two descriptors: `0.1 d_pfh + 0.5 d_dir + 0.4 d_dist`, each d half the L1
//! distance of the histograms (0 to 1; the PFH's mean and deviations as one vector of 250, as
//! that code compares them), the weights those of that code's IBS feature comparison (its
//! per-interaction weights come from a settings file we do not have); and 1 when b1 or b2
//! differ (that code's topological rule). 0 for the same interaction, about 1 at most.

use crate::geometry::{Point3, Vector3};
use crate::interface::Ibs;
use rand::Rng;

/// Points for the PFH, and for the direction and distance histograms.
pub const PFH_POINTS: usize = 1000;
pub const HISTOGRAM_POINTS: usize = 5000;
/// Bins of the direction and distance histograms, and of one PFH (5 x 5 x 5).
pub const BINS: usize = 10;
pub const PFH_BINS: usize = 125;
/// Weights of the PFH, direction and distance terms.
pub const WEIGHTS: [f64; 3] = [0.1, 0.5, 0.4];
/// A component with at most this many boundary edges counts as closed (small holes).
pub const SMALL_HOLE_EDGES: usize = 10;

/// A point on the IBS with its triangle's normal (oriented from the central object to the
/// other) and the central object's sample whose Voronoi cell it bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IbsPoint {
    pub position: Point3<f64>,
    pub normal: Vector3<f64>,
    pub site: Point3<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Descriptor {
    /// Mean then standard deviation of the points' PFHs (250).
    pub pfh: Vec<f64>,
    pub direction: Vec<f64>,
    pub distance: Vec<f64>,
    pub betti: [usize; 3],
}

/// A triangle's unit normal, oriented from `site` (the central object's side) outward, and area.
fn oriented(ibs: &Ibs, t: usize, site: &Point3<f64>) -> Option<(Vector3<f64>, f64, Point3<f64>)> {
    let [a, b, c] = ibs.triangles[t].map(|v| ibs.vertices[v as usize]);
    let cross = (b - a).cross(&(c - a));
    let area = 0.5 * cross.norm();
    let n = cross.try_normalize(1e-300)?;
    let centroid = Point3::from((a.coords + b.coords + c.coords) / 3.0);
    Some((if n.dot(&(centroid - site)) < 0.0 { -n } else { n }, area, centroid))
}

/// Each IBS triangle's importance weight (area x distance weight x angle weight); `central` and
/// `other` are the samples the IBS was built from (its `pairs` index them), `diagonal` the
/// scene's bounding-box diagonal.
pub fn triangle_weights(ibs: &Ibs, central: &[Point3<f64>], other: &[Point3<f64>], diagonal: f64) -> Vec<f64> {
    use rayon::prelude::*;
    let threshold = 0.5 * diagonal;
    // Each triangle on its own (collected in order: the same weights on any thread count).
    (0..ibs.triangles.len())
        .into_par_iter()
        .map(|t| {
            let [c, o] = ibs.pairs[t];
            let Some((n, area, centroid)) = oriented(ibs, t, &central[c as usize]) else { return 0.0 };
            let d = other[o as usize] - centroid;
            let dist = d.norm();
            if dist == 0.0 {
                return area;
            }
            let mut angle = (d.dot(&n) / dist).clamp(-1.0, 1.0).acos();
            let mut dist = dist;
            if angle >= std::f64::consts::FRAC_PI_2 {
                // Facing away from the other object's sample: as near as can be.
                dist = 0.0;
                angle = std::f64::consts::PI - angle;
            }
            let w_dist = if dist <= threshold { (1.0 - dist / threshold).powi(20) } else { 0.0 };
            let limit = std::f64::consts::FRAC_PI_3;
            let w_angle = if angle <= limit { 1.0 - angle / limit } else { 0.0 };
            area * w_dist * w_angle
        })
        .collect()
}

/// `n` points on the IBS, triangles drawn in proportion to `weights`, uniform within a
/// triangle. Empty when no triangle has weight.
pub fn sample_points(
    ibs: &Ibs,
    central: &[Point3<f64>],
    weights: &[f64],
    n: usize,
    rng: &mut impl Rng,
) -> Vec<IbsPoint> {
    let mut cdf = Vec::with_capacity(weights.len());
    let mut total = 0.0;
    for w in weights {
        total += w.max(0.0);
        cdf.push(total);
    }
    if total <= 0.0 {
        return Vec::new();
    }
    (0..n)
        .filter_map(|_| {
            let x: f64 = rng.random::<f64>() * total;
            let t = cdf.partition_point(|&c| c <= x).min(cdf.len() - 1);
            let site = central[ibs.pairs[t][0] as usize];
            let (normal, _, _) = oriented(ibs, t, &site)?;
            let [a, b, c] = ibs.triangles[t].map(|v| ibs.vertices[v as usize]);
            let (r1, r2): (f64, f64) = (rng.random(), rng.random());
            let s = r1.sqrt();
            let position = Point3::from(a.coords * (1.0 - s) + b.coords * (s * (1.0 - r2)) + c.coords * (s * r2));
            Some(IbsPoint { position, normal, site })
        })
        .collect()
}

/// The 125-bin PFH of point `i` against all the others: the Darboux frame (u = n_i, v = (p_j -
/// p_i) x u, w = u x v) gives alpha = angle(n_j, v), phi = angle(n_i, p_j - p_i) and theta, the
/// angle of n_j in the (w, u) plane from u (0 to 360 degrees); 5 bins each, normalised by the
/// number of other points. The angles are binned by their cosines against the bins' edges (the
/// same bins as acos would give, without it). The definition; [`pfh`] computes the same bins
/// faster.
pub fn point_pfh(points: &[IbsPoint], i: usize) -> Vec<f64> {
    let mut h = vec![0.0; PFH_BINS];
    let (p1, n1) = (points[i].position, points[i].normal);
    let width = std::f64::consts::PI / 5.0;
    // cos(k pi / 5), k = 1..4: an angle in [0, pi] is past edge k when its cosine is below it.
    let edges = [width.cos(), (2.0 * width).cos(), (3.0 * width).cos(), (4.0 * width).cos()];
    let bin = |cos: f64| edges.iter().filter(|&&e| cos < e).count();
    for (j, q) in points.iter().enumerate() {
        if j == i {
            continue;
        }
        let d = q.position - p1;
        let (Some(v), len) = (d.cross(&n1).try_normalize(1e-300), d.norm()) else { continue };
        let w = n1.cross(&v); // unit: n1 and v are orthonormal
        let n2 = q.normal;
        let (px, py) = (w.dot(&n2), n1.dot(&n2));
        if px == 0.0 && py == 0.0 {
            continue;
        }
        let phi = bin(n1.dot(&d) / len);
        let alpha = bin(n2.dot(&v));
        let theta = theta_bin(-px, py, &edges);
        h[alpha * 25 + theta * 5 + phi] += 1.0;
    }
    if points.len() > 1 {
        h.iter_mut().for_each(|x| *x /= (points.len() - 1) as f64);
    }
    h
}

/// The bin (of 5 over 0 to 360 degrees) of theta = atan2(s, c) mod 2 pi, the angle of n_j in
/// the (w, u) plane, found from its cosine c / |(s, c)| against `edges` (cos k 36 degrees: its
/// cos 72 and cos 144 are theta's edges), without atan2: theta is in [0, 180] when s >= 0 (bins
/// 0 to 2, the cosine falling), else in (180, 360) (bins 2 to 4, the cosine rising).
fn theta_bin(s: f64, c: f64, edges: &[f64; 4]) -> usize {
    let r = (s * s + c * c).sqrt(); // s and c are components of a unit vector: no overflow
    if s >= 0.0 {
        if c > edges[1] * r {
            0
        } else if c > edges[3] * r {
            1
        } else {
            2
        }
    } else if c < edges[3] * r {
        2
    } else if c < edges[1] * r {
        3
    } else {
        4
    }
}

/// The points' positions and normals coordinate by coordinate, for [`pfh_counts`].
struct Columns {
    p: [Vec<f64>; 3],
    n: [Vec<f64>; 3],
}

impl Columns {
    fn new(points: &[IbsPoint]) -> Self {
        let column = |f: &dyn Fn(&IbsPoint) -> f64| points.iter().map(f).collect::<Vec<f64>>();
        Self {
            p: [column(&|q| q.position.x), column(&|q| q.position.y), column(&|q| q.position.z)],
            n: [column(&|q| q.normal.x), column(&|q| q.normal.y), column(&|q| q.normal.z)],
        }
    }
}

/// [`point_pfh`]'s bins of point `i` against every point (`bins[j]`, [`PFH_BINS`] where the
/// pair counts for nothing), then their counts. The same operations in the same order as
/// [`point_pfh`]'s nalgebra calls (a dot product is (x + y) + z, a normalisation divides by the
/// norm), so the same bins bit for bit; written without branches over columns, so that the
/// compiler runs four pairs at once (a 1000-point PFH is a million pairs per descriptor).
// Negated comparisons: a NaN takes the branch point_pfh's `if` would give it.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
#[inline(always)]
fn pfh_counts_in(c: &Columns, i: usize, bins: &mut [u8], counts: &mut [u32; PFH_BINS + 1]) {
    let width = std::f64::consts::PI / 5.0;
    let edges = [width.cos(), (2.0 * width).cos(), (3.0 * width).cos(), (4.0 * width).cos()];
    let bin = |cos: f64| edges.iter().map(|&e| (cos < e) as usize).sum::<usize>();
    let [px, py, pz] = &c.p;
    let [nx, ny, nz] = &c.n;
    let (p1x, p1y, p1z) = (px[i], py[i], pz[i]);
    let (n1x, n1y, n1z) = (nx[i], ny[i], nz[i]);
    let n = bins.len();
    let (px, py, pz, nx, ny, nz) = (&px[..n], &py[..n], &pz[..n], &nx[..n], &ny[..n], &nz[..n]);
    for j in 0..n {
        let (dx, dy, dz) = (px[j] - p1x, py[j] - p1y, pz[j] - p1z);
        // v = d x n1, normalised; w = n1 x v.
        let (cx, cy, cz) = (dy * n1z - dz * n1y, dz * n1x - dx * n1z, dx * n1y - dy * n1x);
        let norm = (cx * cx + cy * cy + cz * cz).sqrt();
        let (vx, vy, vz) = (cx / norm, cy / norm, cz / norm);
        let len = (dx * dx + dy * dy + dz * dz).sqrt();
        let (wx, wy, wz) = (n1y * vz - n1z * vy, n1z * vx - n1x * vz, n1x * vy - n1y * vx);
        let (n2x, n2y, n2z) = (nx[j], ny[j], nz[j]);
        let (wn, un) = (wx * n2x + wy * n2y + wz * n2z, n1x * n2x + n1y * n2y + n1z * n2z);
        let phi = bin((n1x * dx + n1y * dy + n1z * dz) / len);
        let alpha = bin(n2x * vx + n2y * vy + n2z * vz);
        // theta_bin(-wn, un) without its branches.
        let (s, cu) = (-wn, un);
        let r = (s * s + cu * cu).sqrt();
        let (e1, e3) = (edges[1] * r, edges[3] * r);
        let up = 2 - (cu > e3) as usize - (cu > e1) as usize;
        let down = 2 + !(cu < e3) as usize + !(cu < e1) as usize;
        let theta = if s >= 0.0 { up } else { down };
        let counted = j != i && !(norm <= 1e-300) && !(wn == 0.0 && un == 0.0);
        bins[j] = if counted { (alpha * 25 + theta * 5 + phi) as u8 } else { PFH_BINS as u8 };
    }
    counts.fill(0);
    for &b in bins.iter() {
        counts[b as usize] += 1;
    }
}

/// [`pfh_counts_in`] compiled for AVX2 (the same operations: Rust contracts no multiply-add).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pfh_counts_avx2(c: &Columns, i: usize, bins: &mut [u8], counts: &mut [u32; PFH_BINS + 1]) {
    pfh_counts_in(c, i, bins, counts)
}

/// [`pfh_counts_in`] compiled for AVX-512 (eight pairs at once where AVX2 does four; the same
/// operations, so the same bins).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl")]
unsafe fn pfh_counts_avx512(c: &Columns, i: usize, bins: &mut [u8], counts: &mut [u32; PFH_BINS + 1]) {
    pfh_counts_in(c, i, bins, counts)
}

/// Point `i`'s PFH from the columns of all the points: [`point_pfh`]'s histogram, bit for bit.
fn pfh_of(c: &Columns, i: usize, bins: &mut [u8]) -> Vec<f64> {
    let mut counts = [0u32; PFH_BINS + 1];
    #[cfg(target_arch = "x86_64")]
    match crate::cpu::width() {
        // SAFETY: the CPU has AVX-512 F, BW and VL (checked at run time).
        crate::cpu::Width::Avx512 => unsafe { pfh_counts_avx512(c, i, bins, &mut counts) },
        // SAFETY: the CPU has AVX2 (checked at run time).
        crate::cpu::Width::Avx2 => unsafe { pfh_counts_avx2(c, i, bins, &mut counts) },
        crate::cpu::Width::Portable => pfh_counts_in(c, i, bins, &mut counts),
    }
    #[cfg(not(target_arch = "x86_64"))]
    pfh_counts_in(c, i, bins, &mut counts);
    // Counts are whole numbers: as f64 they equal point_pfh's sums of 1.0.
    let mut h: Vec<f64> = counts[..PFH_BINS].iter().map(|&k| k as f64).collect();
    if bins.len() > 1 {
        h.iter_mut().for_each(|x| *x /= (bins.len() - 1) as f64);
    }
    h
}

/// The mean and the standard deviation of every point's PFH (250 numbers).
pub fn pfh(points: &[IbsPoint]) -> Vec<f64> {
    use rayon::prelude::*;
    if points.len() < 2 {
        return vec![0.0; 2 * PFH_BINS];
    }
    let columns = Columns::new(points);
    let all: Vec<Vec<f64>> = (0..points.len())
        .into_par_iter()
        .map_init(|| vec![0u8; points.len()], |bins, i| pfh_of(&columns, i, bins))
        .collect();
    let n = all.len() as f64;
    let mean: Vec<f64> = (0..PFH_BINS).map(|b| all.iter().map(|h| h[b]).sum::<f64>() / n).collect();
    let sd: Vec<f64> =
        (0..PFH_BINS).map(|b| (all.iter().map(|h| (h[b] - mean[b]).powi(2)).sum::<f64>() / n).sqrt()).collect();
    mean.into_iter().chain(sd).collect()
}

/// 10 bins of the angle between each point's normal and `up`, 0 to 180 degrees, summing to 1.
pub fn direction_histogram(points: &[IbsPoint], up: &Vector3<f64>) -> Vec<f64> {
    let up = up.try_normalize(1e-300).unwrap_or_else(Vector3::z);
    histogram(points.iter().map(|p| p.normal.dot(&up).clamp(-1.0, 1.0).acos() / std::f64::consts::PI))
}

/// 10 bins of each point's distance to its central-object sample, 0 to `max`, summing to 1.
pub fn distance_histogram(points: &[IbsPoint], max: f64) -> Vec<f64> {
    histogram(points.iter().map(|p| (p.position - p.site).norm() / max))
}

/// A normalised 10-bin histogram of values in [0, 1] (larger ones in the last bin).
fn histogram(fractions: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut h = vec![0.0; BINS];
    let mut n = 0.0;
    for f in fractions {
        h[((f * BINS as f64).max(0.0) as usize).min(BINS - 1)] += 1.0;
        n += 1.0;
    }
    if n > 0.0 {
        h.iter_mut().for_each(|x| *x /= n);
    }
    h
}

/// The Betti numbers of a triangle complex: b0 components; b1 from the Euler characteristic
/// V - E + F = b0 - b1 + (closed components) (vertices and edges counted as the triangles use
/// them); b2 the closed components, counting those with at most [`SMALL_HOLE_EDGES`] boundary
/// edges as closed (the reference code's rule for small holes).
pub fn betti_numbers(triangles: &[[u32; 3]]) -> [usize; 3] {
    // Dense arrays over the vertex indices and a sorted edge list: an IBS of 10^4 samples has
    // 10^5 edges, which a hash map per edge and vertex made the descriptor's costliest part.
    let n = triangles.iter().flatten().map(|&v| v as usize + 1).max().unwrap_or(0);
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(parent: &mut [u32], v: u32) -> u32 {
        let mut r = v;
        while parent[r as usize] != r {
            r = parent[r as usize];
        }
        let mut x = v;
        while x != r {
            let next = parent[x as usize];
            parent[x as usize] = r;
            x = next;
        }
        r
    }
    let mut used = vec![false; n];
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(3 * triangles.len());
    for t in triangles {
        for v in t {
            used[*v as usize] = true;
        }
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            edges.push((a.min(b), a.max(b)));
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                parent[ra.max(rb) as usize] = ra.min(rb);
            }
        }
    }
    edges.sort_unstable();
    // Open (boundary) edges per component root; usize::MAX marks a vertex that is no root.
    let mut open = vec![usize::MAX; n];
    let mut vertices = 0usize;
    for v in 0..n as u32 {
        if used[v as usize] {
            vertices += 1;
            let r = find(&mut parent, v);
            if open[r as usize] == usize::MAX {
                open[r as usize] = 0;
            }
        }
    }
    let mut distinct = 0usize;
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        distinct += 1;
        if j - i == 1 {
            let r = find(&mut parent, edges[i].0);
            open[r as usize] += 1;
        }
        i = j;
    }
    let components: Vec<usize> = open.into_iter().filter(|&o| o != usize::MAX).collect();
    let b0 = components.len();
    let closed = components.iter().filter(|&&o| o == 0).count();
    let chi = vertices as i64 - distinct as i64 + triangles.len() as i64;
    let b1 = (b0 as i64 + closed as i64 - chi).max(0) as usize;
    // Shells with a few open edges count as closed too (the reference code's small holes).
    let b2 = components.iter().filter(|&&o| o <= SMALL_HOLE_EDGES).count();
    [b0, b1, b2]
}

/// The descriptor of `ibs`, built from `central` (the anchor's samples) and `other` (the other
/// object's); `up` the central object's up axis; the points drawn from `rng`.
pub fn descriptor(
    ibs: &Ibs,
    central: &[Point3<f64>],
    other: &[Point3<f64>],
    up: &Vector3<f64>,
    rng: &mut (impl Rng + Send),
) -> Descriptor {
    let bounds = |s: &[Point3<f64>]| crate::geometry::bounding_box(s);
    let both: Vec<Point3<f64>> = central.iter().chain(other).copied().collect();
    let diagonal = bounds(&both).map(|(lo, hi)| (hi - lo).norm()).unwrap_or(1.0);
    // The Betti numbers (a sequential pass over the edges) beside the rest.
    let ((pfh, direction, distance), betti) = rayon::join(
        || {
            // The scene is the two objects: its diagonal sets both the weights' and the
            // distances' scale.
            let weights = triangle_weights(ibs, central, other, diagonal);
            let many = sample_points(ibs, central, &weights, HISTOGRAM_POINTS, rng);
            let few = sample_points(ibs, central, &weights, PFH_POINTS, rng);
            (pfh(&few), direction_histogram(&many, up), distance_histogram(&many, diagonal / 8.0))
        },
        || betti_numbers(&ibs.triangles),
    );
    Descriptor { pfh, direction, distance, betti }
}

/// Half the L1 distance of two histograms (0 to 1 for histograms summing to 1).
fn half_l1(a: &[f64], b: &[f64]) -> f64 {
    0.5 * a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>()
}

/// The distance of two descriptors (see the module's documentation): 0 for the same
/// interaction, about 1 at most; with `topology`, 1 when their b1 or b2 differ (the reference
/// code's `useTopo` option).
pub fn difference(a: &Descriptor, b: &Descriptor, topology: bool) -> f64 {
    if topology && a.betti[1..] != b.betti[1..] {
        return 1.0;
    }
    // The PFH's 250 numbers (mean and deviations) as one vector, as that code compares them.
    WEIGHTS[0] * half_l1(&a.pfh, &b.pfh)
        + WEIGHTS[1] * half_l1(&a.direction, &b.direction)
        + WEIGHTS[2] * half_l1(&a.distance, &b.distance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interface::compute_ibs;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    /// The Betti numbers as first written (hash maps per vertex and edge): the reference the
    /// dense version is checked against.
    fn betti_by_hash_maps(triangles: &[[u32; 3]]) -> [usize; 3] {
        use std::collections::HashMap;
        let mut parent: HashMap<u32, u32> = HashMap::new();
        fn find(parent: &mut HashMap<u32, u32>, v: u32) -> u32 {
            let mut r = v;
            while let Some(&p) = parent.get(&r).filter(|&&p| p != r) {
                r = p;
            }
            let mut x = v;
            while x != r {
                let next = parent[&x];
                parent.insert(x, r);
                x = next;
            }
            r
        }
        let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
        for t in triangles {
            for v in t {
                parent.entry(*v).or_insert(*v);
            }
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                if ra != rb {
                    parent.insert(ra.max(rb), ra.min(rb));
                }
            }
        }
        let vertices: Vec<u32> = parent.keys().copied().collect();
        let mut boundary: HashMap<u32, usize> = HashMap::new();
        for v in &vertices {
            let r = find(&mut parent, *v);
            boundary.entry(r).or_default();
        }
        for (&(a, _), &uses) in &edges {
            if uses == 1 {
                let r = find(&mut parent, a);
                *boundary.entry(r).or_default() += 1;
            }
        }
        let b0 = boundary.len();
        let closed = boundary.values().filter(|&&open| open == 0).count();
        let chi = vertices.len() as i64 - edges.len() as i64 + triangles.len() as i64;
        let b1 = (b0 as i64 + closed as i64 - chi).max(0) as usize;
        // Shells with a few open edges count as closed too (the reference code's small holes).
        let b2 = boundary.values().filter(|&&open| open <= SMALL_HOLE_EDGES).count();
        [b0, b1, b2]
    }

    #[test]
    fn betti_numbers_of_known_complexes() {
        // A tetrahedron's surface: one closed shell.
        assert_eq!(betti_numbers(&[[0, 1, 2], [0, 3, 1], [1, 3, 2], [0, 2, 3]]), [1, 0, 1]);
        // Two separate triangles; each has 3 open edges, so the reference code's small-hole rule
        // counts each as a shell too.
        assert_eq!(betti_numbers(&[[0, 1, 2], [3, 4, 5]]), [2, 0, 2]);
        // An annulus of 8 triangles between a square of 4 vertices and one of 4 around it: one
        // loop; its boundary has 8 edges (at most 10), so it also counts as a shell, as in the
        // reference code, and a ring of 16 boundary edges does not.
        let ring = |n: u32| -> Vec<[u32; 3]> {
            (0..n).flat_map(|i| [[i, (i + 1) % n, n + i], [(i + 1) % n, n + (i + 1) % n, n + i]]).collect()
        };
        assert_eq!(betti_numbers(&ring(4)), [1, 1, 1]);
        assert_eq!(betti_numbers(&ring(8)), [1, 1, 0]);
        // A 3 x 3 torus: V 9, E 27, F 18, chi 0: one component, two loops, one shell.
        let torus: Vec<[u32; 3]> = (0..3u32)
            .flat_map(|i| {
                (0..3u32).flat_map(move |j| {
                    let v = |a: u32, b: u32| (a % 3) * 3 + (b % 3);
                    [[v(i, j), v(i + 1, j), v(i + 1, j + 1)], [v(i, j), v(i + 1, j + 1), v(i, j + 1)]]
                })
            })
            .collect();
        assert_eq!(betti_numbers(&torus), [1, 2, 1]);
    }

    #[test]
    fn betti_numbers_equal_those_of_hash_maps() {
        // A real IBS (two spheres' samples), and random triangle soups over sparse vertex
        // indices (isolated indices, repeated triangles, edges used three times).
        let (a, b) = scene(0.065, &nalgebra::Isometry3::identity());
        let ibs = compute_ibs(&a, &b).unwrap();
        assert_eq!(betti_numbers(&ibs.triangles), betti_by_hash_maps(&ibs.triangles));
        let mut rng = crate::sampling::rng(7, 3);
        for round in 0..200 {
            let (vertices, count) = (rng.random_range(3..60u32), rng.random_range(0..120usize));
            let triangles: Vec<[u32; 3]> = (0..count)
                .map(|_| [0; 3].map(|_| rng.random_range(0..vertices) * 3 + round % 3))
                .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
                .collect();
            assert_eq!(betti_numbers(&triangles), betti_by_hash_maps(&triangles), "{triangles:?}");
        }
        assert_eq!(betti_numbers(&[]), [0, 0, 0]);
    }

    #[test]
    fn the_columns_pfh_equals_point_pfh_bit_for_bit() {
        // Points drawn on a real IBS (two spheres), with a repeated point and one on another's
        // normal line (pairs point_pfh skips), and random unit normals at random places.
        let (a, b) = scene(0.065, &nalgebra::Isometry3::identity());
        let ibs = compute_ibs(&a, &b).unwrap();
        let w = triangle_weights(&ibs, &a, &b, 0.2);
        let mut rng = crate::sampling::rng(4, 2);
        let mut points = sample_points(&ibs, &a, &w, 300, &mut rng);
        points.push(points[0]);
        points.push(IbsPoint { position: points[1].position + points[1].normal * 0.01, ..points[1] });
        for _ in 0..200 {
            let mut v = || rng.random::<f64>() - 0.5;
            let normal = Vector3::new(v(), v(), v()).normalize();
            points.push(IbsPoint { position: p(v(), v(), v()), normal, site: p(0.0, 0.0, 0.0) });
        }
        let columns = Columns::new(&points);
        let mut bins = vec![0u8; points.len()];
        for i in 0..points.len() {
            let fast = pfh_of(&columns, i, &mut bins);
            let plain = point_pfh(&points, i);
            assert!(fast.iter().zip(&plain).all(|(x, y)| x.to_bits() == y.to_bits()), "point {i}");
            // Every build this CPU runs gives the portable build's bins, pair by pair.
            #[cfg(target_arch = "x86_64")]
            {
                let mut portable = [0u32; PFH_BINS + 1];
                pfh_counts_in(&columns, i, &mut bins, &mut portable);
                let pairs = bins.clone();
                let mut counts = [0u32; PFH_BINS + 1];
                if crate::cpu::has_avx2() {
                    bins.fill(u8::MAX);
                    // SAFETY: the CPU has AVX2.
                    unsafe { pfh_counts_avx2(&columns, i, &mut bins, &mut counts) };
                    assert_eq!((counts, &bins), (portable, &pairs), "AVX2, point {i}");
                }
                if crate::cpu::has_avx512() {
                    bins.fill(u8::MAX);
                    counts = [0u32; PFH_BINS + 1];
                    // SAFETY: the CPU has AVX-512 F, BW and VL.
                    unsafe { pfh_counts_avx512(&columns, i, &mut bins, &mut counts) };
                    assert_eq!((counts, &bins), (portable, &pairs), "AVX-512, point {i}");
                }
            }
        }
        let all: Vec<Vec<f64>> = (0..points.len()).map(|i| point_pfh(&points, i)).collect();
        let n = all.len() as f64;
        let mean: Vec<f64> = (0..PFH_BINS).map(|b| all.iter().map(|h| h[b]).sum::<f64>() / n).collect();
        assert_eq!(pfh(&points)[..PFH_BINS], mean[..]);
    }

    /// One IBS triangle in the plane z = 0 bisecting the samples (0, 0, -h) and (0, 0, h).
    fn one_triangle(h: f64) -> (Ibs, Vec<Point3<f64>>, Vec<Point3<f64>>) {
        let ibs = Ibs {
            vertices: vec![p(0.0, 0.0, 0.0), p(0.03, 0.0, 0.0), p(0.0, 0.03, 0.0)],
            triangles: vec![[0, 1, 2]],
            pairs: vec![[0, 0]],
            ..Default::default()
        };
        (ibs, vec![p(0.0, 0.0, -h)], vec![p(0.0, 0.0, h)])
    }

    #[test]
    fn triangle_weight_is_area_times_distance_and_angle_weights() {
        let (ibs, a, b) = one_triangle(0.01);
        let diagonal = 0.2;
        let w = triangle_weights(&ibs, &a, &b, diagonal)[0];
        // Brute force: the centroid (0.01, 0.01, 0), the direction to b, the normal +z.
        let c = p(0.01, 0.01, 0.0);
        let d = b[0] - c;
        let angle = (d.z / d.norm()).acos();
        let expected =
            0.5 * 0.03 * 0.03 * (1.0 - d.norm() / 0.1).powi(20) * (1.0 - angle / (std::f64::consts::PI / 3.0));
        assert!((w - expected).abs() <= 1e-15 * expected.max(1.0), "{w} vs {expected}");
    }

    #[test]
    fn theta_bins_equal_those_of_atan2() {
        let width = std::f64::consts::PI / 5.0;
        let edges = [width.cos(), (2.0 * width).cos(), (3.0 * width).cos(), (4.0 * width).cos()];
        let by_atan2 = |s: f64, c: f64| {
            let mut theta = s.atan2(c);
            if theta < 0.0 {
                theta += 2.0 * std::f64::consts::PI;
            }
            ((theta / (2.0 * width)) as usize).min(4)
        };
        for k in 0..10_000 {
            // Angles all round, away from the bins' edges by more than rounding.
            let a = (k as f64 + 0.37) / 10_000.0 * 2.0 * std::f64::consts::PI;
            let (s, c) = (a.sin() * 0.7, a.cos() * 0.7);
            assert_eq!(theta_bin(s, c, &edges), by_atan2(s, c), "angle {a}");
        }
        for (s, c) in [(0.0, 1.0), (-0.0, 1.0), (0.0, -1.0), (-0.0, -1.0), (1.0, 0.0), (-1.0, 0.0)] {
            assert_eq!(theta_bin(s, c, &edges), by_atan2(s, c), "({s}, {c})");
        }
    }

    #[test]
    fn pfh_of_two_points_by_hand() {
        // Two points along x, both normals +z: phi = 90 deg (bin 2), alpha = angle(n2, v) with
        // v = (p2 - p1) x n1 = -y: 90 deg (bin 2); theta: n2 in the (w, u) plane is u, at 0
        // (bin 0): the bin 2*25 + 0*5 + 2 = 52, for each of the two points.
        let n = Vector3::z();
        let pts = [
            IbsPoint { position: p(0.0, 0.0, 0.0), normal: n, site: p(0.0, 0.0, -1.0) },
            IbsPoint { position: p(1.0, 0.0, 0.0), normal: n, site: p(1.0, 0.0, -1.0) },
        ];
        for i in 0..2 {
            let h = point_pfh(&pts, i);
            assert_eq!(h[52], 1.0, "point {i}: {:?}", h.iter().position(|&x| x > 0.0));
            assert_eq!(h.iter().sum::<f64>(), 1.0);
        }
        let d = pfh(&pts);
        assert_eq!((d[52], d[PFH_BINS + 52]), (1.0, 0.0));
    }

    #[test]
    fn samples_follow_the_weights_and_lie_on_their_triangles() {
        let ibs = Ibs {
            vertices: vec![p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(0.0, 1.0, 0.0), p(0.0, 0.0, 1.0)],
            triangles: vec![[0, 1, 2], [0, 1, 3]],
            pairs: vec![[0, 0], [0, 0]],
            ..Default::default()
        };
        let central = [p(0.2, 0.2, -1.0)];
        let mut rng = crate::sampling::rng(3, 9);
        let pts = sample_points(&ibs, &central, &[1.0, 3.0], 20000, &mut rng);
        let on_first = pts.iter().filter(|q| q.position.z.abs() < 1e-15).count() as f64 / pts.len() as f64;
        assert!((on_first - 0.25).abs() < 0.02, "{on_first}");
        for q in &pts {
            assert!(q.position.coords.iter().all(|c| *c >= -1e-12) && q.position.coords.sum() <= 1.0 + 1e-12);
            assert!((q.normal.norm() - 1.0).abs() < 1e-12);
        }
        assert!(sample_points(&ibs, &central, &[0.0, 0.0], 10, &mut rng).is_empty());
    }

    /// Samples of two spheres of radius r, their centres `gap` apart along x, moved by `m`.
    fn scene(gap: f64, m: &nalgebra::Isometry3<f64>) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
        let sphere = |c: Vector3<f64>, seed: u64| -> Vec<Point3<f64>> {
            let s = crate::builtin::sphere(0.03, 24, 48);
            let mut rng = crate::sampling::rng(seed, 1);
            crate::sampling::sample_surface(&s, 800, &mut rng).points.into_iter().map(|q| m * (q + c)).collect()
        };
        (sphere(Vector3::zeros(), 1), sphere(Vector3::new(gap, 0.0, 0.0), 2))
    }

    /// The descriptor of the scene moved by `m`, computed as the scorer does: in the central
    /// object's frame (the world mapped back by m^-1, with its rounding), its up axis +z there.
    fn descriptor_of(gap: f64, m: &nalgebra::Isometry3<f64>) -> Descriptor {
        let (a, b) = scene(gap, m);
        let back =
            |v: Vec<Point3<f64>>| -> Vec<Point3<f64>> { v.iter().map(|q| m.inverse_transform_point(q)).collect() };
        let (a, b) = (back(a), back(b));
        let ibs = compute_ibs(&a, &b).unwrap();
        descriptor(&ibs, &a, &b, &(m.inverse() * (m.rotation * Vector3::z())), &mut crate::sampling::rng(5, 11))
    }

    #[test]
    fn the_same_interaction_turned_and_moved_differs_little_from_itself() {
        let id = nalgebra::Isometry3::identity();
        let near = descriptor_of(0.065, &id);
        assert_eq!(difference(&near, &near, true), 0.0);
        let axis = nalgebra::Unit::new_normalize(Vector3::new(0.3, -1.0, 0.4));
        let moved = nalgebra::Isometry3::from_parts(
            Vector3::new(0.4, -0.2, 1.1).into(),
            nalgebra::UnitQuaternion::from_axis_angle(&axis, 1.1),
        );
        let turned = descriptor_of(0.065, &moved);
        let far = descriptor_of(0.12, &id);
        let (same, different) = (difference(&near, &turned, true), difference(&near, &far, true));
        eprintln!("IBS difference [15]: turned and moved {same:.3e}, far apart {different:.3}");
        assert!(different > 0.05, "two spheres touching and far apart differ by {different}");
        assert!(same < 0.01 * different, "turned and moved: {same}, against {different}");
    }
}
