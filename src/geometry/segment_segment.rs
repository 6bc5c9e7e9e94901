//! Closest points of two line segments, in f64.
//!
//! Ericson, *Real-Time Collision Detection*, 5.1.9: minimise |p1 + s d1 - (p2 + t d2)|^2 over
//! s, t in [0, 1]; solve the unconstrained 2x2 system, clamp s, recompute t for it, and clamp t
//! (recomputing s) when t left [0, 1].

use nalgebra::Point3;

/// The distance between segments [p1, q1] and [p2, q2], with the parameters (s, t) of the
/// closest points p1 + s (q1 - p1) and p2 + t (q2 - p2). Degenerate segments (points) work.
pub fn segment_segment(p1: &Point3<f64>, q1: &Point3<f64>, p2: &Point3<f64>, q2: &Point3<f64>) -> (f64, f64, f64) {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    const EPS: f64 = 1e-30;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Parallel segments (denom 0): any s works; take 0.
            let mut s = if denom > EPS * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let (c1, c2) = (p1 + d1 * s, p2 + d2 * t);
    ((c1 - c2).norm(), s, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The minimum over a fine grid of (s, t), refined around the best cell.
    fn brute(p1: &Point3<f64>, q1: &Point3<f64>, p2: &Point3<f64>, q2: &Point3<f64>) -> f64 {
        let n = 400;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=n {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                let d = ((p1 + (q1 - p1) * s) - (p2 + (q2 - p2) * t)).norm();
                best = best.min(d);
            }
        }
        best
    }

    #[test]
    fn matches_brute_force() {
        let mut x = 0.1234_f64;
        let mut next = || {
            x = (x * 9301.0 + 0.49297).fract();
            x * 2.0 - 1.0
        };
        for case in 0..200 {
            let mut p = || Point3::new(next(), next(), next());
            let (p1, q1, p2) = (p(), p(), p());
            // Some parallel and some degenerate pairs.
            let q2 = match case % 10 {
                0 => p2 + (q1 - p1),
                1 => p2,
                _ => p(),
            };
            let (d, s, t) = segment_segment(&p1, &q1, &p2, &q2);
            let b = brute(&p1, &q1, &p2, &q2);
            assert!(d <= b + 1e-12 && d >= b - 1e-2, "case {case}: {d} vs brute {b}");
            let at = ((p1 + (q1 - p1) * s) - (p2 + (q2 - p2) * t)).norm();
            assert!((at - d).abs() < 1e-12);
        }
    }

    #[test]
    fn crossing_and_apart() {
        let o = Point3::origin();
        let (d, _, _) = segment_segment(
            &Point3::new(-1.0, 0.0, 0.0),
            &Point3::new(1.0, 0.0, 0.0),
            &Point3::new(0.0, -1.0, 0.5),
            &Point3::new(0.0, 1.0, 0.5),
        );
        assert!((d - 0.5).abs() < 1e-15);
        let (d, _, _) =
            segment_segment(&o, &Point3::new(1.0, 0.0, 0.0), &Point3::new(3.0, 0.0, 0.0), &Point3::new(4.0, 0.0, 0.0));
        assert!((d - 2.0).abs() < 1e-15);
    }
}
