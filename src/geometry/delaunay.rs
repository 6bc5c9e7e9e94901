//! Incremental 3D Delaunay tetrahedralisation (Bowyer-Watson) on Shewchuk's adaptive exact
//! predicates (`robust` crate), for the Voronoi diagram behind the IBS (its dual).
//!
//! A point is inserted by walking to the tetrahedron that contains it, growing the cavity of
//! tetrahedra whose open circumsphere contains it, and starring the cavity from the point. Ties
//! (co-spherical points: samples of a flat face, a regular lattice) are not conflicts, so every
//! decision is exact and consistent, and the cavity is star-shaped; a boundary face the point
//! does not see strictly (impossible in exact arithmetic, checked anyway) grows the cavity.
//! Points are inserted in Morton (Z-curve) order so each walk is short, and the whole thing is
//! sequential: the same input gives the same tetrahedra on any machine.
//!
//! A big enclosing tetrahedron of four extra vertices makes every input point interior; tets
//! touching those vertices lie outside the input's convex hull region and are reported as such.

use nalgebra::Point3;
use robust::{insphere, orient3d, Coord3D};

/// For indices i != k of a tet, the two remaining indices.
const OTHER_TWO: [[[usize; 2]; 4]; 4] = {
    let mut t = [[[0; 2]; 4]; 4];
    let mut i = 0;
    while i < 4 {
        let mut k = 0;
        while k < 4 {
            let mut m = 0;
            let mut j = 0;
            while j < 4 {
                if j != i && j != k && m < 2 {
                    t[i][k][m] = j;
                    m += 1;
                }
                j += 1;
            }
            k += 1;
        }
        i += 1;
    }
    t
};

/// "No neighbour": a face of the enclosing tetrahedron.
pub const NONE: u32 = u32::MAX;

/// A tetrahedron: vertices with positive orientation, and the neighbour opposite each vertex.
#[derive(Clone, Copy, Debug)]
pub struct Tet {
    pub v: [u32; 4],
    pub n: [u32; 4],
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DelaunayError {
    #[error("point {0} coincides with an earlier point; merge duplicates first")]
    Duplicate(usize),
    #[error("a coordinate is NaN or infinite")]
    NonFinite,
    #[error("internal inconsistency while inserting point {0}")]
    Internal(usize),
    #[error("stopped before it was complete")]
    Stopped,
}

impl DelaunayError {
    fn renumbered(self, order: &[usize]) -> Self {
        match self {
            DelaunayError::Duplicate(i) => DelaunayError::Duplicate(order[i]),
            DelaunayError::Internal(i) => DelaunayError::Internal(order[i]),
            e => e,
        }
    }
}

#[derive(Clone)]
pub struct Delaunay {
    points: Vec<[f64; 3]>,
    n_input: usize,
    /// Every tet slot with what the insertion reads beside it, in one place so that visiting a
    /// neighbour touches one cache line or two, not one per field.
    slots: Vec<Slot>,
    free: Vec<u32>,
    epoch: u32,
    edges: EdgeTable,
    /// Buffers of one insertion, kept so that none allocates.
    cavity: Vec<u32>,
    boundary: Vec<(u32, usize)>,
}

/// A tet slot: the tet, its cached circumsphere (centre, r^2, error bound; NaN r^2 until first
/// needed), the search stamp of the insertion that last visited it, and whether it is live.
#[derive(Clone, Copy)]
struct Slot {
    tet: Tet,
    sphere: [f64; 5],
    stamp: u32,
    alive: bool,
}

impl Slot {
    fn new(tet: Tet) -> Self {
        Slot { tet, sphere: [f64::NAN; 5], stamp: 0, alive: true }
    }
}

/// Open-addressing table pairing the faces of new tets that share an edge of the cavity
/// boundary; slots are invalidated by generation, so nothing is cleared between insertions.
/// A slot holds its key, value and generation together: a probe reads one cache line.
#[derive(Clone, Default)]
struct EdgeTable {
    slots: Vec<EdgeSlot>,
    gen: u32,
    mask: usize,
}

#[derive(Clone, Copy, Default)]
struct EdgeSlot {
    key: [u32; 2],
    tet: u32,
    face: u8,
    gen: u32,
}

impl EdgeTable {
    fn reset(&mut self, entries: usize) {
        let want = (entries * 2).next_power_of_two().max(64);
        if self.slots.len() < want {
            self.slots = vec![EdgeSlot::default(); want];
            self.mask = want - 1;
        }
        self.gen += 1;
    }

