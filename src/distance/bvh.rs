//! An 8-wide bounding volume hierarchy over a mesh's triangles, for the nearest triangle to a
//! point (d(p, O) of section 3.1, the query the optimisers make about a million times a run).
//!
//! Why not parry's binary BVH for this query: a warm-started search (the bound is the distance
//! to the triangle found at the previous iteration) still walks ~50 binary nodes for a point on
//! the surface and ~200 for a point 5 cm away, one box at a time. Here a node holds its eight
//! children's boxes as f32 arrays, tested together (the compiler vectorises the loop), the tree
//! is 5 levels deep for 16k triangles, and a leaf's triangles lie side by side in memory:
//! `cargo bench --bench nearest` measures both on the same warm-started queries.
//!
//! At the two lowest levels each child also has an oriented box, aligned with the normal of its
//! triangle or leaf patch (see [`OrientedBoxes`]), and a child is opened only when both its
//! boxes come within the best distance: for a point centimetres from a scan this opens about 6
//! leaves instead of 15 (RINA on the YCB mug against the banana: 40 % less time).
//!
//! Exactness: boxes are f32 (shifted to the mesh's centre), so a box's distance is compared with
//! the best distance plus a slack far above f32 rounding; the triangles themselves are measured
//! in f64. The triangle returned is therefore the true nearest one (ties to the first found in a
//! fixed traversal order), as a brute-force search over every triangle would find it.
//!
//! Layout: triangles are ordered by a median split along the longest axis of their centroids,
//! at sizes that are multiples of powers of 8, so that runs of 8 (then 64, 512...) consecutive
//! triangles are subtrees; nodes are appended level by level from the leaves, so a refit (same
//! triangles, moved vertices) is one pass over the nodes in order.
//!
//! The build's passes (the splits' halves, each level's nodes, the oriented boxes) run in
//! parallel on a large mesh, each writing its own part in order: the same hierarchy on any
//! thread count.

use super::PAR_CHUNK;
use crate::geometry::point_triangle::closest_point_on_triangle;
use crate::geometry::{Point3, Vector3};
use crate::mesh::Mesh;
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::math::Vector as PVec;
use rayon::prelude::*;

const WIDTH: usize = 8;
/// Deep enough for 8^9 triangles: each level pushes at most WIDTH - 1 siblings.
const STACK: usize = 64;

/// One node: the boxes of up to eight children (triangles in a leaf node, nodes otherwise).
#[derive(Clone, Debug, PartialEq)]
struct Node {
    lo: [[f32; WIDTH]; 3],
    hi: [[f32; WIDTH]; 3],
    child: [u32; WIDTH],
    count: u8,
    leaf: bool,
}

/// Oriented boxes of a node's eight children, a second lower bound beside their axis-aligned
/// boxes, kept for the two lowest levels: a leaf node's triangles and the leaves below the node
/// above. A triangle, or a leaf's patch of eight, is nearly flat; its axis-aligned box is as
/// thick as it is wide where the surface is tilted, so a point centimetres away comes within the
/// best distance of the boxes of a dozen leaves to the side of its nearest point. A box aligned
/// with the normal is as thin as the patch is curved (a triangle's: flat), and most of those
/// leaves and triangles are never opened.
#[derive(Clone, Debug, PartialEq)]
struct OrientedBoxes {
    centre: [[f32; WIDTH]; 3],
    /// `axis[j][k]`: component k of box axis j (orthonormal axes).
    axis: [[[f32; WIDTH]; 3]; 3],
    half: [[f32; WIDTH]; 3],
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    pub triangle: u32,
    pub point: Point3<f64>,
    pub barycentric: [f64; 3],
    pub distance_squared: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TriangleBvh {
    origin: Vector3<f64>,
    /// The mesh's extent, which scales the comparison slack.
    extent: f64,
    nodes: Vec<Node>,
    /// The oriented boxes of the children of node n, `oriented[n]`, for the leaf nodes and the
    /// level above them (they come first in `nodes`).
    oriented: Vec<OrientedBoxes>,
    /// The triangles in leaf order (a leaf node's children are positions here), their corners
    /// copied beside them so that a leaf's triangles are adjacent in memory.
    order: Vec<u32>,
    /// The inverse of `order`: a triangle's leaf position.
    position: Vec<u32>,
    corners: Vec<[Point3<f64>; 3]>,
}

impl TriangleBvh {
    /// Builds the hierarchy over `mesh`'s triangles (at least one).
    pub fn new(mesh: &Mesh) -> Self {
        Self::new_until(mesh, &|| false).expect("never stopped")
    }

