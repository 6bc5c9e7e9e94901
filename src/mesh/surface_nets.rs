//! Surface nets (Gibson 1998): a closed triangle mesh of the zero level set of a scalar field
//! sampled on a grid. One vertex per grid cell the surface crosses (the mean of the crossings on
//! its edges, then projected onto the level set), one quad per grid edge the surface crosses,
//! joining the four cells around it; quads are split along their shorter diagonal. Triangles
//! face towards positive values (outside, for a signed distance).
//!
//! The field must be positive on the grid's border, so the surface is closed. The result is
//! watertight; where a cell face is crossed on all four edges (features thinner than the grid)
//! an edge can be shared by four triangles, which callers check for.

use super::Mesh;
use crate::geometry::{Point3, Vector3};

/// The mesh of {f = 0} over the box [lo, hi] at grid spacing `h`, with `project` Newton steps
/// pulling each vertex onto the level set (gradient by central differences).
pub fn surface_nets(
    f: &(dyn Fn(&Point3<f64>) -> f64 + Sync),
    lo: Point3<f64>,
    hi: Point3<f64>,
    h: f64,
    project: usize,
) -> Mesh {
    let n = [0, 1, 2].map(|a| ((hi[a] - lo[a]) / h).ceil() as usize + 1);
    let node = |i: usize, j: usize, k: usize| lo + Vector3::new(i as f64, j as f64, k as f64) * h;
    let id = |i: usize, j: usize, k: usize| (i * n[1] + j) * n[2] + k;
    // Exact zeros count as outside, so every crossing is strict.
    let values: Vec<f64> = {
        use rayon::prelude::*;
        (0..n[0] * n[1] * n[2])
            .into_par_iter()
            .map(|c| {
                let (i, j, k) = (c / (n[1] * n[2]), (c / n[2]) % n[1], c % n[2]);
                let v = f(&node(i, j, k));
                if v == 0.0 {
                    f64::MIN_POSITIVE
                } else {
                    v
                }
            })
            .collect()
    };
    let value = |i: usize, j: usize, k: usize| values[id(i, j, k)];

    let mut cell_vertex = vec![u32::MAX; n[0] * n[1] * n[2]];
    let mut vertices = Vec::new();
    const CORNERS: [[usize; 3]; 8] =
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1]];
    const EDGES: [(usize, usize); 12] =
        [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)];
    for i in 0..n[0] - 1 {
        for j in 0..n[1] - 1 {
            for k in 0..n[2] - 1 {
                let v = CORNERS.map(|c| value(i + c[0], j + c[1], k + c[2]));
                let inside = v.iter().filter(|x| **x < 0.0).count();
                if inside == 0 || inside == 8 {
                    continue;
                }
                let mut sum = Vector3::zeros();
                let mut count = 0.0;
                for (a, b) in EDGES {
                    if (v[a] < 0.0) != (v[b] < 0.0) {
                        let t = v[a] / (v[a] - v[b]);
                        let pa = Vector3::from(CORNERS[a].map(|x| x as f64));
                        let pb = Vector3::from(CORNERS[b].map(|x| x as f64));
                        sum += pa + (pb - pa) * t;
                        count += 1.0;
                    }
                }
                cell_vertex[id(i, j, k)] = vertices.len() as u32;
                vertices.push(node(i, j, k) + sum / count * h);
            }
        }
    }
    for _ in 0..project {
        let e = h * 1e-3;
        for p in vertices.iter_mut() {
            let g = Vector3::from_fn(|a, _| {
                let mut d = Vector3::zeros();
                d[a] = e;
                (f(&(*p + d)) - f(&(*p - d))) / (2.0 * e)
            });
            let step = g * (f(p) / g.norm_squared().max(1e-12));
            // Stay near the cell the vertex belongs to.
            *p -= if step.norm() > 0.5 * h { step * (0.5 * h / step.norm()) } else { step };
        }
    }

    let mut triangles = Vec::new();
    for i in 1..n[0] - 1 {
        for j in 1..n[1] - 1 {
            for k in 1..n[2] - 1 {
                let here = [i, j, k];
                for axis in 0..3 {
                    let mut next = here;
                    next[axis] += 1;
                    let (a, b) = (value(i, j, k), value(next[0], next[1], next[2]));
                    if (a < 0.0) == (b < 0.0) {
                        continue;
                    }
                    // The four cells around the edge, counter-clockwise seen from +axis.
                    let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
                    let quad = [(1, 1), (0, 1), (0, 0), (1, 0)].map(|(du, dw)| {
                        let mut c = here;
                        c[u] -= du;
                        c[w] -= dw;
                        cell_vertex[id(c[0], c[1], c[2])]
                    });
                    let quad = if a < 0.0 { quad } else { [quad[3], quad[2], quad[1], quad[0]] };
                    let p = quad.map(|q| vertices[q as usize]);
                    if (p[0] - p[2]).norm_squared() <= (p[1] - p[3]).norm_squared() {
                        triangles.push([quad[0], quad[1], quad[2]]);
                        triangles.push([quad[0], quad[2], quad[3]]);
                    } else {
                        triangles.push([quad[0], quad[1], quad[3]]);
                        triangles.push([quad[1], quad[2], quad[3]]);
                    }
                }
            }
        }
    }
    Mesh::new(vertices, triangles)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::validate::edge_counts;

    #[test]
    fn a_sphere_is_closed_round_and_outward() {
        let r = 0.05;
        let f = |p: &Point3<f64>| p.coords.norm() - r;
        let m = surface_nets(&f, Point3::new(-0.06, -0.06, -0.06), Point3::new(0.06, -0.06 + 0.12, 0.06), 0.004, 2);
        let (boundary, non_manifold) = edge_counts(&m);
        assert_eq!((boundary, non_manifold), (0, 0));
        let err = m.vertices.iter().map(|p| (p.coords.norm() - r).abs()).fold(0.0, f64::max);
        assert!(err < 1e-4, "{err}");
        // Volume by the divergence theorem: positive (outward) and close to 4/3 pi r^3.
        let vol: f64 = (0..m.triangles.len())
            .map(|t| {
                let [a, b, c] = m.corners(t);
                a.coords.dot(&b.coords.cross(&c.coords)) / 6.0
            })
            .sum();
        let exact = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert!((vol - exact).abs() < 0.02 * exact, "{vol} vs {exact}");
    }
}
