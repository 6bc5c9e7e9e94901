//! Point-to-surface distance, d(p, O) = min over q in O of |p - q| (paper section 3.1), and
//! the inside test that L_PEN needs.
//!
//! Inside test: the sign of (p - c) . n, where c is the closest surface point and n the
//! angle-weighted pseudo-normal of the feature (face, edge or vertex) c lies on (Baerentzen and
//! Aanaes 2005). It is exact for closed manifold meshes and, unlike ray parity, degrades only
//! near the defects of a real scan (a few non-manifold edges, small holes) instead of flipping
//! whole regions; it costs one closest-point query, which L_PEN needs anyway for the depth.
//!
//! The nearest triangle comes from an 8-wide BVH ([`bvh`]) whose f32 boxes only prune: every
//! candidate triangle is measured in f64, so the distance and closest point are exactly those
//! of a brute-force search. parry types do not leave that module.

pub mod bvh;

use crate::geometry::{Point3, Vector3};
use crate::mesh::Mesh;
use bvh::{Nearest, TriangleBvh};
use rayon::prelude::*;

/// The closest point of a surface to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    pub point: Point3<f64>,
    pub distance: f64,
    pub triangle: u32,
    pub barycentric: [f64; 3],
}

/// A mesh prepared for nearest-point queries.
pub struct SurfaceDistance {
    mesh: Mesh,
    bounds: (Point3<f64>, Point3<f64>),
    bvh: TriangleBvh,
    normals: PseudoNormals,
    grid: Option<ClearanceGrid>,
}

/// Exact distances to the surface at the nodes of a grid over its bounds, and which nodes are
/// outside: a point within a node's distance of an outside node is outside too (the ball of
/// that radius holds no surface), so most far points need no query at all.
struct ClearanceGrid {
    lo: Point3<f64>,
    cell: f64,
    dims: [usize; 3],
    /// Per node: the distance when the node is outside, else 0.
    clearance: Vec<f32>,
}

impl ClearanceGrid {
    /// The nearest node's clearance less the distance to it (a lower bound of the distance to
    /// the surface, the point being outside when it is positive), or 0 off the grid.
    fn lower_bound(&self, p: &Point3<f64>) -> f64 {
        let mut idx = [0usize; 3];
        let mut node = self.lo;
        for k in 0..3 {
            let i = ((p[k] - self.lo[k]) / self.cell).round();
            if i < 0.0 || i >= self.dims[k] as f64 {
                return 0.0;
            }
            idx[k] = i as usize;
            node[k] = self.lo[k] + i * self.cell;
        }
        let c = self.clearance[(idx[0] * self.dims[1] + idx[1]) * self.dims[2] + idx[2]] as f64;
        // f32 storage: keep a micrometre of margin.
        (c - 1e-6 - (p - node).norm()).max(0.0)
    }

    fn surely_outside(&self, p: &Point3<f64>) -> bool {
        self.lower_bound(p) > 0.0
    }
}

/// The closest point, whether the query point is inside, and the outward (pseudo-)normal there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignedClosest {
    pub closest: Closest,
    pub inside: bool,
    pub normal: Vector3<f64>,
}

/// Unit face normals, and angle-weighted pseudo-normals of vertices and edges. Edges are
/// numbered once (`tri_edges[t][k]` is the edge from corner k to corner k + 1 of triangle t).
///
/// After the vertices move (a deforming hand, refitted every DINA iteration), the normals are
/// not recomputed for the whole mesh but on demand, for the features the inside tests land on,
/// by the same sums over the triangles around each feature that the full pass makes, so the
/// answer is the same bit for bit. A refit is then O(1) here instead of three `acos` per
/// triangle, and a handful of queries between refits pay for their own features only.
#[derive(PartialEq)]
struct PseudoNormals {
    face: Vec<Vector3<f64>>,
    vertex: Vec<Vector3<f64>>,
    edge: Vec<Vector3<f64>>,
    tri_edges: Vec<[u32; 3]>,
    /// Whether `face`, `vertex` and `edge` describe the mesh's current vertices.
    fresh: bool,
    /// The (triangle, corner) pairs at each vertex, in triangle order:
    /// `around_vertex[vertex_start[v]..vertex_start[v + 1]]`.
    vertex_start: Vec<u32>,
    around_vertex: Vec<(u32, u8)>,
    /// The triangles at each edge, in triangle order.
    edge_start: Vec<u32>,
    around_edge: Vec<u32>,
}