    /// [`Self::new`], asking `stop` between the passes of the build (each well under a second
    /// on a 4M-triangle scan): true gives up (`None`).
    pub fn new_until(mesh: &Mesh, stop: &(dyn Fn() -> bool + Sync)) -> Option<Self> {
        let (lo, hi) = mesh.bounds().unwrap_or_default();
        let origin = (lo.coords + hi.coords) * 0.5;
        let centroids: Vec<Point3<f64>> = (0..mesh.triangles.len())
            .into_par_iter()
            .with_min_len(PAR_CHUNK)
            .map(|t| {
                let [a, b, c] = mesh.corners(t);
                Point3::from((a.coords + b.coords + c.coords) / 3.0)
            })
            .collect();
        let mut order: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
        if stop() {
            return None;
        }
        aligned_median_split(&mut order, &centroids);
        if stop() {
            return None;
        }
        let corners = order.par_iter().with_min_len(PAR_CHUNK).map(|&t| mesh.corners(t as usize)).collect();
        let mut position = vec![0; order.len()];
        for (k, &t) in order.iter().enumerate() {
            position[t as usize] = k as u32;
        }
        let mut bvh =
            Self { origin, extent: (hi - lo).max(), nodes: Vec::new(), oriented: Vec::new(), order, position, corners };
        bvh.build_levels();
        if stop() {
            return None;
        }
        bvh.fit_oriented_boxes();
        Some(bvh)
    }

    /// Appends the leaf nodes (runs of 8 triangles in leaf order), then each level above, up to
    /// one root (the last node).
    fn build_levels(&mut self) {
        let mut items: Vec<(u32, Aabb)> = (0..self.order.len() as u32)
            .into_par_iter()
            .with_min_len(PAR_CHUNK)
            .map(|k| (k, self.triangle_box(k)))
            .collect();
        let mut leaf = true;
        loop {
            // A level's nodes each on their own, appended in order.
            let level: Vec<(Node, Aabb)> = items
                .par_chunks(WIDTH)
                .with_min_len(PAR_CHUNK / WIDTH)
                .map(|chunk| {
                    let mut node = Node {
                        lo: [[f32::INFINITY; WIDTH]; 3],
                        hi: [[f32::NEG_INFINITY; WIDTH]; 3],
                        child: [u32::MAX; WIDTH],
                        count: chunk.len() as u8,
                        leaf,
                    };
                    let mut union = Aabb::new_invalid();
                    for (i, (id, b)) in chunk.iter().enumerate() {
                        node.child[i] = *id;
                        set_slot(&mut node, i, b);
                        union.merge(b);
                    }
                    (node, union)
                })
                .collect();
            let first = self.nodes.len() as u32;
            let next: Vec<(u32, Aabb)> = level.iter().enumerate().map(|(k, (_, b))| (first + k as u32, *b)).collect();
            self.nodes.extend(level.into_iter().map(|(node, _)| node));
            leaf = false;
            if next.len() <= 1 {
                return;
            }
            items = next;
        }
    }