    /// Takes the entry stored under `key` if there is one, else stores `val` under it.
    fn pair(&mut self, key: [u32; 2], val: (u32, u8)) -> Option<(u32, u8)> {
        let mut h = (key[0].wrapping_mul(0x9E37_79B1) ^ key[1].wrapping_mul(0x85EB_CA77)) as usize & self.mask;
        loop {
            let slot = &mut self.slots[h];
            if slot.gen != self.gen {
                *slot = EdgeSlot { key, tet: val.0, face: val.1, gen: self.gen };
                return None;
            }
            if slot.key == key {
                // Each edge is shared by exactly two new faces: the slot is spent after this.
                slot.key = [NONE, NONE];
                return Some((slot.tet, slot.face));
            }
            h = (h + 1) & self.mask;
        }
    }
}

fn c(p: &[f64; 3]) -> Coord3D<f64> {
    Coord3D { x: p[0], y: p[1], z: p[2] }
}

impl Delaunay {
    /// Tetrahedralises distinct, finite points.
    pub fn new(input: &[Point3<f64>]) -> Result<Self, DelaunayError> {
        Self::new_until(input, &|| false)
    }

    /// [`Self::new`], asking `stop` every few thousand insertions: true gives up
    /// ([`DelaunayError::Stopped`]), so a user's Ctrl-C does not wait for a million points.
    pub fn new_until(input: &[Point3<f64>], stop: &dyn Fn() -> bool) -> Result<Self, DelaunayError> {
        if input.iter().any(|p| !p.coords.iter().all(|x| x.is_finite())) {
            return Err(DelaunayError::NonFinite);
        }
        let n_input = input.len();
        let (lo, hi) = crate::geometry::bounding_box(input).unwrap_or((Point3::origin(), Point3::origin()));
        // Points are stored in insertion (Morton) order, so that neighbours in space are
        // neighbours in memory; vertex ids are mapped back to input indices at the end.
        let order = morton_order(input, &lo, &hi);
        let mut points: Vec<[f64; 3]> = order.iter().map(|&i| [input[i].x, input[i].y, input[i].z]).collect();
        let center = nalgebra::center(&lo, &hi);
        let r = ((hi - lo).norm() * 0.5).max(1e-9);
        // Vertices of a regular tetrahedron far enough that its faces do not disturb the
        // triangulation anywhere near the input.
        let k = 10.0 * r;
        for s in [[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]] {
            points.push([center.x + k * s[0], center.y + k * s[1], center.z + k * s[2]]);
        }
        let sv = n_input as u32;
        let mut v = [sv, sv + 1, sv + 2, sv + 3];
        if orient3d(
            c(&points[v[0] as usize]),
            c(&points[v[1] as usize]),
            c(&points[v[2] as usize]),
            c(&points[v[3] as usize]),
        ) < 0.0
        {
            v.swap(0, 1);
        }
        let mut dt = Delaunay {
            points,
            n_input,
            // About 6.5 tets a point at the end (surface samples), so this seldom grows.
            slots: Vec::with_capacity(7 * n_input + 16),
            free: Vec::new(),
            epoch: 0,
            edges: EdgeTable::default(),
            cavity: Vec::new(),
            boundary: Vec::new(),
        };
        dt.slots.push(Slot::new(Tet { v, n: [NONE; 4] }));
        dt.insert_in(0, n_input, 0, stop).map_err(|e| e.renumbered(&order))?;
        dt.renumber(&order);
        Ok(dt)
    }