/// Items per task of a parallel pass of a surface's build (over its triangles, vertices or
/// edges): a small mesh (a hand) is built on one thread.
const PAR_CHUNK: usize = 1 << 14;

/// Numbers the undirected edges of `triangles` in the order they are first met (triangle by
/// triangle, corner k to corner k + 1): `ids[t][k]`, and how many there are. Each corner is
/// filed under its edge's lower vertex, so a vertex's few edges are compared side by side and
/// no hash map is needed (a 4M-triangle scan has 6M edges).
fn edge_ids(triangles: &[[u32; 3]]) -> (Vec<[u32; 3]>, usize) {
    let ends = |c: usize| {
        let tri = &triangles[c / 3];
        let (i, j) = (tri[c % 3], tri[(c % 3 + 1) % 3]);
        (i.min(j) as usize, i.max(j))
    };
    let corners = 3 * triangles.len();
    let slots = triangles.iter().flatten().map(|&v| v as usize + 1).max().unwrap_or(0);
    // Corners grouped by lower vertex, each group in corner order: (lower, upper, corner).
    let (_, mut filed) = grouped(slots, (0..corners).map(|c| (ends(c).0, (ends(c).0 as u32, ends(c).1, c as u32))));
    // Within a group by upper vertex, then corner: each run of one edge starts at its first
    // corner. Groups are disjoint, so they are sorted side by side.
    filed.par_chunk_by_mut(|a, b| a.0 == b.0).for_each(|group| group.sort_unstable());
    let mut first = vec![0u32; corners];
    for run in filed.chunk_by(|a, b| a.0 == b.0 && a.1 == b.1) {
        for &(_, _, c) in run {
            first[c as usize] = run[0].2;
        }
    }
    // An edge's id is the number of edges first met before it.
    let mut ids = vec![[0u32; 3]; triangles.len()];
    let mut count = 0u32;
    for c in 0..corners {
        let f = first[c] as usize;
        let id = if f == c {
            count += 1;
            count - 1
        } else {
            ids[f / 3][f % 3]
        };
        ids[c / 3][c % 3] = id;
    }
    (ids, count as usize)
}

/// Groups `items` (key, value), in their order, by key `0..keys`: offsets and values.
fn grouped<T: Copy + Default>(keys: usize, items: impl Iterator<Item = (usize, T)> + Clone) -> (Vec<u32>, Vec<T>) {
    let mut start = vec![0u32; keys + 1];
    for (k, _) in items.clone() {
        start[k + 1] += 1;
    }
    for k in 0..keys {
        start[k + 1] += start[k];
    }
    let mut next = start.clone();
    // Filled in place, so that each group keeps the items' order.
    let mut values = vec![T::default(); start[keys] as usize];
    for (k, v) in items {
        values[next[k] as usize] = v;
        next[k] += 1;
    }
    (start, values)
}

/// The unit normal of triangle t (zero when degenerate).
fn face_normal(mesh: &Mesh, t: usize) -> Vector3<f64> {
    let [a, b, c] = mesh.corners(t);
    (b - a).cross(&(c - a)).try_normalize(0.0).unwrap_or_else(Vector3::zeros)
}

/// The angle of triangle t at corner k, which weights its normal at that vertex.
fn corner_angle(mesh: &Mesh, t: usize, k: usize) -> f64 {
    let p = mesh.corners(t);
    (p[(k + 1) % 3] - p[k]).angle(&(p[(k + 2) % 3] - p[k]))
}

fn unit(v: Vector3<f64>) -> Vector3<f64> {
    v.try_normalize(0.0).unwrap_or_else(Vector3::zeros)
}

impl PseudoNormals {
    /// The normals of `mesh`, asking `stop` between the passes of the build: true gives up.
    fn new_until(mesh: &Mesh, stop: &(dyn Fn() -> bool + Sync)) -> Option<Self> {
        let (tri_edges, edge_count) = edge_ids(&mesh.triangles);
        if stop() {
            return None;
        }
        let corners = mesh
            .triangles
            .iter()
            .enumerate()
            .flat_map(|(t, tri)| (0..3).map(move |k| (tri[k] as usize, (t as u32, k as u8))));
        let (vertex_start, around_vertex) = grouped(mesh.vertices.len(), corners);
        let edges = tri_edges.iter().enumerate().flat_map(|(t, e)| e.iter().map(move |&e| (e as usize, t as u32)));
        let (edge_start, around_edge) = grouped(edge_count, edges);
        if stop() {
            return None;
        }
        let mut normals = Self {
            face: Vec::new(),
            vertex: Vec::new(),
            edge: Vec::new(),
            tri_edges,
            fresh: false,
            vertex_start,
            around_vertex,
            edge_start,
            around_edge,
        };
        normals.update(mesh);
        Some(normals)
    }