    /// The oriented boxes of the children of the leaf nodes (triangles) and of the level above
    /// them (leaves), which come first in `nodes`.
    fn fit_oriented_boxes(&mut self) {
        let leaves = self.order.len().div_ceil(WIDTH);
        let above = if leaves > 1 { leaves.div_ceil(WIDTH) } else { 0 };
        let origin = self.origin;
        let corners_of = |triangles: &[u32]| -> Vec<Vector3<f64>> {
            triangles.iter().flat_map(|&t| self.corners[t as usize].map(|p| p.coords - origin)).collect()
        };
        self.oriented = self.nodes[..leaves + above]
            .par_iter()
            .with_min_len(PAR_CHUNK / WIDTH)
            .map(|node| {
                let mut b = OrientedBoxes {
                    centre: [[0.0; WIDTH]; 3],
                    axis: [[[0.0; WIDTH]; 3]; 3],
                    half: [[f32::INFINITY; WIDTH]; 3],
                };
                for (i, &c) in node.child[..node.count as usize].iter().enumerate() {
                    let corners = if node.leaf {
                        corners_of(&[c])
                    } else {
                        let leaf = &self.nodes[c as usize];
                        corners_of(&leaf.child[..leaf.count as usize])
                    };
                    let (centre, axes, half) = oriented_box(&corners);
                    for k in 0..3 {
                        b.centre[k][i] = centre[k] as f32;
                        for (j, axis) in axes.iter().enumerate() {
                            b.axis[j][k][i] = axis[k] as f32;
                        }
                        // Rounded up past the f32 rounding of the centre, the axes and the point.
                        b.half[k][i] = (half[k] * (1.0 + 1e-6) + 1e-6 * (1.0 + self.extent)) as f32;
                    }
                }
                b
            })
            .collect();
    }

    /// The box of the triangle at leaf position `k`.
    fn triangle_box(&self, k: u32) -> Aabb {
        Aabb::from_points(self.corners[k as usize].iter().map(|p| to_parry(&(p.coords - self.origin))))
    }

    /// Moves the boxes to the mesh's current vertices (same triangles as at the build): one
    /// pass, children before parents. The origin stays, so the slack keeps covering f32
    /// rounding as long as the mesh stays within a few times its size of where it was built.
    /// The oriented boxes are dropped: fitting them costs more than a deforming hand's few
    /// queries between refits save (the axis-aligned boxes alone bound the search).
    pub fn refit(&mut self, mesh: &Mesh) {
        for (k, &t) in self.order.iter().enumerate() {
            self.corners[k] = mesh.corners(t as usize);
        }
        for n in 0..self.nodes.len() {
            for i in 0..self.nodes[n].count as usize {
                let id = self.nodes[n].child[i];
                let b = if self.nodes[n].leaf { self.triangle_box(id) } else { self.node_box(id as usize) };
                set_slot(&mut self.nodes[n], i, &b);
            }
        }
        self.oriented.clear();
    }

    fn node_box(&self, n: usize) -> Aabb {
        let node = &self.nodes[n];
        let mut b = Aabb::new_invalid();
        for i in 0..node.count as usize {
            b.merge(&Aabb::new(
                PVec::new(node.lo[0][i], node.lo[1][i], node.lo[2][i]),
                PVec::new(node.hi[0][i], node.hi[1][i], node.hi[2][i]),
            ));
        }
        b
    }

    /// The nearest triangle (its index in the mesh this hierarchy was built or refitted on) to
    /// `p`. With `hint` (a triangle index, typically the answer for the same point at the previous
    /// iteration), the search starts bounded by the distance to it, which prunes almost
    /// everything when the point has moved little; the answer is the same either way.
    pub fn nearest(&self, p: &Point3<f64>, hint: Option<u32>) -> Nearest {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::width() >= crate::cpu::Width::Avx2 {
            // SAFETY: the CPU has AVX2 (checked at run time).
            return unsafe { self.nearest_avx2(p, hint) };
        }
        self.nearest_in(p, hint)
    }

    /// [`Self::nearest`] compiled for AVX2: the eight boxes of a node in one 256-bit register
    /// instead of two SSE ones. The same operations in the same order (Rust contracts no
    /// multiply-add), so the same answer bit for bit on any CPU.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn nearest_avx2(&self, p: &Point3<f64>, hint: Option<u32>) -> Nearest {
        self.nearest_in(p, hint)
    }

