//! The samples that can shape the near part of an IBS. A point of the IBS at distance r from its
//! two generators a (anchor) and s (source) has no sample closer than r (its sphere is empty),
//! and every sample that bounds its face there lies on that sphere, within 2r of both a and s.
//! So the part of the IBS within `clip` of its generators depends only on the samples within
//! `2 clip` of some sample of the other object: the rest can be left out of the diagram (keeping
//! the shell that closes it) without moving any of that part's corners.

use crate::geometry::Point3;
use std::collections::HashMap;

/// The indices (ascending) of the `a` samples within `reach` of some `b` sample, and of the `b`
/// samples within `reach` of some `a` sample. Grid cells of side `reach` hold one side; each
/// point looks in the 27 cells around its own (O(n) for evenly spread samples).
pub fn near_each_other(a: &[Point3<f64>], b: &[Point3<f64>], reach: f64) -> (Vec<usize>, Vec<usize>) {
    if !(reach.is_finite() && reach > 0.0) {
        return (Vec::new(), Vec::new());
    }
    (within(a, b, reach), within(b, a, reach))
}

/// The indices of `points` within `reach` of some point of `others`.
pub(super) fn within(points: &[Point3<f64>], others: &[Point3<f64>], reach: f64) -> Vec<usize> {
    let cell = |p: &Point3<f64>| -> [i64; 3] { [0, 1, 2].map(|k| (p[k] / reach).floor() as i64) };
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for (i, p) in others.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i as u32);
    }
    let r2 = reach * reach;
    (0..points.len())
        .filter(|&i| {
            let (p, c) = (&points[i], cell(&points[i]));
            (-1..=1).any(|dx| {
                (-1..=1).any(|dy| {
                    (-1..=1).any(|dz| {
                        grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz])
                            .is_some_and(|bin| bin.iter().any(|&j| (others[j as usize] - p).norm_squared() <= r2))
                    })
                })
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(a: &[Point3<f64>], b: &[Point3<f64>], reach: f64) -> Vec<usize> {
        (0..a.len()).filter(|&i| b.iter().any(|q| (a[i] - q).norm() <= reach)).collect()
    }

    fn cloud(n: usize, seed: u64, offset: f64) -> Vec<Point3<f64>> {
        // A small LCG: the test needs spread points, not good randomness.
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        (0..n).map(|_| Point3::new(next() + offset, next(), next() - 0.3 * offset)).collect()
    }

    #[test]
    fn matches_brute_force() {
        let (a, b) = (cloud(400, 1, 0.0), cloud(300, 2, 0.7));
        for reach in [0.01, 0.05, 0.2, 0.5, 3.0] {
            let (ka, kb) = near_each_other(&a, &b, reach);
            assert_eq!(ka, brute(&a, &b, reach), "a at reach {reach}");
            assert_eq!(kb, brute(&b, &a, reach), "b at reach {reach}");
        }
    }

    #[test]
    fn negative_coordinates_and_odd_reaches() {
        let a = vec![Point3::new(-1e-9, 0.0, 0.0), Point3::new(-2.0, -2.0, -2.0)];
        let b = vec![Point3::new(1e-9, 0.0, 0.0)];
        assert_eq!(near_each_other(&a, &b, 1e-6), (vec![0], vec![0]));
        assert_eq!(near_each_other(&a, &b, 0.0), (vec![], vec![]));
        assert_eq!(near_each_other(&a, &b, f64::NAN), (vec![], vec![]));
        assert_eq!(near_each_other(&a, &[], 1.0), (vec![], vec![]));
    }
}