    /// Recomputes every normal for the mesh's current vertices (same triangles).
    fn update(&mut self, mesh: &Mesh) {
        // Each normal on its own (collected in order: the same on any thread count).
        self.face =
            (0..mesh.triangles.len()).into_par_iter().with_min_len(PAR_CHUNK).map(|t| face_normal(mesh, t)).collect();
        let face = |t: usize| self.face[t];
        let vertex = (0..mesh.vertices.len())
            .into_par_iter()
            .with_min_len(PAR_CHUNK)
            .map(|v| self.vertex_normal(mesh, v, &face))
            .collect();
        let edge = (0..self.edge_start.len() - 1)
            .into_par_iter()
            .with_min_len(PAR_CHUNK)
            .map(|e| self.edge_normal(e, &face))
            .collect();
        (self.vertex, self.edge, self.fresh) = (vertex, edge, true);
    }

    /// Vertex v's pseudo-normal: its triangles' normals (`face`) weighted by their angles at v,
    /// summed in triangle order.
    fn vertex_normal(&self, mesh: &Mesh, v: usize, face: &dyn Fn(usize) -> Vector3<f64>) -> Vector3<f64> {
        let ring = &self.around_vertex[self.vertex_start[v] as usize..self.vertex_start[v + 1] as usize];
        let mut sum = Vector3::zeros();
        for &(t, k) in ring {
            let angle = corner_angle(mesh, t as usize, k as usize);
            if angle.is_finite() {
                sum += angle * face(t as usize);
            }
        }
        unit(sum)
    }

    /// Edge e's pseudo-normal: the sum of its triangles' normals (`face`), in triangle order.
    fn edge_normal(&self, e: usize, face: &dyn Fn(usize) -> Vector3<f64>) -> Vector3<f64> {
        let ring = &self.around_edge[self.edge_start[e] as usize..self.edge_start[e + 1] as usize];
        unit(ring.iter().fold(Vector3::zeros(), |sum, &t| sum + face(t as usize)))
    }

    /// The mesh's vertices moved: normals are computed on demand from now on.
    fn moved(&mut self) {
        self.fresh = false;
    }

    /// The pseudo-normal of the feature that barycentric coordinates `bary` on triangle `tri` lie
    /// on: a vertex (two zero coordinates), an edge (one zero) or the face; `mesh` is the mesh
    /// as it is now.
    fn at(&self, mesh: &Mesh, tri: [u32; 3], t: u32, bary: [f64; 3]) -> Vector3<f64> {
        let zeros = bary.iter().filter(|&&w| w == 0.0).count();
        match zeros {
            2 => {
                let v = tri[bary.iter().position(|&w| w != 0.0).unwrap_or(0)] as usize;
                if self.fresh {
                    self.vertex[v]
                } else {
                    self.vertex_normal(mesh, v, &|t| face_normal(mesh, t))
                }
            }
            1 => {
                // The edge opposite the zero coordinate's corner runs from corner z + 1 to z + 2.
                let z = bary.iter().position(|&w| w == 0.0).unwrap_or(0);
                let e = self.tri_edges[t as usize][(z + 1) % 3] as usize;
                if self.fresh {
                    self.edge[e]
                } else {
                    self.edge_normal(e, &|t| face_normal(mesh, t))
                }
            }
            _ if self.fresh => self.face[t as usize],
            _ => face_normal(mesh, t as usize),
        }
    }
}

impl SurfaceDistance {
    /// Builds the BVH. `mesh` must have at least one triangle (the loaders guarantee it).
    pub fn new(mesh: &Mesh) -> Self {
        Self::new_until(mesh, &|| false).expect("never stopped")
    }