    /// This tetrahedralisation with `more` points inserted: vertex `input_len() + k` of the
    /// result is `more[k]`, and the enclosing vertices follow them. The points must lie well
    /// inside the enclosing tetrahedron (within a few diagonals of the first input's box); one
    /// outside it is an [`DelaunayError::Internal`] error. The result is the Delaunay
    /// tetrahedralisation of all the points, up to the choices among co-spherical ties (which
    /// depend on the order of insertion) and the tets of the enclosure's region.
    pub fn extended_until(&self, more: &[Point3<f64>], stop: &dyn Fn() -> bool) -> Result<Self, DelaunayError> {
        if more.iter().any(|p| !p.coords.iter().all(|x| x.is_finite())) {
            return Err(DelaunayError::NonFinite);
        }
        let (nb, nm) = (self.n_input, more.len());
        let Some((lo, hi)) = crate::geometry::bounding_box(more) else { return Ok(self.clone()) };
        let order = morton_order(more, &lo, &hi);
        let mut dt = self.clone();
        dt.points.extend(order.iter().map(|&i| [more[i].x, more[i].y, more[i].z]));
        dt.slots.reserve(7 * nm);
        let start = (0..dt.slots.len() as u32).rev().find(|&t| dt.is_alive(t)).ok_or(DelaunayError::Internal(0))?;
        // Internal ids: the input, the four enclosing vertices, then `more` in insertion order;
        // the result's: the input, `more` in its own order, then the enclosing vertices.
        let to_result = |v: u32| -> u32 {
            let v = v as usize;
            (if v < nb {
                v
            } else if v < nb + 4 {
                nb + nm + (v - nb)
            } else {
                nb + order[v - nb - 4]
            }) as u32
        };
        dt.insert_in(nb + 4, nm, start, stop).map_err(|e| match e {
            DelaunayError::Duplicate(i) => DelaunayError::Duplicate(to_result(i as u32) as usize),
            DelaunayError::Internal(i) => DelaunayError::Internal(to_result(i as u32) as usize),
            e => e,
        })?;
        for s in &mut dt.slots {
            s.tet.v = s.tet.v.map(to_result);
        }
        let mut points = dt.points.clone();
        for (v, p) in dt.points.iter().enumerate() {
            points[to_result(v as u32) as usize] = *p;
        }
        dt.points = points;
        dt.n_input = nb + nm;
        Ok(dt)
    }

    /// Inserts the `count` points stored from internal id `first` on, in their order, the first
    /// walk starting at tet `start`; asks `stop` every few thousand.
    fn insert_in(
        &mut self,
        first: usize,
        count: usize,
        start: u32,
        stop: &dyn Fn() -> bool,
    ) -> Result<(), DelaunayError> {
        let mut last = start;
        for k in 0..count {
            if k % 4096 == 0 && stop() {
                return Err(DelaunayError::Stopped);
            }
            last = self.insert((first + k) as u32, last)?;
        }
        Ok(())
    }

    /// Replaces internal (Morton) vertex ids by input indices.
    fn renumber(&mut self, order: &[usize]) {
        let map = |v: u32| if (v as usize) < order.len() { order[v as usize] as u32 } else { v };
        for s in &mut self.slots {
            s.tet.v = s.tet.v.map(map);
        }
        let mut points = self.points.clone();
        for (k, &i) in order.iter().enumerate() {
            points[i] = self.points[k];
        }
        self.points = points;
    }

    pub fn input_len(&self) -> usize {
        self.n_input
    }

    /// Whether vertex `v` is one of the four enclosing vertices.
    pub fn is_enclosing(&self, v: u32) -> bool {
        v as usize >= self.n_input
    }

    pub fn point(&self, v: u32) -> [f64; 3] {
        self.points[v as usize]
    }

    /// Live tetrahedra with their indices (neighbour indices refer to these).
    pub fn tets(&self) -> impl Iterator<Item = (u32, &Tet)> {
        self.slots.iter().enumerate().filter(|(_, s)| s.alive).map(|(i, s)| (i as u32, &s.tet))
    }

    /// Number of tet slots (live or not): tet ids are below it.
    pub fn slots(&self) -> usize {
        self.slots.len()
    }

    pub fn is_alive(&self, t: u32) -> bool {
        self.slots[t as usize].alive
    }

    pub fn tet(&self, t: u32) -> &Tet {
        &self.slots[t as usize].tet
    }

