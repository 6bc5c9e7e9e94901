//! Merging points closer than a tolerance (scans split vertices at texture seams; Voronoi
//! generators must be distinct).

use nalgebra::Point3;
use std::collections::HashMap;

/// The grids' hash: fixed-seed (the same every run) and fast; the keys are our own cell indices.
type Hasher = foldhash::fast::FixedState;

/// For each point, the index of its representative: the first point (in input order) within
/// `tolerance` of it, found through a hash grid of cell size `tolerance` (the 27 neighbouring
/// cells are searched, so no pair closer than `tolerance` is missed). Deterministic: depends only
/// on the input order. With `tolerance <= 0`, only bit-identical points are merged.
pub fn weld_map(points: &[Point3<f64>], tolerance: f64) -> Vec<usize> {
    weld_map_until(points, tolerance, &|| false).expect("never stopped")
}

/// How many points are welded between two looks at the stop flag.
const STOP_EVERY: usize = 4096;

/// [`weld_map`], asking `stop` every few thousand points: true gives up (`None`). A million
/// samples take seconds to weld on a busy machine, and a user's Ctrl-C must not wait for them.
pub fn weld_map_until(points: &[Point3<f64>], tolerance: f64, stop: &dyn Fn() -> bool) -> Option<Vec<usize>> {
    let mut map = Vec::with_capacity(points.len());
    if tolerance <= 0.0 {
        let mut seen: HashMap<[u64; 3], usize, Hasher> =
            HashMap::with_capacity_and_hasher(points.len(), Hasher::default());
        for (i, p) in points.iter().enumerate() {
            if i % STOP_EVERY == 0 && stop() {
                return None;
            }
            let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
            map.push(*seen.entry(key).or_insert(i));
        }
        return Some(map);
    }
    // Each point's cell of side `tolerance`; a point's candidates are the kept points in the 27
    // cells around its own (wrapping, as cell indices saturate for huge coordinates) that lie
    // within `tolerance`. The cells are found through blocks of 4 x 4 x 4 cells: the cells next to
    // a point's lie in 1 or 2 blocks along each axis (1.5 on average), so a point costs about
    // 3.4 hash look-ups, not 27, and a block's points are chained through `next` without a
    // vector of their own.
    let cell = |p: &Point3<f64>| -> [i64; 3] {
        [(p.x / tolerance).floor() as i64, (p.y / tolerance).floor() as i64, (p.z / tolerance).floor() as i64]
    };
    let tol2 = tolerance * tolerance;
    const END: u32 = u32::MAX;
    let mut first: HashMap<[i64; 3], u32, Hasher> = HashMap::with_capacity_and_hasher(points.len(), Hasher::default());
    assert!(points.len() < END as usize, "more points than u32 numbers");
    let mut next = vec![END; points.len()];
    // The distinct blocks holding cells c - 1, c and c + 1 along one axis.
    let blocks = |c: i64| -> ([i64; 3], usize) {
        let [a, b, d] = [c.wrapping_sub(1) >> 2, c >> 2, c.wrapping_add(1) >> 2];
        match (a == b, b == d) {
            (true, true) => ([a, a, a], 1),
            (true, false) | (false, true) => ([a, d, d], 2),
            (false, false) => ([a, b, d], 3),
        }
    };
    let near = |a: i64, b: i64| a.wrapping_sub(b).wrapping_add(1) as u64 <= 2;
    for (i, p) in points.iter().enumerate() {
        if i % STOP_EVERY == 0 && stop() {
            return None;
        }
        let c = cell(p);
        let ([bx, by, bz], [nx, ny, nz]) = {
            let (x, y, z) = (blocks(c[0]), blocks(c[1]), blocks(c[2]));
            ([x.0, y.0, z.0], [x.1, y.1, z.1])
        };
        let mut rep = i;
        for &x in &bx[..nx] {
            for &y in &by[..ny] {
                for &z in &bz[..nz] {
                    let Some(&head) = first.get(&[x, y, z]) else { continue };
                    let mut j = head;
                    while j != END {
                        let k = j as usize;
                        let d = cell(&points[k]);
                        if k < rep
                            && near(d[0], c[0])
                            && near(d[1], c[1])
                            && near(d[2], c[2])
                            && (points[k] - p).norm_squared() <= tol2
                        {
                            rep = k;
                        }
                        j = next[k];
                    }
                }
            }
        }
        if rep == i {
            let head = first.entry([c[0] >> 2, c[1] >> 2, c[2] >> 2]).or_insert(END);
            next[i] = *head;
            *head = i as u32;
        }
        map.push(rep);
    }
    Some(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain search [`weld_map`] must agree with: every one of the 27 cells around a point's
    /// looked up, each cell's kept points in a vector.
    fn weld_map_27(points: &[Point3<f64>], tolerance: f64) -> Vec<usize> {
        let cell = |p: &Point3<f64>| -> [i64; 3] {
            [(p.x / tolerance).floor() as i64, (p.y / tolerance).floor() as i64, (p.z / tolerance).floor() as i64]
        };
        let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        let mut map = Vec::new();
        for (i, p) in points.iter().enumerate() {
            let c = cell(p);
            let mut rep = i;
            for dx in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dz in -1i64..=1 {
                        let key = [c[0].wrapping_add(dx), c[1].wrapping_add(dy), c[2].wrapping_add(dz)];
                        for &j in grid.get(&key).into_iter().flatten() {
                            if j < rep && (points[j] - p).norm_squared() <= tolerance * tolerance {
                                rep = j;
                            }
                        }
                    }
                }
            }
            if rep == i {
                grid.entry(c).or_default().push(i);
            }
            map.push(rep);
        }
        map
    }

    #[test]
    fn the_block_search_agrees_with_the_27_cell_search() {
        let mut state = 0x9e3779b97f4a7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for (scale, tolerance) in [(1e-2, 1e-3), (1e-2, 4e-3), (1.0, 1e-6), (-3e-3, 1e-3), (1e30, 1e-300), (5e15, 1.0)]
        {
            // Clusters of near points around a few centres, on both sides of the origin.
            let centres: Vec<Point3<f64>> =
                (0..30).map(|_| Point3::new(next() - 0.5, next() - 0.5, next() - 0.5) * scale).collect();
            let pts: Vec<Point3<f64>> = (0..3000)
                .map(|k| {
                    let c = centres[k % centres.len()];
                    let jitter = Point3::new(next() - 0.5, next() - 0.5, next() - 0.5) * (3.0 * tolerance);
                    Point3::from(c.coords + jitter.coords)
                })
                .collect();
            assert_eq!(weld_map(&pts, tolerance), weld_map_27(&pts, tolerance), "scale {scale}, tolerance {tolerance}");
        }
    }

    #[test]
    fn merges_close_points_only() {
        let pts = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(1e-9, 0.0, 0.0),
            Point3::new(1.0, 0.0, 5e-10),
            Point3::new(0.5, 0.0, 0.0),
        ];
        assert_eq!(weld_map(&pts, 1e-8), vec![0, 1, 0, 1, 4]);
        assert_eq!(weld_map(&pts, 0.0), vec![0, 1, 2, 3, 4]);
    }

    #[test]
    fn a_stop_gives_up_and_no_stop_changes_nothing() {
        let pts: Vec<_> = (0..10_000).map(|i| Point3::new(i as f64 * 1e-3, 0.0, 0.0)).collect();
        assert_eq!(weld_map_until(&pts, 1e-4, &|| true), None);
        assert_eq!(weld_map_until(&pts, 0.0, &|| true), None);
        assert_eq!(weld_map_until(&pts, 1e-4, &|| false), Some(weld_map(&pts, 1e-4)));
    }

    #[test]
    fn agrees_with_brute_force() {
        // Points on a jittered lattice so many pairs straddle cell borders.
        let mut pts = Vec::new();
        for i in 0..400u32 {
            let h = i.wrapping_mul(2654435761);
            let f = |k: u32| ((h >> k) & 0xff) as f64 * 1e-3;
            pts.push(Point3::new(f(0), f(8), f(16)));
        }
        let tol = 4e-3;
        let map = weld_map(&pts, tol);
        for (i, &r) in map.iter().enumerate() {
            // The representative is the earliest *kept* point within tolerance.
            let expected = (0..=i).find(|&j| map[j] == j && (pts[j] - pts[i]).norm() <= tol).unwrap_or(i);
            assert_eq!(r, expected, "point {i}");
        }
    }
}