    /// [`Self::new`], asking `stop` between the passes of the build (a 4M-triangle scan takes
    /// seconds, and a user's Ctrl-C must not wait for it): true gives up (`None`).
    pub fn new_until(mesh: &Mesh, stop: &(dyn Fn() -> bool + Sync)) -> Option<Self> {
        let bounds = mesh.bounds().unwrap_or_default();
        let (bvh, normals) =
            rayon::join(|| TriangleBvh::new_until(mesh, stop), || PseudoNormals::new_until(mesh, stop));
        Some(Self { mesh: mesh.clone(), bounds, bvh: bvh?, normals: normals?, grid: None })
    }

    /// Adds a clearance grid of about `cells` cells along the longest side of the bounds, built
    /// in parallel (same result on any thread count), for [`Self::surely_outside`].
    pub fn with_clearance_grid(mut self, cells: usize) -> Self {
        use rayon::prelude::*;
        let (lo, hi) = self.bounds;
        let cell = (hi - lo).max() / cells.max(1) as f64;
        if cell <= 0.0 {
            return self;
        }
        let dims = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / cell).ceil() as usize + 1);
        // Rows along z in parallel; along a row each node's search starts from its
        // neighbour's nearest triangle (the answer is the same, the search much shorter).
        let rows: Vec<Vec<f32>> = (0..dims[0] * dims[1])
            .into_par_iter()
            .map(|row| {
                let (i, j) = (row / dims[1], row % dims[1]);
                let mut hint = None;
                (0..dims[2])
                    .map(|k| {
                        let p = lo + Vector3::new(i as f64, j as f64, k as f64) * cell;
                        let c = match hint {
                            Some(t) => self.closest_near(&p, t),
                            None => self.closest(&p),
                        };
                        hint = Some(c.triangle);
                        let s = self.signed(&p, c);
                        if s.inside {
                            0.0
                        } else {
                            s.closest.distance as f32
                        }
                    })
                    .collect()
            })
            .collect();
        let clearance = rows.concat();
        self.grid = Some(ClearanceGrid { lo, cell, dims, clearance });
        self
    }

    /// True when `p` is provably outside (by the clearance grid, if there is one). False means
    /// "ask": the point may be outside or inside.
    pub fn surely_outside(&self, p: &Point3<f64>) -> bool {
        self.grid.as_ref().is_some_and(|g| g.surely_outside(p))
    }

    /// A lower bound of the distance from `p` to the surface when `p` is provably outside (by the
    /// bounds, then by the clearance grid if there is one), else 0. Cheap: a caller that only
    /// cares about points nearer than some distance skips the query for the others.
    pub fn outside_lower_bound(&self, p: &Point3<f64>) -> f64 {
        let (lo, hi) = self.bounds;
        let gap = Vector3::new(
            (lo.x - p.x).max(p.x - hi.x).max(0.0),
            (lo.y - p.y).max(p.y - hi.y).max(0.0),
            (lo.z - p.z).max(p.z - hi.z).max(0.0),
        )
        .norm();
        if gap > 0.0 {
            return gap;
        }
        self.grid.as_ref().map_or(0.0, |g| g.lower_bound(p))
    }

    /// Moves the vertices (same triangles): the BVH is refitted, not rebuilt, and the normals
    /// recomputed. For a deforming mesh (the hand in DINA), far cheaper than [`Self::new`].
    pub fn set_vertices(&mut self, vertices: &[Point3<f64>]) {
        self.mesh.vertices.copy_from_slice(vertices);
        self.bounds = self.mesh.bounds().unwrap_or_default();
        self.grid = None; // it described the old vertices
        self.bvh.refit(&self.mesh);
        self.normals.moved();
    }

    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// The mesh's axis-aligned bounds (computed once).
    pub fn bounds(&self) -> &(Point3<f64>, Point3<f64>) {
        &self.bounds
    }

    /// Nearest surface point to `p`.
    pub fn closest(&self, p: &Point3<f64>) -> Closest {
        closest_of(p, self.bvh.nearest(p, None))
    }

    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.closest(p).distance
    }

    /// Nearest surface point to `p`, the search bounded from the start by the distance to
    /// triangle `hint` (the answer of a previous, nearby query): inside an optimisation the
    /// points move little between iterations, so the BVH prunes almost everything. Same answer
    /// as [`Self::closest`].
    pub fn closest_near(&self, p: &Point3<f64>, hint: u32) -> Closest {
        closest_of(p, self.bvh.nearest(p, Some(hint)))
    }

    /// Adds the inside test and outward normal to a closest point.
    pub fn signed(&self, p: &Point3<f64>, closest: Closest) -> SignedClosest {
        let tri = self.mesh.triangles[closest.triangle as usize];
        let normal = self.normals.at(&self.mesh, tri, closest.triangle, closest.barycentric);
        // A point too far (or too undefined) for its distance to be a number is outside any mesh.
        let inside = closest.distance.is_finite() && (p - closest.point).dot(&normal) < 0.0;
        SignedClosest { closest, inside, normal }
    }

    /// Whether `p` is inside the surface (pseudo-normal test).
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        self.signed(p, self.closest(p)).inside
    }

    /// [`Self::contains`] for a point near the last one asked: the search starts from the
    /// triangle in `near` (the last answer), which this sets to its own (same answer).
    pub fn contains_near(&self, p: &Point3<f64>, near: &mut Option<u32>) -> bool {
        let closest = match *near {
            Some(t) => self.closest_near(p, t),
            None => self.closest(p),
        };
        *near = Some(closest.triangle);
        self.signed(p, closest).inside
    }
}