    /// Circumcentre of tetrahedron `t`.
    pub fn circumcenter(&self, t: u32) -> Point3<f64> {
        let [a, b, cc, d] = self.slots[t as usize].tet.v.map(|v| nalgebra::Vector3::from(self.points[v as usize]));
        let (b, cc, d) = (b - a, cc - a, d - a);
        let num = b.norm_squared() * cc.cross(&d) + cc.norm_squared() * d.cross(&b) + d.norm_squared() * b.cross(&cc);
        Point3::from(a + num / (2.0 * b.dot(&cc.cross(&d))))
    }

    #[inline]
    fn corner(&self, t: &Tet, k: usize, i: usize, p: &[f64; 3]) -> Coord3D<f64> {
        if k == i {
            c(p)
        } else {
            c(&self.points[t.v[k] as usize])
        }
    }

    #[inline]
    fn orient_with(&self, t: &Tet, i: usize, p: &[f64; 3]) -> f64 {
        orient3d(self.corner(t, 0, i, p), self.corner(t, 1, i, p), self.corner(t, 2, i, p), self.corner(t, 3, i, p))
    }

    /// Whether `p` is strictly inside the circumsphere of `t`. A floating-point filter on the
    /// tet's cached circumsphere decides when its margin is far above the error bound of the
    /// cached centre; otherwise the exact predicate does.
    #[inline]
    fn in_conflict(&mut self, t: u32, p: &[f64; 3]) -> bool {
        let mut sphere = self.slots[t as usize].sphere;
        if sphere[3].is_nan() {
            sphere = self.sphere_of(t);
            self.slots[t as usize].sphere = sphere;
        }
        let d2 = (p[0] - sphere[0]).powi(2) + (p[1] - sphere[1]).powi(2) + (p[2] - sphere[2]).powi(2);
        let margin = sphere[3] - d2;
        let tol = sphere[4] * (2.0 * (d2 + sphere[3])).sqrt() + 1e-13 * (d2 + sphere[3]);
        if margin > tol {
            return true;
        }
        if margin < -tol {
            return false;
        }
        let tet = &self.slots[t as usize].tet;
        let q = |k: usize| c(&self.points[tet.v[k] as usize]);
        insphere(q(0), q(1), q(2), q(3), c(p)) > 0.0
    }

    /// Centre, squared radius and a generous bound on twice the centre's error:
    /// 1e-12 L max(1, L^3 / |det|), with L = 2 max |v_k - v_0| bounding the longest edge
    /// (ill-conditioned slivers get a wide band, so they always reach the exact predicate).
    fn sphere_of(&self, t: u32) -> [f64; 5] {
        let v = &self.slots[t as usize].tet.v;
        let a = self.points[v[0] as usize];
        let rel = |k: usize| {
            let q = self.points[v[k] as usize];
            [q[0] - a[0], q[1] - a[1], q[2] - a[2]]
        };
        let (b, c, d) = (rel(1), rel(2), rel(3));
        let cross = |x: [f64; 3], y: [f64; 3]| {
            [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]]
        };
        let n2 = |x: [f64; 3]| x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
        let (cd, db, bc) = (cross(c, d), cross(d, b), cross(b, c));
        let det = b[0] * cd[0] + b[1] * cd[1] + b[2] * cd[2];
        let (nb, nc, nd) = (n2(b), n2(c), n2(d));
        let inv = 0.5 / det;
        let off = [0, 1, 2].map(|k| (nb * cd[k] + nc * db[k] + nd * bc[k]) * inv);
        let l2 = 4.0 * nb.max(nc).max(nd);
        let l = l2.sqrt();
        let err = 2e-12 * l * (l2 * l / det.abs()).max(1.0);
        let r2 = n2(off);
        if !(err.is_finite() && r2.is_finite()) {
            return [0.0, 0.0, 0.0, 0.0, f64::INFINITY]; // always the exact test
        }
        [a[0] + off[0], a[1] + off[1], a[2] + off[2], r2, err]
    }

