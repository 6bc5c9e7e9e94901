//! The Interaction Bisector Surface (IBS, Zhao et al. 2014; paper section 3.1): the faces of the
//! 3D Voronoi diagram of all surface samples that separate an anchor sample's cell from a source
//! sample's cell. Every point of such a face is equidistant from its two generators and no closer
//! to any other sample.
//!
//! Voronoi backend: the dual of our own Delaunay tetrahedralisation
//! ([`crate::geometry::delaunay`], exact predicates from the `robust` crate). An IBS face is the
//! Voronoi face dual to a Delaunay edge (a, s) between an anchor and a source sample: the convex
//! polygon of the circumcentres of the tetrahedra around that edge, in order. We first used
//! `meshless_voronoi` (pure Rust, exact fallback) but measured 0.7 s to 2 s for 5000 + 5000
//! surface samples: samples of a surface have long needle-shaped cells that it clips with
//! hundreds of neighbours each. The `qhull` bindings (C) would need Qhull's joggle or
//! triangulation options to survive co-planar input, which perturb or pad the diagram. The
//! Delaunay route costs O(n log n) whatever the cell shapes (tens of milliseconds here).
//! Faces whose ring touches the enclosing tetrahedron are unbounded in the true diagram and are
//! dropped, as Voronoi ridges with an infinite vertex are in the authors' library. Coincident
//! samples cannot be Delaunay vertices, so samples closer than 1e-9 of the scene size are merged
//! first (the anchor's copy is kept).

use super::shell::bounding_shell;
use crate::geometry::delaunay::{Delaunay, NONE};
use crate::geometry::{bounding_box, triangle_area, weld::weld_map_until, Point3};
use rayon::prelude::*;

/// The IBS as a triangle mesh. Triangle `t` lies on the Voronoi face between anchor sample
/// `pairs[t][0]` and source sample `pairs[t][1]` (indices into the inputs of [`compute_ibs`]),
/// oriented with its normal pointing from the anchor towards the source.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ibs {
    pub vertices: Vec<Point3<f64>>,
    pub triangles: Vec<[u32; 3]>,
    pub pairs: Vec<[u32; 2]>,
    /// Number of Voronoi faces (convex polygons) the triangles came from.
    pub faces: usize,
    /// The bounding shell used to close the diagram.
    pub shell: Vec<Point3<f64>>,
}

impl Ibs {
    /// The anchor samples that generate at least one IBS face (the ITF), sorted.
    pub fn anchor_generators(&self) -> Vec<u32> {
        let mut a: Vec<u32> = self.pairs.iter().map(|p| p[0]).collect();
        a.sort_unstable();
        a.dedup();
        a
    }
}