fn closest_of(p: &Point3<f64>, n: Nearest) -> Closest {
    Closest { point: n.point, distance: (p - n.point).norm(), triangle: n.triangle, barycentric: n.barycentric }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::point_triangle::point_triangle_distance;

    #[test]
    fn inside_test_on_a_sphere_and_warm_start() {
        let m = crate::builtin::sphere(1.0, 24, 48);
        let q = SurfaceDistance::new(&m);
        let (mut hint, mut near) = (0, None);
        for k in 0..400 {
            let t = k as f64 * 0.618;
            let r = 0.2 + 1.6 * ((k * 37 % 100) as f64 / 100.0);
            let p = Point3::new(r * t.cos() * (0.7 * t).sin(), r * t.sin() * (0.7 * t).sin(), r * (0.7 * t).cos());
            let exact = q.closest(&p);
            let warm = q.closest_near(&p, hint);
            assert!((exact.distance - warm.distance).abs() < 1e-12, "warm start finds the same distance");
            hint = warm.triangle;
            assert_eq!(q.contains_near(&p, &mut near), q.contains(&p), "r = {r}");
            if (r - 1.0).abs() > 0.02 {
                assert_eq!(q.contains(&p), r < 1.0, "r = {r}");
            }
        }
    }

    #[test]
    fn a_surface_built_on_one_thread_or_several_is_the_same() {
        // Large enough (80k triangles) for every parallel pass of the build to split.
        let mut m = crate::builtin::sphere(1.0, 200, 201);
        for (k, v) in m.vertices.iter_mut().enumerate() {
            *v *= 1.0 + 0.05 * (k as f64 * 0.37).sin();
        }
        assert!(m.triangles.len() > 4 * PAR_CHUNK);
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| SurfaceDistance::new(&m))
        };
        let (one, three) = (on(1), on(3));
        assert!(one.bvh == three.bvh, "the hierarchy depends on the thread count");
        assert!(one.normals == three.normals, "the normals depend on the thread count");
    }

    #[test]
    fn a_stopped_build_gives_up_at_any_look_and_no_stop_changes_nothing() {
        use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
        let m = crate::builtin::sphere(1.0, 120, 121);
        let looks = AtomicUsize::new(0);
        let built = SurfaceDistance::new_until(&m, &|| {
            looks.fetch_add(1, Relaxed);
            false
        })
        .unwrap();
        let plain = SurfaceDistance::new(&m);
        assert!(built.bvh == plain.bvh && built.normals == plain.normals);
        let total = looks.load(Relaxed);
        assert!(total >= 5, "{total} looks at the stop flag");
        // Whichever look first says stop (the two halves of the build ask in any order), the
        // build gives up.
        for k in 1..=total {
            let seen = AtomicUsize::new(0);
            assert!(SurfaceDistance::new_until(&m, &|| seen.fetch_add(1, Relaxed) + 1 >= k).is_none(), "look {k}");
        }
    }

    #[test]
    fn edges_are_numbered_in_the_order_a_hash_map_first_meets_them() {
        // A closed sphere, a boundary, a non-manifold edge, a repeated and a degenerate face,
        // and a vertex no face uses.
        let mut triangles = crate::builtin::sphere(1.0, 6, 9).triangles;
        let n = triangles.iter().flatten().max().copied().unwrap_or(0);
        triangles.extend([[0, 1, n + 2], [1, 0, n + 2], [0, 1, n + 3], [n + 3, n + 3, 2], [5, 6, 7], [5, 6, 7]]);
        let mut seen: std::collections::HashMap<(u32, u32), u32> = Default::default();
        let expected: Vec<[u32; 3]> = triangles
            .iter()
            .map(|tri| {
                [0, 1, 2].map(|k| {
                    let (i, j) = (tri[k], tri[(k + 1) % 3]);
                    let next = seen.len() as u32;
                    *seen.entry((i.min(j), i.max(j))).or_insert(next)
                })
            })
            .collect();
        assert_eq!(edge_ids(&triangles), (expected, seen.len()));
        assert_eq!(edge_ids(&[]), (vec![], 0));
    }

    #[test]
    fn normals_after_a_move_equal_a_fresh_build_bit_for_bit() {
        let mut m = crate::builtin::sphere(0.05, 10, 20);
        let mut q = SurfaceDistance::new(&m);
        for v in &mut m.vertices {
            *v += Vector3::new(0.01 * (v.y * 60.0).sin(), 0.004, 0.02 * v.x);
        }
        q.set_vertices(&m.vertices);
        let fresh = SurfaceDistance::new(&m);
        // Points off every vertex, every edge's midpoint and every face's centroid, so that the
        // closest features are of all three kinds.
        let mut probes: Vec<Point3<f64>> = m.vertices.iter().map(|v| Point3::from(v.coords * 1.3)).collect();
        for tri in &m.triangles {
            let [a, b, c] = tri.map(|i| m.vertices[i as usize].coords);
            probes.push(Point3::from((a + b) * 0.5 * 1.2));
            probes.push(Point3::from((a + b + c) / 3.0 * 0.9));
        }
        let mut kinds = [0; 3];
        for p in &probes {
            // The same closest point through both: only the normals can differ.
            let c = q.closest(p);
            let (moved, built) = (q.signed(p, c), fresh.signed(p, c));
            assert_eq!(moved, built);
            kinds[moved.closest.barycentric.iter().filter(|&&w| w == 0.0).count().min(2)] += 1;
        }
        assert!(kinds.iter().all(|&k| k > 0), "faces, edges and vertices all tested: {kinds:?}");
    }

    #[test]
    fn a_nan_or_huge_point_gets_one_of_the_mesh_triangles() {
        let m = crate::builtin::sphere(0.05, 8, 16);
        let q = SurfaceDistance::new(&m);
        for p in [Point3::new(1e300, 0.0, 0.0), Point3::new(f64::NAN, 0.0, 0.0), Point3::new(0.0, -1e200, 1e200)] {
            for c in [q.closest(&p), q.closest_near(&p, 3)] {
                assert!((c.triangle as usize) < m.triangles.len(), "{p:?}: triangle {}", c.triangle);
                assert!(!c.distance.is_finite() || c.distance > 1e100, "{p:?}: {}", c.distance);
                // The inside test reads the triangle's normal: it must not index out of bounds.
                let _ = q.signed(&p, c);
            }
            assert!(!q.contains(&p), "{p:?} is not inside");
        }
    }

    #[test]
    fn matches_brute_force_on_an_offset_mesh() {
        // A tetrahedron far from the origin, where a naive f32 conversion would lose precision.
        let o = Vector3::new(1000.0, -2000.0, 500.0);
        let mesh = Mesh::new(
            [[0., 0., 0.], [0.1, 0., 0.], [0., 0.1, 0.], [0., 0., 0.1]]
                .iter()
                .map(|c| Point3::from(Vector3::from(*c) + o))
                .collect(),
            vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
        );
        let q = SurfaceDistance::new(&mesh);
        for k in 0..50 {
            let t = k as f64 * 0.37;
            let p = Point3::from(o + Vector3::new(t.sin() * 0.2, (2.0 * t).cos() * 0.15, (t * 0.7).sin() * 0.1));
            let brute = (0..4)
                .map(|i| {
                    let [a, b, c] = mesh.corners(i);
                    point_triangle_distance(&p, &a, &b, &c)
                })
                .fold(f64::INFINITY, f64::min);
            assert!((q.distance(&p) - brute).abs() < 1e-7, "{} vs {brute}", q.distance(&p));
        }
    }
}