    /// Visibility walk from `start` to a tetrahedron containing `p`. The face order rotates
    /// with the step count, which prevents cycling without randomness.
    fn locate(&self, p: &[f64; 3], start: u32, pi: usize) -> Result<u32, DelaunayError> {
        let mut t = start;
        let mut steps = 0usize;
        'walk: loop {
            if steps > 4 * self.slots.len() + 16 {
                return Err(DelaunayError::Internal(pi));
            }
            let tet = &self.slots[t as usize].tet;
            for k in 0..4 {
                let i = (k + steps) % 4;
                if self.orient_with(tet, i, p) < 0.0 {
                    if tet.n[i] == NONE {
                        return Err(DelaunayError::Internal(pi));
                    }
                    t = tet.n[i];
                    steps += 1;
                    continue 'walk;
                }
            }
            return Ok(t);
        }
    }

    fn insert(&mut self, pi: u32, start: u32) -> Result<u32, DelaunayError> {
        let p = self.points[pi as usize];
        let t0 = self.locate(&p, start, pi as usize)?;
        if self.slots[t0 as usize].tet.v.iter().any(|&v| self.points[v as usize] == p) {
            return Err(DelaunayError::Duplicate(pi as usize));
        }
        if !self.in_conflict(t0, &p) {
            return Err(DelaunayError::Internal(pi as usize));
        }
        // Conflict region by breadth-first search; a slot's stamp marks conflict tets with
        // `epoch` and tets already found free of conflict with `epoch + 1`, so none is tested
        // twice.
        self.epoch += 2;
        let epoch = self.epoch;
        let (mut cavity, mut boundary) = (std::mem::take(&mut self.cavity), std::mem::take(&mut self.boundary));
        cavity.clear();
        boundary.clear();
        cavity.push(t0);
        self.slots[t0 as usize].stamp = epoch;
        let mut k = 0;
        while k < cavity.len() {
            let t = cavity[k];
            k += 1;
            for i in 0..4 {
                let nb = self.slots[t as usize].tet.n[i];
                let conflict = nb != NONE
                    && match self.slots[nb as usize].stamp {
                        s if s == epoch => continue,
                        s if s == epoch + 1 => false,
                        _ => {
                            let c = self.in_conflict(nb, &p);
                            self.slots[nb as usize].stamp = if c { epoch } else { epoch + 1 };
                            c
                        }
                    };
                if conflict {
                    // Its neighbours are tested next: ask for their slots now.
                    for &m in &self.slots[nb as usize].tet.n {
                        self.prefetch(m);
                    }
                    cavity.push(nb);
                } else {
                    boundary.push((t, i));
                }
            }
        }
        let result = self.star(pi, &cavity, &boundary);
        self.free.extend_from_slice(&cavity);
        (self.cavity, self.boundary) = (cavity, boundary);
        result
    }

    /// Replaces the `cavity` by the tets joining `pi` to each of its `boundary` faces (a cavity
    /// tet and the index of the vertex opposite the face); returns one of the new tets.
    fn star(&mut self, pi: u32, cavity: &[u32], boundary: &[(u32, usize)]) -> Result<u32, DelaunayError> {
        // In exact arithmetic, with ties counted as no conflict, p strictly sees every boundary
        // face (the conflict region of a Delaunay tetrahedralisation is star-shaped and p
        // cannot be co-planar with a boundary face); the tests check the result's orientation.
        // Slots of this cavity are recycled only from the next insertion on, so that the ids
        // read below (boundary tets, outer neighbours' links) stay unambiguous.
        for &t in cavity {
            self.slots[t as usize].alive = false;
        }
        // New tets: each boundary face joined to p. Faces through p are matched by their edge.
        self.edges.reset(boundary.len() * 3);
        let mut unpaired = 0i64;
        let mut last = NONE;
        for &(t, i) in boundary {
            let old = self.slots[t as usize].tet;
            let mut v = old.v;
            v[i] = pi;
            let outer = old.n[i];
            let mut n = [NONE; 4];
            n[i] = outer;
            let nt = self.allocate(Tet { v, n });
            if outer != NONE {
                let o = &mut self.slots[outer as usize].tet;
                let j = (0..4).find(|&j| o.n[j] == t).ok_or(DelaunayError::Internal(pi as usize))?;
                o.n[j] = nt;
            }
            for k in (0..4).filter(|&k| k != i) {
                // The face opposite k holds p and the edge of the two indices other than i, k.
                let [j1, j2] = OTHER_TWO[i][k];
                let e = if v[j1] < v[j2] { [v[j1], v[j2]] } else { [v[j2], v[j1]] };
                if let Some((ot, ok)) = self.edges.pair(e, (nt, k as u8)) {
                    self.slots[nt as usize].tet.n[k] = ot;
                    self.slots[ot as usize].tet.n[ok as usize] = nt;
                    unpaired -= 1;
                } else {
                    unpaired += 1;
                }
            }
            last = nt;
        }
        if unpaired != 0 {
            return Err(DelaunayError::Internal(pi as usize));
        }
        Ok(last)
    }

    /// Starts loading slot `t` into the cache. The cavity's search waits mostly on its
    /// neighbours' slots; asking for them while the current tet is tested overlaps the waits.
    #[inline(always)]
    fn prefetch(&self, t: u32) {
        #[cfg(not(target_arch = "x86_64"))]
        let _ = t;
        #[cfg(target_arch = "x86_64")]
        if let Some(s) = self.slots.get(t as usize) {
            use core::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let p = (s as *const Slot).cast::<i8>();
            // SAFETY: SSE is part of x86_64, and a prefetch is a hint: it reads nothing into
            // the program and never faults. A slot spans two cache lines (80 bytes).
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>(p);
                _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64));
            }
        }
    }

    fn allocate(&mut self, tet: Tet) -> u32 {
        if let Some(t) = self.free.pop() {
            let slot = &mut self.slots[t as usize];
            (slot.tet, slot.sphere[3], slot.alive) = (tet, f64::NAN, true);
            t
        } else {
            self.slots.push(Slot::new(tet));
            (self.slots.len() - 1) as u32
        }
    }
}

