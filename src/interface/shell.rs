//! The bounding shell that closes the Voronoi diagram, as the IBS library of the paper's
//! authors does it: (Na + Ns) / 10 points on a Fibonacci sphere centred on the joint bounding box
//! of the two objects, with radius half its diagonal. Without it, cells on the outside of the
//! objects would be unbounded and the IBS would run to infinity.

use crate::geometry::{bounding_box, Point3};

/// `n` points spread evenly on a sphere (golden-angle spiral: latitude uniform in z, longitude
/// advancing by the golden angle, which avoids the clustering at the poles of a lat-long grid).
pub fn fibonacci_sphere(center: &Point3<f64>, radius: f64, n: usize) -> Vec<Point3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f64;
            center + radius * nalgebra::Vector3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// The shell for the given anchor and source samples.
pub fn bounding_shell(anchor: &[Point3<f64>], source: &[Point3<f64>]) -> Vec<Point3<f64>> {
    let Some((lo, hi)) = bounding_box(anchor.iter().chain(source)) else {
        return Vec::new();
    };
    let center = nalgebra::center(&lo, &hi);
    let radius = 0.5 * (hi - lo).norm();
    let n = (anchor.len() + source.len()) / 10;
    fibonacci_sphere(&center, radius, n.max(4))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_is_on_the_sphere_and_spread() {
        let a = vec![Point3::new(0., 0., 0.), Point3::new(1., 0., 0.)];
        let s = vec![Point3::new(0., 2., 2.)];
        let shell = bounding_shell(&a, &s);
        assert_eq!(shell.len(), 4);
        let c = Point3::new(0.5, 1.0, 1.0);
        let r = 0.5 * (1.0f64 + 4.0 + 4.0).sqrt();
        assert!(shell.iter().all(|p| ((p - c).norm() - r).abs() < 1e-12));
        let many = fibonacci_sphere(&Point3::origin(), 1.0, 1000);
        let mean = many.iter().fold(nalgebra::Vector3::zeros(), |m, p| m + p.coords) / 1000.0;
        assert!(mean.norm() < 1e-2, "evenly spread: mean {mean}");
    }
}