    #[inline(always)]
    fn nearest_in(&self, p: &Point3<f64>, hint: Option<u32>) -> Nearest {
        // Triangles are known by their leaf position k here, by self.order[k] outside.
        // The closest point on the triangle at leaf position k, its barycentric coordinates and
        // squared distance (kept for the best, so the winner is not measured twice).
        let measure = |k: u32| {
            let [a, b, c] = &self.corners[k as usize];
            let (point, barycentric) = closest_point_on_triangle(p, a, b, c);
            (point, barycentric, (p - point).norm_squared())
        };
        let start = hint.and_then(|t| self.position.get(t as usize).copied());
        let (mut best_d2, mut best) = (f64::INFINITY, u32::MAX);
        let (mut best_point, mut best_barycentric) = (*p, [1.0, 0.0, 0.0]);
        if let Some(k) = start {
            (best_point, best_barycentric, best_d2) = measure(k);
            best = k;
        }
        if !self.nodes.is_empty() {
            let local = p.coords - self.origin;
            let x = [local.x as f32, local.y as f32, local.z as f32];
            // Far above the f32 rounding of the boxes and of the shifted point.
            let slack = 1e-6 * (1.0 + self.extent + local.norm());
            let limit = |d2: f64| if d2.is_finite() { (d2.sqrt() + slack).powi(2) } else { f64::INFINITY };
            let mut bound = limit(best_d2);
            let mut stack = [(0f32, 0u32); STACK];
            stack[0] = (0.0, self.nodes.len() as u32 - 1);
            let mut top = 1;
            while top > 0 {
                top -= 1;
                let (lower, id) = stack[top];
                if lower as f64 > bound {
                    continue;
                }
                let node = &self.nodes[id as usize];
                let d2 = box_distances_squared(node, &x);
                // At the two lowest levels a child is opened only if its oriented box also
                // comes within the bound.
                let d2 = match self.oriented.get(id as usize) {
                    Some(b) => {
                        let e2 = oriented_distances_squared(b, &x);
                        std::array::from_fn(|i| d2[i].max(e2[i]))
                    }
                    None => d2,
                };
                let children = d2.iter().zip(&node.child).take(node.count as usize);
                if node.leaf {
                    for (&d, &t) in children {
                        if d as f64 <= bound {
                            let (point, barycentric, e) = measure(t);
                            if e < best_d2 {
                                (best_d2, best, best_point, best_barycentric) = (e, t, point, barycentric);
                                bound = limit(best_d2);
                            }
                        }
                    }
                } else {
                    // The nearest open child goes on top, to be searched first (a full sort
                    // costs more than it saves).
                    let mut open = [(0f32, 0u32); WIDTH];
                    let mut k = 0;
                    for (&d, &c) in children {
                        if d as f64 <= bound {
                            open[k] = (d, c);
                            k += 1;
                        }
                    }
                    if let Some(m) = (0..k).min_by(|&a, &b| open[a].0.total_cmp(&open[b].0)) {
                        open.swap(m, k - 1);
                    }
                    stack[top..top + k].copy_from_slice(&open[..k]);
                    top += k;
                }
            }
        }
        // A point whose distance to every triangle is NaN or overflows (a NaN or huge
        // coordinate) beat none of them: it gets the first, so that the triangle is always one
        // of the mesh's, and keeps its infinite distance, which tells that it was out of reach.
        if best == u32::MAX && !self.corners.is_empty() {
            (best_point, best_barycentric, _) = measure(0);
            best = 0;
        }
        // No triangles: nothing is nearer than infinity (u32::MAX, the point itself).
        let triangle = self.order.get(best as usize).copied().unwrap_or(u32::MAX);
        Nearest { triangle, point: best_point, barycentric: best_barycentric, distance_squared: best_d2 }
    }
}

