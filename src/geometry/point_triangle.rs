//! Closest point on a triangle to a query point, in f64.
//!
//! Ericson, *Real-Time Collision Detection*, 5.1.5: the query point is classified against the
//! triangle's Voronoi regions (3 vertices, 3 edges, the face) using barycentric sign tests.

use nalgebra::{Point3, Vector3};

/// The closest point of triangle (a, b, c) to `p`, with its barycentric coordinates (u, v, w),
/// `closest = u a + v b + w c`. Degenerate (zero-area) triangles are handled: the result is then
/// the closest point on their longest edge.
pub fn closest_point_on_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> (Point3<f64>, [f64; 3]) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, [1.0, 0.0, 0.0]);
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = safe_ratio(d1, d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0]);
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = safe_ratio(d2, d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = safe_ratio(d4 - d3, (d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w]);
    }
    let denom = va + vb + vc;
    if denom.abs() <= f64::MIN_POSITIVE {
        return closest_on_edges(p, a, b, c);
    }
    let v = vb / denom;
    let w = vc / denom;
    (a + ab * v + ac * w, [1.0 - v - w, v, w])
}

/// Distance from `p` to triangle (a, b, c).
pub fn point_triangle_distance(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>) -> f64 {
    (p - closest_point_on_triangle(p, a, b, c).0).norm()
}

fn safe_ratio(num: f64, den: f64) -> f64 {
    if den.abs() <= f64::MIN_POSITIVE {
        0.0
    } else {
        (num / den).clamp(0.0, 1.0)
    }
}

/// Fallback for a zero-area triangle: the best of the three edge projections.
fn closest_on_edges(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>) -> (Point3<f64>, [f64; 3]) {
    let on_segment = |s: &Point3<f64>, e: &Point3<f64>| -> (Point3<f64>, f64) {
        let d: Vector3<f64> = e - s;
        let t = safe_ratio((p - s).dot(&d), d.norm_squared());
        (s + d * t, t)
    };
    let (pab, tab) = on_segment(a, b);
    let (pbc, tbc) = on_segment(b, c);
    let (pca, tca) = on_segment(c, a);
    let candidates = [(pab, [1.0 - tab, tab, 0.0]), (pbc, [0.0, 1.0 - tbc, tbc]), (pca, [tca, 0.0, 1.0 - tca])];
    candidates
        .into_iter()
        .min_by(|x, y| (p - x.0).norm_squared().total_cmp(&(p - y.0).norm_squared()))
        .expect("three candidates")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the minimum over a dense barycentric grid of the triangle.
    fn dense_min(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>) -> f64 {
        let n = 300;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let u = i as f64 / n as f64;
                let v = j as f64 / n as f64;
                let q = a + (b - a) * u + (c - a) * v;
                best = best.min((p - q).norm());
            }
        }
        best
    }

    #[test]
    fn matches_dense_sampling_in_every_region() {
        let a = Point3::new(0.0, 0.0, 0.0);
        let b = Point3::new(1.0, 0.1, 0.0);
        let c = Point3::new(0.3, 0.9, 0.2);
        // Points around the triangle, hitting vertex, edge and face regions.
        for &(x, y, z) in &[
            (-0.5, -0.5, 0.3),
            (1.5, 0.0, -0.2),
            (0.3, 1.5, 0.5),
            (0.5, -0.4, 0.1),
            (0.9, 0.7, 0.0),
            (-0.3, 0.5, 0.0),
            (0.4, 0.3, 0.8),
            (0.4, 0.3, -0.8),
        ] {
            let p = Point3::new(x, y, z);
            let (q, bary) = closest_point_on_triangle(&p, &a, &b, &c);
            let exact = (p - q).norm();
            assert!((exact - dense_min(&p, &a, &b, &c)).abs() < 5e-3, "at {p:?}");
            let recon = a.coords * bary[0] + b.coords * bary[1] + c.coords * bary[2];
            assert!((recon - q.coords).norm() < 1e-12);
            assert!(bary.iter().all(|&w| (-1e-12..=1.0 + 1e-12).contains(&w)));
        }
    }

    #[test]
    fn degenerate_triangle_is_a_segment() {
        let a = Point3::new(0.0, 0.0, 0.0);
        let b = Point3::new(1.0, 0.0, 0.0);
        let c = Point3::new(2.0, 0.0, 0.0);
        let p = Point3::new(1.5, 1.0, 0.0);
        assert!((point_triangle_distance(&p, &a, &b, &c) - 1.0).abs() < 1e-12);
    }
}
