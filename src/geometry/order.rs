//! Orders and subsets of point lists: z-order (Morton) keys, spatial sorting, even strides.
//! Pure functions of their input, so every order is deterministic.

use super::Point3;

/// Z-order keys (`bits` bits per axis, at most 21, over the box `lo`..`hi`) of `points[i]` for
/// each `i` in `which`. Interleaving the bits of the three quantised coordinates makes points
/// close in space close in key, mostly.
pub fn z_keys(points: &[Point3<f64>], which: &[usize], lo: &Point3<f64>, hi: &Point3<f64>, bits: u32) -> Vec<u64> {
    let top = ((1u64 << bits.min(21)) - 1) as f64;
    let ext = (hi - lo).map(|e| if e > 0.0 { e } else { 1.0 });
    let spread = |mut x: u64| {
        // Two zero bits between each of the 21 bits of x.
        x &= 0x1f_ffff;
        x = (x | x << 32) & 0x1f00000000ffff;
        x = (x | x << 16) & 0x1f0000ff0000ff;
        x = (x | x << 8) & 0x100f00f00f00f00f;
        x = (x | x << 4) & 0x10c30c30c30c30c3;
        (x | x << 2) & 0x1249249249249249
    };
    let key = |p: &Point3<f64>| {
        let q = |k: usize| (((p[k] - lo[k]) / ext[k]).clamp(0.0, 1.0) * top) as u64;
        spread(q(0)) | spread(q(1)) << 1 | spread(q(2)) << 2
    };
    which.iter().map(|&i| key(&points[i])).collect()
}

/// The permutation that sorts `points` along a z-order curve (10 bits per axis) over their
/// bounding box (ties by index). Consecutive queries in this order walk nearby parts of a BVH,
/// which keeps it in cache.
pub fn z_order(points: &[Point3<f64>]) -> Vec<usize> {
    let Some((lo, hi)) = super::bounding_box(points) else { return Vec::new() };
    let all: Vec<usize> = (0..points.len()).collect();
    let keys = z_keys(points, &all, &lo, &hi, 10);
    let mut order = all;
    order.sort_by_key(|&k| (keys[k], k));
    order
}

/// `points` reordered along a z-order curve (see [`z_order`]); sums over them are unchanged up
/// to rounding.
pub fn spatially_ordered(points: &[Point3<f64>]) -> Vec<Point3<f64>> {
    z_order(points).into_iter().map(|k| points[k]).collect()
}

/// At most `n` indices of a list of `len`, by an even stride (deterministic, spread over it).
pub fn evenly_strided_indices(len: usize, n: usize) -> Vec<usize> {
    if len <= n {
        return (0..len).collect();
    }
    (0..n).map(|k| k * len / n).collect()
}

/// At most `n` points from `points`, by an even stride.
pub fn evenly_strided(points: &[Point3<f64>], n: usize) -> Vec<Point3<f64>> {
    evenly_strided_indices(points.len(), n).into_iter().map(|i| points[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strides_are_even_and_bounded() {
        assert_eq!(evenly_strided_indices(3, 5), vec![0, 1, 2]);
        assert_eq!(evenly_strided_indices(10, 4), vec![0, 2, 5, 7]);
    }

    #[test]
    fn z_order_is_a_permutation_that_keeps_neighbours_close() {
        // A 8x8x8 lattice shuffled: in z-order, consecutive points are mostly neighbours.
        let mut points = Vec::new();
        for i in 0..8 {
            for j in 0..8 {
                for k in 0..8 {
                    points.push(Point3::new(((i * 37 + j * 11 + k * 5) % 8) as f64, j as f64, k as f64));
                }
            }
        }
        let order = z_order(&points);
        let mut seen = order.clone();
        seen.sort();
        assert_eq!(seen, (0..points.len()).collect::<Vec<_>>());
        let steps: f64 = order.windows(2).map(|w| (points[w[0]] - points[w[1]]).norm()).sum();
        assert!(steps / (order.len() - 1) as f64 <= 1.6, "mean step {}", steps / (order.len() - 1) as f64);
    }
}
