//! Triangle meshes: the plain data every later stage reads, and their loading and checking.

pub mod boundary;
pub mod load;
pub mod surface_nets;
pub mod validate;
pub mod write;

use crate::geometry::{bounding_box, transform, triangle_area, weld::weld_map, Matrix4, Point3};

/// An indexed triangle mesh in f64 (metres by convention).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<Point3<f64>>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn new(vertices: Vec<Point3<f64>>, triangles: Vec<[u32; 3]>) -> Self {
        Self { vertices, triangles }
    }

    /// The three corners of triangle `t`.
    pub fn corners(&self, t: usize) -> [Point3<f64>; 3] {
        let [a, b, c] = self.triangles[t];
        [self.vertices[a as usize], self.vertices[b as usize], self.vertices[c as usize]]
    }

    pub fn triangle_area(&self, t: usize) -> f64 {
        let [a, b, c] = self.corners(t);
        triangle_area(&a, &b, &c)
    }

    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|t| self.triangle_area(t)).sum()
    }

    /// Axis-aligned bounds of the vertices (`None` when there are none).
    pub fn bounds(&self) -> Option<(Point3<f64>, Point3<f64>)> {
        bounding_box(&self.vertices)
    }

    /// The mesh under the affine map `m`; triangles are flipped when `m` mirrors, so that their
    /// winding (and so the outward normal) survives.
    pub fn transformed(&self, m: &Matrix4<f64>) -> Mesh {
        let vertices = self.vertices.iter().map(|p| transform::apply(m, p)).collect();
        let triangles = if transform::is_mirroring(m) {
            self.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect()
        } else {
            self.triangles.clone()
        };
        Mesh { vertices, triangles }
    }

    /// Merges vertices closer than `tolerance`, drops the vertices no triangle uses and the
    /// triangles that collapse (two equal corners). Returns the number of collapsed triangles.
    pub fn welded(&self, tolerance: f64) -> (Mesh, usize) {
        let rep = weld_map(&self.vertices, tolerance);
        let mut new_index = vec![u32::MAX; self.vertices.len()];
        let mut vertices = Vec::new();
        let mut triangles = Vec::with_capacity(self.triangles.len());
        let mut collapsed = 0;
        for &[a, b, c] in &self.triangles {
            let [a, b, c] = [a, b, c].map(|i| rep[i as usize]);
            if a == b || b == c || a == c {
                collapsed += 1;
                continue;
            }
            let tri = [a, b, c].map(|i| {
                if new_index[i] == u32::MAX {
                    new_index[i] = vertices.len() as u32;
                    vertices.push(self.vertices[i]);
                }
                new_index[i]
            });
            triangles.push(tri);
        }
        (Mesh { vertices, triangles }, collapsed)
    }
}