#[derive(Clone, Debug, thiserror::Error)]
pub enum IbsError {
    #[error("the {0} has no surface samples; it needs a surface with non-zero area")]
    NoSamples(&'static str),
    #[error("a sample coordinate is NaN or infinite")]
    NonFinite,
    #[error("the Voronoi construction failed on this input ({0}); try another seed or sample count")]
    Voronoi(String),
    #[error("the IBS was stopped before it was complete (interrupted)")]
    Stopped,
}

/// Relative size (of the scene's diagonal) below which two samples count as one point.
const MERGE_EPS: f64 = 1e-9;

/// Items of a long sequential loop between two looks at the stop flag.
const STOP_EVERY: usize = 4096;

/// Builds the IBS between anchor and source samples, closed by the bounding shell of
/// [`bounding_shell`].
pub fn compute_ibs(anchor: &[Point3<f64>], source: &[Point3<f64>]) -> Result<Ibs, IbsError> {
    compute_ibs_until(anchor, source, &|| false)
}

/// [`compute_ibs`], giving up ([`IbsError::Stopped`]) soon after `stop` says so.
pub fn compute_ibs_until(
    anchor: &[Point3<f64>],
    source: &[Point3<f64>],
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Ibs, IbsError> {
    if anchor.is_empty() {
        return Err(IbsError::NoSamples("anchor"));
    }
    if source.is_empty() {
        return Err(IbsError::NoSamples("source"));
    }
    all_finite(anchor, source)?;
    closed_by(anchor, source, bounding_shell(anchor, source), stop)
}

/// The part of the IBS within `clip` of its generators: the IBS of the samples within `2 clip`
/// of the other object's ([`super::near::near_each_other`]), closed by the shell of all of them,
/// so that part's corners are those of [`compute_ibs`]; the rest is coarser. `pairs` index
/// the full inputs. For a view that clips the IBS there, at a fraction of the cost when the
/// objects are larger than the clip.
pub fn compute_ibs_near(anchor: &[Point3<f64>], source: &[Point3<f64>], clip: f64) -> Result<Ibs, IbsError> {
    all_finite(anchor, source)?;
    let shell = bounding_shell(anchor, source);
    let (ka, ks) = super::near::near_each_other(anchor, source, 2.0 * clip);
    if ka.is_empty() {
        // No two samples within 2 clip: no part of the IBS is that near its generators.
        return Ok(Ibs { shell, ..Default::default() });
    }
    let pick = |points: &[Point3<f64>], k: &[usize]| -> Vec<Point3<f64>> { k.iter().map(|&i| points[i]).collect() };
    let mut ibs = closed_by(&pick(anchor, &ka), &pick(source, &ks), shell, &|| false)?;
    for p in &mut ibs.pairs {
        *p = [ka[p[0] as usize] as u32, ks[p[1] as usize] as u32];
    }
    Ok(ibs)
}

/// A source's samples and a shell tetrahedralised once, for the IBS near an anchor that moves
/// from one frame to the next: each [`IbsBase::ibs_near`] inserts into a copy only the anchor's
/// samples within `2 clip` of the source's, where [`compute_ibs_near`] tetrahedralises both
/// sides and the shell anew. The part of its IBS within `clip` of its generators is
/// [`compute_ibs_near`]'s (the same corners; the faces' fans may differ), since the source
/// samples it adds lie beyond `2 clip` of every anchor sample kept.
pub struct IbsBase {
    dt: Delaunay,
    /// The source sample that each of the first base vertices is (after merging coincident
    /// ones); the shell's vertices follow.
    kept: Vec<u32>,
    source: Vec<Point3<f64>>,
    shell: Vec<Point3<f64>>,
    clip: f64,
    bounds: (Point3<f64>, Point3<f64>),
}

impl IbsBase {
    /// `clip` as [`compute_ibs_near`]'s. The shell (a fifth as many points as the source) is a
    /// sphere `4 clip` beyond the corners of the source's box, so that no corner of the IBS
    /// within `clip` of an anchor sample kept (within `2 clip` of the source) depends on it.
    pub fn new(source: &[Point3<f64>], clip: f64) -> Result<Self, IbsError> {
        let Some((lo, hi)) = bounding_box(source) else { return Err(IbsError::NoSamples("source")) };
        all_finite(&[], source)?;
        if !(clip.is_finite() && clip > 0.0) {
            return Err(IbsError::Voronoi(format!("the clip distance {clip} is not a positive length")));
        }
        let centre = nalgebra::center(&lo, &hi);
        let shell =
            super::shell::fibonacci_sphere(&centre, 0.5 * (hi - lo).norm() + 4.0 * clip, (source.len() / 5).max(4));
        let all: Vec<Point3<f64>> = source.iter().chain(&shell).copied().collect();
        let bounds = bounding_box(&all).expect("non-empty");
        let distinct = distinct(&all, (bounds.1 - bounds.0).norm(), &|| false)?;
        let generators: Vec<Point3<f64>> = distinct.iter().map(|&i| all[i]).collect();
        let dt = Delaunay::new(&generators).map_err(voronoi_error)?;
        // `distinct` is ascending: the source's samples come first.
        let kept = distinct.into_iter().take_while(|&i| i < source.len()).map(|i| i as u32).collect();
        Ok(Self { dt, kept, source: source.to_vec(), shell, clip, bounds })
    }

    /// The IBS between `anchor` and the base's source samples, its part within the clip of its
    /// generators as [`compute_ibs_near`]'s; `pairs` index `anchor` and the source given to
    /// [`Self::new`]. An anchor sample that coincides with another sample is an error (where
    /// [`compute_ibs_near`] merges them).
    pub fn ibs_near(&self, anchor: &[Point3<f64>]) -> Result<Ibs, IbsError> {
        all_finite(anchor, &[])?;
        let ka = super::near::within(anchor, &self.source, 2.0 * self.clip);
        if ka.is_empty() {
            return Ok(Ibs { shell: self.shell.clone(), ..Default::default() });
        }
        let more: Vec<Point3<f64>> = ka.iter().map(|&i| anchor[i]).collect();
        let dt = self.dt.extended_until(&more, &|| false).map_err(voronoi_error)?;
        let (nk, nb) = (self.kept.len(), self.dt.input_len());
        let of = |v: u32| match v as usize {
            v if v < nk => Generator::Source(self.kept[v]),
            v if v < nb => Generator::Other,
            v if v < nb + ka.len() => Generator::Anchor(ka[v - nb] as u32),
            _ => Generator::Other,
        };
        let (lo, hi) = bounding_box(&more).expect("non-empty");
        let diag = (self.bounds.1.sup(&hi) - self.bounds.0.inf(&lo)).norm().max(f64::MIN_POSITIVE);
        from_delaunay(&dt, &of, anchor, &self.source, self.shell.clone(), diag, &|| false)
    }
}

/// [`IbsError::NonFinite`] unless every sample's coordinates are finite.
fn all_finite(anchor: &[Point3<f64>], source: &[Point3<f64>]) -> Result<(), IbsError> {
    match anchor.iter().chain(source).all(|p| p.coords.iter().all(|c| c.is_finite())) {
        true => Ok(()),
        false => Err(IbsError::NonFinite),
    }
}

/// The IBS of non-empty, finite samples, closed by `shell`.
fn closed_by(
    anchor: &[Point3<f64>],
    source: &[Point3<f64>],
    shell: Vec<Point3<f64>>,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Ibs, IbsError> {
    let (na, ns) = (anchor.len(), source.len());
    let all: Vec<Point3<f64>> = anchor.iter().chain(source).chain(&shell).copied().collect();
    let (lo, hi) = bounding_box(&all).expect("non-empty");
    let diag = (hi - lo).norm().max(f64::MIN_POSITIVE);

    if stop() {
        return Err(IbsError::Stopped);
    }
    // Coincident samples: the first one (anchor before source before shell) stands for all.
    let kept = distinct(&all, diag, stop)?;
    let generators: Vec<Point3<f64>> = kept.iter().map(|&i| all[i]).collect();
    let dt = Delaunay::new_until(&generators, stop).map_err(voronoi_error)?;
    let of = |v: u32| match kept.get(v as usize) {
        Some(&i) if i < na => Generator::Anchor(i as u32),
        Some(&i) if i < na + ns => Generator::Source((i - na) as u32),
        _ => Generator::Other,
    };
    from_delaunay(&dt, &of, anchor, source, shell, diag, stop)
}

/// The indices (ascending) of the points of `all` that stand for their coincident ones (closer
/// than [`MERGE_EPS`] of the scene's size `diag`): the first of each, as Delaunay vertices must
/// be distinct.
fn distinct(all: &[Point3<f64>], diag: f64, stop: &(dyn Fn() -> bool + Sync)) -> Result<Vec<usize>, IbsError> {
    let rep = weld_map_until(all, MERGE_EPS * diag.max(f64::MIN_POSITIVE), stop).ok_or(IbsError::Stopped)?;
    Ok((0..all.len()).filter(|&i| rep[i] == i).collect())
}

/// What a Delaunay vertex stands for: an anchor or a source sample (its index among them), or
/// neither (a point of the shell, a vertex of the enclosure).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Generator {
    Anchor(u32),
    Source(u32),
    Other,
}

fn voronoi_error(e: crate::geometry::delaunay::DelaunayError) -> IbsError {
    match e {
        crate::geometry::delaunay::DelaunayError::Stopped => IbsError::Stopped,
        e => IbsError::Voronoi(e.to_string()),
    }
}

/// The IBS read off the Delaunay tetrahedralisation `dt` of the samples and the shell, `of`
/// naming its vertices; `diag` the scene's size, for the tolerances.
fn from_delaunay(
    dt: &Delaunay,
    of: &(dyn Fn(u32) -> Generator + Sync),
    anchor: &[Point3<f64>],
    source: &[Point3<f64>],
    shell: Vec<Point3<f64>>,
    diag: f64,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Ibs, IbsError> {
    let area_eps = 1e-14 * diag * diag;
    let tol = MERGE_EPS * diag;
    let mut edges = anchor_source_edges(dt, of, stop)?;
    // Each phase after the Delaunay takes a second or more at a million samples on a busy
    // machine: the stop is asked between them and inside their loops, every STOP_EVERY items
    // of a sequential loop and at every face of the parallel one.
    if stop() {
        return Err(IbsError::Stopped);
    }
    // Each (edge, tet) is listed once: the order is unique, whatever the thread count.
    edges.par_sort_unstable();
    edges.dedup_by_key(|e| e.0);
    if stop() {
        return Err(IbsError::Stopped);
    }
    let centers: Vec<Point3<f64>> = (0..dt.slots() as u32)
        .into_par_iter()
        .map(|t| if dt.is_alive(t) { dt.circumcenter(t) } else { Point3::origin() })
        .collect();
    if stop() {
        return Err(IbsError::Stopped);
    }

    // Each face independently (in parallel, order kept): its ring of tets, cleaned of repeats.
    let faces: Vec<Option<(u32, u32, Vec<u32>)>> = edges
        .par_iter()
        .map(|&(key, t)| {
            // Asked at every face (a relaxed load beside a ring of tets): once stopped, the
            // faces left are skipped and the run's faces dropped below.
            if stop() {
                return None;
            }
            let (a, s) = ((key >> 32) as u32, key as u32);
            let (Generator::Anchor(ai), Generator::Source(si)) = (of(a), of(s)) else { return None };
            let mut ring = ring_around_edge(dt, t, a, s)?; // None: unbounded
                                                           // Co-spherical neighbours share a circumcentre: drop the repeats.
            ring.dedup_by(|x, y| (centers[*x as usize] - centers[*y as usize]).norm() <= tol);
            while ring.len() > 1 && (centers[ring[0] as usize] - centers[ring[ring.len() - 1] as usize]).norm() <= tol {
                ring.pop();
            }
            if ring.len() < 3 {
                return None;
            }
            let c = |k: usize| &centers[ring[k] as usize];
            let area: f64 = (1..ring.len() - 1).map(|k| triangle_area(c(0), c(k), c(k + 1))).sum();
            // Below this, a degenerate contact (co-spherical generators), not a real face.
            (area > area_eps).then_some((ai, si, ring))
        })
        .collect();
    if stop() {
        return Err(IbsError::Stopped);
    }

    // Assembly: one IBS vertex per circumcentre used, so neighbouring faces share corners.
    let mut ibs = Ibs { shell, ..Default::default() };
    let mut vertex_of = vec![u32::MAX; dt.slots()];
    for (k, (ai, si, ring)) in faces.into_iter().flatten().enumerate() {
        if k % STOP_EVERY == 0 && stop() {
            return Err(IbsError::Stopped);
        }
        let ids: Vec<u32> = ring
            .iter()
            .map(|&t| {
                if vertex_of[t as usize] == u32::MAX {
                    vertex_of[t as usize] = ibs.vertices.len() as u32;
                    ibs.vertices.push(centers[t as usize]);
                }
                vertex_of[t as usize]
            })
            .collect();
        push_face(&mut ibs, &ids, &anchor[ai as usize], &source[si as usize], [ai, si]);
    }
    Ok(ibs)
}

/// Every anchor-source Delaunay edge, in (anchor, source) order as one key, with a tet around
/// it (unsorted, repeated once per tet); `of` names the vertices. In parallel over blocks of
/// tet slots, in slot order.
fn anchor_source_edges(
    dt: &Delaunay,
    of: &(dyn Fn(u32) -> Generator + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<(u64, u32)>, IbsError> {
    let blocks: Vec<Option<Vec<(u64, u32)>>> = (0..dt.slots().div_ceil(STOP_EVERY))
        .into_par_iter()
        .map(|b| {
            if stop() {
                return None;
            }
            let mut edges = Vec::new();
            for t in (b * STOP_EVERY..((b + 1) * STOP_EVERY).min(dt.slots())).map(|t| t as u32) {
                if !dt.is_alive(t) {
                    continue;
                }
                let v = dt.tet(t).v;
                for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
                    let (a, s) = match (of(v[i]), of(v[j])) {
                        (Generator::Anchor(_), Generator::Source(_)) => (v[i], v[j]),
                        (Generator::Source(_), Generator::Anchor(_)) => (v[j], v[i]),
                        _ => continue,
                    };
                    edges.push(((a as u64) << 32 | s as u64, t));
                }
            }
            Some(edges)
        })
        .collect();
    let blocks: Option<Vec<_>> = blocks.into_iter().collect();
    Ok(blocks.ok_or(IbsError::Stopped)?.concat())
}

/// The Voronoi face dual to Delaunay edge (a, b): the tetrahedra around the edge, in order,
/// starting from `start` (their circumcentres are the face's corners). `None` when the ring
/// touches the enclosing tetrahedron (the face is unbounded).
fn ring_around_edge(dt: &Delaunay, start: u32, a: u32, b: u32) -> Option<Vec<u32>> {
    let others = |t: u32| -> [u32; 2] {
        let mut o = [NONE; 2];
        let mut k = 0;
        for x in dt.tet(t).v {
            if x != a && x != b {
                o[k] = x;
                k += 1;
            }
        }
        o
    };
    let [mut c, mut d] = others(start);
    let mut t = start;
    let mut ring = Vec::with_capacity(8);
    loop {
        let tet = dt.tet(t);
        if tet.v.iter().any(|&v| dt.is_enclosing(v)) || ring.len() > 4096 {
            return None;
        }
        ring.push(t);
        // Cross the face (a, b, d), opposite c; in the next tetrahedron d plays c's part.
        let next = tet.n[tet.v.iter().position(|&v| v == c)?];
        if next == NONE {
            return None;
        }
        let [x, y] = others(next);
        (c, d) = (d, if x == d { y } else { x });
        t = next;
        if t == start {
            return Some(ring);
        }
    }
}

/// Fans a convex polygon (IBS vertex ids) into triangles, oriented from the anchor sample to
/// the source sample.
fn push_face(ibs: &mut Ibs, ids: &[u32], a: &Point3<f64>, s: &Point3<f64>, pair: [u32; 2]) {
    let p = |k: usize| ibs.vertices[ids[k] as usize];
    let normal = (p(1) - p(0)).cross(&(p(2) - p(0)));
    let flip = normal.dot(&(s - a)) < 0.0;
    for k in 1..ids.len() - 1 {
        let t = if flip { [ids[0], ids[k + 1], ids[k]] } else { [ids[0], ids[k], ids[k + 1]] };
        ibs.triangles.push(t);
        ibs.pairs.push(pair);
    }
    ibs.faces += 1;
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

    /// Two overlapping clouds of `n` points each, from a fixed sequence.
    fn clouds(n: usize) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
        let mut state = 0x9e3779b97f4a7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut cloud = |dx: f64| (0..n).map(|_| Point3::new(next() + dx, next(), next())).collect::<Vec<_>>();
        (cloud(0.0), cloud(0.7))
    }

    #[test]
    fn the_phases_after_the_delaunay_ask_the_stop_flag_inside_their_loops() {
        let (a, s) = clouds(8000);
        let calls = AtomicUsize::new(0);
        let ibs = compute_ibs_until(&a, &s, &|| {
            calls.fetch_add(1, Relaxed);
            false
        })
        .unwrap();
        let total = calls.load(Relaxed);
        // The faces' loop asks at each of its Delaunay edges (each face has one).
        assert!(total > ibs.faces, "{total} looks at the stop flag for {} faces", ibs.faces);
        // A stop seen at any look, the first, the last or one inside the faces' loop, ends the
        // build with Stopped, never with a part of the IBS.
        for k in [1, total / 2, total - ibs.faces / 2, total - 1, total] {
            let seen = AtomicUsize::new(0);
            let stopped = compute_ibs_until(&a, &s, &|| seen.fetch_add(1, Relaxed) + 1 >= k);
            assert!(matches!(stopped, Err(IbsError::Stopped)), "stop at look {k} of {total}");
        }
    }

    /// The IBS vertices within `clip` of their generating anchor sample.
    fn near_corners(ibs: &Ibs, anchor: &[Point3<f64>], clip: f64) -> Vec<Point3<f64>> {
        let mut seen = vec![false; ibs.vertices.len()];
        for (t, tri) in ibs.triangles.iter().enumerate() {
            for &v in tri {
                seen[v as usize] |= (ibs.vertices[v as usize] - anchor[ibs.pairs[t][0] as usize]).norm() <= clip;
            }
        }
        (0..ibs.vertices.len()).filter(|&v| seen[v]).map(|v| ibs.vertices[v]).collect()
    }

    /// `n` points on a bumpy sphere of radius about 1 centred at `c` (the bumps keep the samples
    /// off one common sphere, a degenerate diagram).
    fn bumpy(c: Point3<f64>, n: usize) -> Vec<Point3<f64>> {
        let (noise, _) = clouds(n);
        let unit = crate::interface::shell::fibonacci_sphere(&Point3::origin(), 1.0, n);
        unit.iter().zip(&noise).map(|(p, e)| c + p.coords * (1.0 + 0.02 * (e.x - 0.5))).collect()
    }

    /// Asserts that the corners just inside `clip` of their anchor sample in each IBS are within
    /// it in the other (a corner on the clip's edge may fall either side by rounding); returns
    /// how many `x` has.
    fn same_near_corners(x: &Ibs, y: &Ibs, anchor: &[Point3<f64>], clip: f64) -> usize {
        let close = |p: &Point3<f64>, q: &[Point3<f64>]| q.iter().any(|x| (x - p).norm() < 1e-9);
        let (x_in, y_in) = (near_corners(x, anchor, 0.999 * clip), near_corners(y, anchor, 0.999 * clip));
        let (x_all, y_all) = (near_corners(x, anchor, clip), near_corners(y, anchor, clip));
        assert!(x_in.iter().all(|p| close(p, &y_all)), "a corner of the first IBS is missing from the second");
        assert!(y_in.iter().all(|p| close(p, &x_all)), "the second IBS has a corner the first has not");
        x_in.len()
    }

    #[test]
    fn the_near_ibs_has_the_corners_of_the_full_one_within_the_clip() {
        // Two bumpy spheres a gap of 0.1 apart, clipped at 0.3: most samples are far.
        let (a, s) = (bumpy(Point3::origin(), 3000), bumpy(Point3::new(2.1, 0.3, 0.0), 2500));
        let clip = 0.3;
        let full = compute_ibs(&a, &s).unwrap();
        let near = compute_ibs_near(&a, &s, clip).unwrap();
        let (ka, ks) = crate::interface::near::near_each_other(&a, &s, 2.0 * clip);
        assert!(ka.len() < a.len() / 3 && ks.len() < s.len() / 3, "the test's clip leaves most samples out");
        assert!(near.pairs.iter().all(|p| (p[0] as usize) < a.len() && (p[1] as usize) < s.len()));
        let corners = same_near_corners(&full, &near, &a, clip);
        assert!(corners > 100, "{corners} corners within the clip");
        // Far apart, nothing is within the clip and the near IBS is empty.
        let far: Vec<_> = s.iter().map(|p| p + nalgebra::Vector3::new(5.0, 0.0, 0.0)).collect();
        assert!(compute_ibs_near(&a, &far, clip).unwrap().triangles.is_empty());
    }

    #[test]
    fn an_ibs_on_a_base_has_the_near_corners_of_compute_ibs_near() {
        let (s, clip) = (bumpy(Point3::new(2.1, 0.3, 0.0), 2500), 0.3);
        let base = IbsBase::new(&s, clip).unwrap();
        // The anchor in two frames, against the same base.
        for shift in [0.0, 0.05] {
            let a = bumpy(Point3::new(shift, 0.0, 0.02 * shift), 3000);
            let (near, on_base) = (compute_ibs_near(&a, &s, clip).unwrap(), base.ibs_near(&a).unwrap());
            assert!(on_base.pairs.iter().all(|p| (p[0] as usize) < a.len() && (p[1] as usize) < s.len()));
            let corners = same_near_corners(&near, &on_base, &a, clip);
            assert!(corners > 100, "{corners} corners within the clip");
        }
        // An anchor sample on a source sample is refused, not merged; far away, nothing is near.
        assert!(base.ibs_near(&[s[3], Point3::new(1.5, 0.0, 0.0)]).is_err());
        let far: Vec<_> = s.iter().map(|p| p - nalgebra::Vector3::new(5.0, 0.0, 0.0)).collect();
        assert!(base.ibs_near(&far).unwrap().triangles.is_empty());
        assert!(matches!(base.ibs_near(&[Point3::new(f64::NAN, 0.0, 0.0)]), Err(IbsError::NonFinite)));
    }
}
