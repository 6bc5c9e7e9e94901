//! Small pure geometric routines over `nalgebra` f64 types. No I/O, no threads.

pub mod delaunay;
pub mod order;
pub mod point_triangle;
pub mod pose;
pub mod segment_segment;
pub mod transform;
pub mod weld;

pub use nalgebra::{Matrix4, Point3, Vector3};

/// Axis-aligned bounding box of a point set; `None` for an empty set.
pub fn bounding_box<'a>(points: impl IntoIterator<Item = &'a Point3<f64>>) -> Option<(Point3<f64>, Point3<f64>)> {
    let mut it = points.into_iter();
    let first = *it.next()?;
    Some(it.fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))))
}

/// Area of triangle (a, b, c): half the norm of the edge cross product.
pub fn triangle_area(a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>) -> f64 {
    0.5 * (b - a).cross(&(c - a)).norm()
}
