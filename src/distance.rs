//! Point-to-surface distance, d(p, O) = min over q in O of |p - q| (paper section 3.1).
//!
//! parry3d's BVH (f32, glam) finds the nearest triangle; the distance and closest point are then
//! recomputed on that triangle in f64, so results carry no f32 rounding. Coordinates are shifted
//! to the mesh's centre before the f32 conversion, which keeps the BVH's own rounding far below
//! a micrometre for objects of household size. parry types do not leave this module.

use crate::geometry::point_triangle::closest_point_on_triangle;
use crate::geometry::{Point3, Vector3};
use crate::mesh::Mesh;
use parry3d::math::Vector as PVec;
use parry3d::query::PointQueryWithLocation;
use parry3d::shape::TriMesh;

/// The closest point of a surface to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    pub point: Point3<f64>,
    pub distance: f64,
    pub triangle: u32,
    pub barycentric: [f64; 3],
}

/// A mesh prepared for nearest-point queries.
pub struct SurfaceDistance {
    mesh: Mesh,
    origin: Vector3<f64>,
    bvh: TriMesh,
}

impl SurfaceDistance {
    /// Builds the BVH. `mesh` must have at least one triangle (the loaders guarantee it).
    pub fn new(mesh: &Mesh) -> Self {
        let (lo, hi) = mesh.bounds().unwrap_or_default();
        let origin = (lo.coords + hi.coords) * 0.5;
        let vertices = mesh.vertices.iter().map(|p| to_parry(&(p.coords - origin))).collect();
        let bvh = TriMesh::new(vertices, mesh.triangles.clone()).expect("a mesh with at least one triangle");
        Self { mesh: mesh.clone(), origin, bvh }
    }

    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Nearest surface point to `p`.
    pub fn closest(&self, p: &Point3<f64>) -> Closest {
        let local = to_parry(&(p.coords - self.origin));
        let (_, (triangle, _)) = self.bvh.project_local_point_and_get_location(local, false);
        let [a, b, c] = self.mesh.corners(triangle as usize);
        let (point, barycentric) = closest_point_on_triangle(p, &a, &b, &c);
        Closest { point, distance: (p - point).norm(), triangle, barycentric }
    }

    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.closest(p).distance
    }
}

fn to_parry(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x as f32, v.y as f32, v.z as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::point_triangle::point_triangle_distance;

    #[test]
    fn matches_brute_force_on_an_offset_mesh() {
        // A tetrahedron far from the origin, where a naive f32 conversion would lose precision.
        let o = Vector3::new(1000.0, -2000.0, 500.0);
        let mesh = Mesh::new(
            [[0., 0., 0.], [0.1, 0., 0.], [0., 0.1, 0.], [0., 0., 0.1]]
                .iter()
                .map(|c| Point3::from(Vector3::from(*c) + o))
                .collect(),
            vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
        );
        let q = SurfaceDistance::new(&mesh);
        for k in 0..50 {
            let t = k as f64 * 0.37;
            let p = Point3::from(o + Vector3::new(t.sin() * 0.2, (2.0 * t).cos() * 0.15, (t * 0.7).sin() * 0.1));
            let brute = (0..4)
                .map(|i| {
                    let [a, b, c] = mesh.corners(i);
                    point_triangle_distance(&p, &a, &b, &c)
                })
                .fold(f64::INFINITY, f64::min);
            assert!((q.distance(&p) - brute).abs() < 1e-7, "{} vs {brute}", q.distance(&p));
        }
    }
}
