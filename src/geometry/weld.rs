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
    let cell = |p: &Point3<f64>| -> [i64; 3] {
        [(p.x / tolerance).floor() as i64, (p.y / tolerance).floor() as i64, (p.z / tolerance).floor() as i64]
    };
    let tol2 = tolerance * tolerance;
    let mut grid: HashMap<[i64; 3], Vec<usize>, Hasher> =
        HashMap::with_capacity_and_hasher(points.len(), Hasher::default());
    for (i, p) in points.iter().enumerate() {
        if i % STOP_EVERY == 0 && stop() {
            return None;
        }
        let c = cell(p);
        let mut rep = i;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(bucket) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &j in bucket {
                            if j < rep && (points[j] - p).norm_squared() <= tol2 {
                                rep = j;
                            }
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
    Some(map)
}

#[cfg(test)]
mod tests {
    use super::*;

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