/// Squared distances from `x` to a node's eight child boxes (0 inside a box).
#[inline(always)]
fn box_distances_squared(node: &Node, x: &[f32; 3]) -> [f32; WIDTH] {
    let mut d2 = [0f32; WIDTH];
    for (k, xk) in x.iter().enumerate() {
        for ((d, lo), hi) in d2.iter_mut().zip(&node.lo[k]).zip(&node.hi[k]) {
            let e = (lo - xk).max(xk - hi).max(0.0);
            *d += e * e;
        }
    }
    d2
}

/// Squared distances from `x` to the eight oriented boxes (0 inside a box).
#[inline(always)]
fn oriented_distances_squared(b: &OrientedBoxes, x: &[f32; 3]) -> [f32; WIDTH] {
    let mut v = [[0f32; WIDTH]; 3];
    for k in 0..3 {
        for (vi, c) in v[k].iter_mut().zip(&b.centre[k]) {
            *vi = x[k] - c;
        }
    }
    let mut d2 = [0f32; WIDTH];
    for j in 0..3 {
        for i in 0..WIDTH {
            let along = b.axis[j][0][i] * v[0][i] + b.axis[j][1][i] * v[1][i] + b.axis[j][2][i] * v[2][i];
            let e = (along.abs() - b.half[j][i]).max(0.0);
            d2[i] += e * e;
        }
    }
    d2
}

/// A box holding `points` with its first axis along their patch's normal (the sum of the
/// normals of consecutive triangles' corners, which is the area-weighted normal for a leaf's
/// triangles), its second along their widest spread across it: its centre, orthonormal axes
/// and half extents. Any orthonormal axes give a valid box; these give a thin one.
fn oriented_box(points: &[Vector3<f64>]) -> (Vector3<f64>, [Vector3<f64>; 3], Vector3<f64>) {
    let normal: Vector3<f64> = points.chunks_exact(3).map(|t| (t[1] - t[0]).cross(&(t[2] - t[0]))).sum();
    let axes = match normal.try_normalize(1e-30) {
        Some(n) => {
            // The in-plane direction from the first point to the one farthest from it.
            let far = points.iter().map(|p| p - points[0]).max_by(|a, b| a.norm_squared().total_cmp(&b.norm_squared()));
            let u = far.map(|f| f - n * n.dot(&f)).and_then(|u| u.try_normalize(1e-30));
            let u =
                u.unwrap_or_else(|| n.cross(&if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() }).normalize());
            [n, u, n.cross(&u)]
        }
        None => [Vector3::x(), Vector3::y(), Vector3::z()],
    };
    let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    for p in points {
        let local = Vector3::new(axes[0].dot(p), axes[1].dot(p), axes[2].dot(p));
        lo = lo.inf(&local);
        hi = hi.sup(&local);
    }
    let mid = (lo + hi) * 0.5;
    (axes[0] * mid.x + axes[1] * mid.y + axes[2] * mid.z, axes, (hi - lo) * 0.5)
}

fn set_slot(node: &mut Node, i: usize, b: &Aabb) {
    for k in 0..3 {
        node.lo[k][i] = b.mins[k];
        node.hi[k][i] = b.maxs[k];
    }
}

/// Orders `ids` so that every run of 8^k consecutive entries (aligned) is spatially compact:
/// split at the median of the longest axis of the centroids, the split point rounded to a
/// multiple of the largest power of 8 below the count.
fn aligned_median_split(ids: &mut [u32], centroids: &[Point3<f64>]) {
    if ids.len() <= WIDTH {
        return;
    }
    let (mut lo, mut hi) = (Point3::from([f64::INFINITY; 3]), Point3::from([f64::NEG_INFINITY; 3]));
    for &i in ids.iter() {
        let c = &centroids[i as usize];
        lo = lo.inf(c);
        hi = hi.sup(c);
    }
    let axis = (hi - lo).imax();
    let mut unit = WIDTH;
    while unit * WIDTH < ids.len() {
        unit *= WIDTH;
    }
    let rounded = (ids.len() / 2 + unit / 2) / unit * unit;
    let mid = if rounded == 0 || rounded >= ids.len() { ids.len() / 2 } else { rounded };
    ids.select_nth_unstable_by(mid, |&a, &b| {
        centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]).then(a.cmp(&b))
    });
    let (left, right) = ids.split_at_mut(mid);
    // The halves are disjoint: split side by side when large (the same order on any thread count).
    if left.len() + right.len() >= PAR_CHUNK {
        rayon::join(|| aligned_median_split(left, centroids), || aligned_median_split(right, centroids));
    } else {
        aligned_median_split(left, centroids);
        aligned_median_split(right, centroids);
    }
}