/// Biased randomised insertion order (BRIO, Amenta, Choi and Rote 2003): points in a fixed
/// pseudo-random order are split into rounds of doubling size, each round sorted along a Z-order
/// curve. Randomness keeps cavities small; the curve keeps walks short and memory local. The
/// shuffle is seeded by a constant, so the order is a pure function of the input.
fn morton_order(points: &[Point3<f64>], lo: &Point3<f64>, hi: &Point3<f64>) -> Vec<usize> {
    use rand::{seq::SliceRandom, SeedableRng};
    let mut shuffled: Vec<usize> = (0..points.len()).collect();
    shuffled.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0x00D1_7A00));
    let mut rounds = Vec::new();
    let mut end = shuffled.len();
    while end > 0 {
        let start = if end > 64 { end / 2 } else { 0 };
        rounds.push(start..end);
        end = start;
    }
    let mut order = Vec::with_capacity(points.len());
    for r in rounds.into_iter().rev() {
        let mut round: Vec<usize> = shuffled[r].to_vec();
        let keys = super::order::z_keys(points, &round, lo, hi, 21);
        let mut keyed: Vec<(u64, usize)> = keys.into_iter().zip(round.drain(..)).collect();
        keyed.sort_unstable();
        order.extend(keyed.into_iter().map(|(_, i)| i));
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The empty-sphere property checked by brute force, plus mutual neighbour links and
    /// positive orientation.
    fn check(points: &[Point3<f64>]) {
        check_dt(&Delaunay::new(points).unwrap(), points);
    }

    /// [`check`] of `dt`, a tetrahedralisation of `points`.
    fn check_dt(dt: &Delaunay, points: &[Point3<f64>]) {
        assert_eq!(dt.input_len(), points.len());
        assert!(points.iter().enumerate().all(|(k, p)| dt.point(k as u32) == [p.x, p.y, p.z]));
        let mut count = 0;
        for (t, tet) in dt.tets() {
            count += 1;
            let q = tet.v.map(|v| c(&dt.point(v)));
            assert!(orient3d(q[0], q[1], q[2], q[3]) > 0.0);
            for i in 0..4 {
                let nb = tet.n[i];
                if nb != NONE {
                    assert!(dt.tet(nb).n.contains(&t), "neighbour links are mutual");
                }
            }
            if tet.v.iter().all(|&v| !dt.is_enclosing(v)) {
                for (k, p) in points.iter().enumerate() {
                    if !tet.v.contains(&(k as u32)) {
                        assert!(insphere(q[0], q[1], q[2], q[3], c(&[p.x, p.y, p.z])) <= 0.0, "empty circumsphere");
                    }
                }
            }
        }
        assert!(count >= points.len());
    }

    #[test]
    fn random_points_are_delaunay() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let pts: Vec<Point3<f64>> = (0..400).map(|_| Point3::new(rng.random(), rng.random(), rng.random())).collect();
        check(&pts);
    }

    #[test]
    fn lattice_and_coplanar_points_are_delaunay() {
        let mut pts = Vec::new();
        for i in 0..6 {
            for j in 0..6 {
                for k in 0..4 {
                    pts.push(Point3::new(i as f64, j as f64, k as f64));
                }
            }
        }
        check(&pts);
        let flat: Vec<Point3<f64>> = (0..100)
            .map(|i| Point3::new((i % 10) as f64, (i / 10) as f64, 0.0))
            .chain([Point3::new(4.5, 4.5, 1.0)])
            .collect();
        check(&flat);
    }

    /// The tets away from the enclosure (circumradius below `r`) as sorted vertex quadruples.
    fn inner_tets(dt: &Delaunay, r: f64) -> Vec<[u32; 4]> {
        let mut tets: Vec<[u32; 4]> = dt
            .tets()
            .filter(|(t, tet)| {
                let centre = dt.circumcenter(*t);
                tet.v.iter().all(|&v| !dt.is_enclosing(v)) && (centre - Point3::from(dt.point(tet.v[0]))).norm() < r
            })
            .map(|(_, tet)| {
                let mut v = tet.v;
                v.sort_unstable();
                v
            })
            .collect();
        tets.sort_unstable();
        tets
    }

    #[test]
    fn an_extended_tetrahedralisation_is_delaunay_and_that_of_all_its_points() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let pts: Vec<Point3<f64>> = (0..500).map(|_| Point3::new(rng.random(), rng.random(), rng.random())).collect();
        let base = Delaunay::new(&pts[..300]).unwrap();
        let dt = base.extended_until(&pts[300..], &|| false).unwrap();
        check_dt(&dt, &pts);
        let whole = Delaunay::new(&pts).unwrap();
        let (a, b) = (inner_tets(&dt, 0.5), inner_tets(&whole, 0.5));
        assert!(a.len() > 2000, "{} inner tets", a.len());
        assert_eq!(a, b, "the same tets as one built at once");
        // The base is left as it was; nothing to add gives it back.
        check_dt(&base, &pts[..300]);
        assert_eq!(inner_tets(&base.extended_until(&[], &|| false).unwrap(), 0.5), inner_tets(&base, 0.5));
    }

    #[test]
    fn extending_by_a_duplicate_or_a_far_point_is_an_error() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let pts: Vec<Point3<f64>> = (0..50).map(|_| Point3::new(rng.random(), rng.random(), rng.random())).collect();
        let base = Delaunay::new(&pts).unwrap();
        let more = [Point3::new(0.5, 0.5, 0.5), pts[7]];
        assert!(matches!(base.extended_until(&more, &|| false), Err(DelaunayError::Duplicate(_))));
        let far = [Point3::new(1e6, 0.0, 0.0)];
        assert!(matches!(base.extended_until(&far, &|| false), Err(DelaunayError::Internal(_))));
        let nan = [Point3::new(f64::NAN, 0.0, 0.0)];
        assert_eq!(base.extended_until(&nan, &|| false).err(), Some(DelaunayError::NonFinite));
        assert_eq!(base.extended_until(&more[..1], &|| true).err(), Some(DelaunayError::Stopped));
    }

    #[test]
    fn duplicates_are_rejected() {
        let pts = vec![Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 0.0, 0.0)];
        assert!(matches!(Delaunay::new(&pts), Err(DelaunayError::Duplicate(_))));
    }
}