fn to_parry(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x as f32, v.y as f32, v.z as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(mesh: &Mesh, p: &Point3<f64>) -> f64 {
        (0..mesh.triangles.len())
            .map(|t| {
                let [a, b, c] = mesh.corners(t);
                (p - closest_point_on_triangle(p, &a, &b, &c).0).norm_squared()
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// A point cloud around a mesh: near, far and inside, from a fixed sequence.
    fn probes(lo: Point3<f64>, hi: Point3<f64>, n: usize) -> Vec<Point3<f64>> {
        let size = hi - lo;
        (0..n)
            .map(|k| {
                let f = |m: f64| ((k as f64 * m).sin() * 0.5 + 0.5) * 1.6 - 0.3;
                Point3::new(lo.x + size.x * f(12.9898), lo.y + size.y * f(78.233), lo.z + size.z * f(37.719))
            })
            .collect()
    }

    #[test]
    fn nearest_equals_brute_force_cold_warm_and_after_refit() {
        let mut mesh = crate::builtin::sphere(0.05, 20, 40);
        for v in &mut mesh.vertices {
            v.x *= 1.0 + 0.5 * (v.z * 40.0).sin(); // not convex, several local minima
        }
        let mut bvh = TriangleBvh::new(&mesh);
        let (lo, hi) = mesh.bounds().unwrap();
        let points = probes(lo, hi, 600);
        let mut hint = None;
        for p in &points {
            let cold = bvh.nearest(p, None);
            let warm = bvh.nearest(p, hint);
            assert_eq!(cold.distance_squared, brute(&mesh, p), "cold");
            assert_eq!(warm.distance_squared, cold.distance_squared, "warm start changes nothing");
            hint = Some(warm.triangle);
        }
        // Deform (same triangles), refit, and check again.
        for v in &mut mesh.vertices {
            *v += Vector3::new(0.01 * (v.y * 60.0).cos(), 0.02, -0.005);
        }
        bvh.refit(&mesh);
        for p in &points {
            assert_eq!(bvh.nearest(p, Some(0)).distance_squared, brute(&mesh, p), "after refit");
        }
    }

    #[test]
    fn nearest_equals_brute_force_near_a_fine_tilted_surface() {
        // Where the oriented boxes prune most: a fine mesh, turned off the axes, probes a few
        // millimetres to a few centimetres off it.
        let mut mesh = crate::builtin::sphere(0.05, 60, 120);
        let turn = nalgebra::Rotation3::from_euler_angles(0.4, 0.7, 0.2);
        for v in &mut mesh.vertices {
            v.z *= 1.0 + 0.2 * (v.x * 50.0).sin();
            *v = turn * *v;
        }
        let bvh = TriangleBvh::new(&mesh);
        let mut hint = None;
        for (k, p) in probes(Point3::new(-1.0, -1.0, -1.0), Point3::new(1.0, 1.0, 1.0), 400).iter().enumerate() {
            let p = Point3::from(p.coords.normalize() * (0.05 + 0.0005 * (k % 60) as f64));
            let n = bvh.nearest(&p, hint);
            assert_eq!(n.distance_squared, brute(&mesh, &p));
            hint = Some(n.triangle);
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_build_gives_the_portable_answers_bit_for_bit() {
        if !crate::cpu::has_avx2() {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let mesh = crate::builtin::sphere(0.05, 30, 60);
        let bvh = TriangleBvh::new(&mesh);
        let (lo, hi) = mesh.bounds().unwrap();
        let mut hint = None;
        for p in probes(lo, hi, 500) {
            // SAFETY: AVX2 checked above.
            let wide = unsafe { bvh.nearest_avx2(&p, hint) };
            assert_eq!(wide, bvh.nearest_in(&p, hint));
            hint = Some(wide.triangle);
        }
    }

    #[test]
    fn an_oriented_box_holds_its_points_and_is_flat_on_a_triangle() {
        let sets: Vec<Vec<Vector3<f64>>> = vec![
            probes(Point3::origin(), Point3::new(0.01, 0.02, 0.005), 24).iter().map(|p| p.coords).collect(),
            vec![Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.2, 0.3), Vector3::new(-0.4, 1.0, 0.7)],
            vec![Vector3::new(1.0, 1.0, 1.0); 3], // a point
            vec![Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 1.0, 0.0), Vector3::new(2.0, 2.0, 0.0)], // a line
        ];
        for points in &sets {
            let (centre, axes, half) = oriented_box(points);
            for i in 0..3 {
                for j in 0..3 {
                    assert!((axes[i].dot(&axes[j]) - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
                }
            }
            for p in points {
                for j in 0..3 {
                    assert!(axes[j].dot(&(p - centre)).abs() <= half[j] + 1e-12, "{p:?} outside");
                }
            }
        }
        let (_, _, half) = oriented_box(&sets[1]);
        assert!(half[0] < 1e-12, "a triangle's box is flat along its normal: {half:?}");
    }

    #[test]
    fn degenerate_triangles_among_good_ones_are_still_found() {
        // Zero-area triangles (a repeated corner, three collinear corners) get axis-aligned
        // fallback boxes; they must still bound their triangle.
        let mut mesh = crate::builtin::sphere(0.05, 12, 24);
        let n = mesh.vertices.len() as u32;
        mesh.vertices.extend([Point3::new(0.2, 0.0, 0.0), Point3::new(0.3, 0.1, 0.0), Point3::new(0.4, 0.2, 0.0)]);
        mesh.triangles.extend([[n, n, n + 1], [n, n + 1, n + 2], [n + 2, n + 2, n + 2]]);
        let bvh = TriangleBvh::new(&mesh);
        for p in probes(Point3::new(-0.1, -0.1, -0.1), Point3::new(0.5, 0.3, 0.1), 300) {
            assert_eq!(bvh.nearest(&p, None).distance_squared, brute(&mesh, &p));
        }
    }

    #[test]
    fn a_single_triangle_and_a_bad_hint() {
        let mesh = Mesh::new(
            vec![Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.0)],
            vec![[0, 1, 2]],
        );
        let bvh = TriangleBvh::new(&mesh);
        let n = bvh.nearest(&Point3::new(0.2, 0.2, 3.0), Some(7));
        assert_eq!((n.triangle, n.distance_squared), (0, 9.0));
    }

    #[test]
    fn split_keeps_every_triangle_once_and_aligns_runs() {
        let pts: Vec<Point3<f64>> = probes(Point3::origin(), Point3::new(1.0, 2.0, 3.0), 1000);
        let mut ids: Vec<u32> = (0..1000).collect();
        aligned_median_split(&mut ids, &pts);
        let mut sorted = ids.clone();
        sorted.sort();
        assert_eq!(sorted, (0..1000).collect::<Vec<_>>());
        // The first split of 1000 is at 512 (a multiple of 64 near the half).
        let (max_left, min_right) = (
            ids[..512].iter().map(|&i| pts[i as usize].z).fold(f64::MIN, f64::max),
            ids[512..].iter().map(|&i| pts[i as usize].z).fold(f64::MAX, f64::min),
        );
        assert!(max_left <= min_right);
    }
}
