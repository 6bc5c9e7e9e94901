//! Benchmark: the nearest-triangle query the optimisers make (d(p, O), section 3.1), warm
//! started from the previous answer, with parry's binary BVH as `dina` used it before
//! (`project_local_point_and_get_location_with_max_dist`, bounded by the hint's distance,
//! then the winner measured in f64) and with dina's 8-wide BVH (`distance::bvh`), side by side
//! in one run on the same queries; and dina's BVH after a refit, which drops the oriented
//! boxes of its two lowest levels (axis-aligned boxes alone, as in commit c1960fe), to measure
//! what they save.
//!
//! `cargo bench --bench nearest`. The queries imitate an optimisation: 400 points start 0.5 to
//! 8 cm from a YCB scan (16k triangles) and approach it over 80 steps that shrink as RINA's
//! learning rate does, each step a drift towards the object plus a random turn; every point
//! moves once per step, in turn, as an objective evaluates its points.

#[path = "../tests/common/mod.rs"]
mod common;

use dina::distance::bvh::TriangleBvh;
use dina::geometry::point_triangle::closest_point_on_triangle;
use dina::geometry::{Point3, Vector3};
use dina::mesh::Mesh;
use parry3d::math::Vector as PVec;
use parry3d::query::PointQueryWithLocation;
use parry3d::shape::TriMesh;
use rand::{Rng, SeedableRng};
use std::time::Instant;

/// The old query: parry's bounded projection from the hint, the result measured in f64.
struct Parry {
    mesh: Mesh,
    origin: Vector3<f64>,
    trimesh: TriMesh,
}

impl Parry {
    fn new(mesh: &Mesh) -> Self {
        let (lo, hi) = mesh.bounds().expect("a mesh");
        let origin = (lo.coords + hi.coords) * 0.5;
        let v = mesh.vertices.iter().map(|p| local(&(p.coords - origin))).collect();
        Self { mesh: mesh.clone(), origin, trimesh: TriMesh::new(v, mesh.triangles.clone()).expect("trimesh") }
    }

    fn nearest(&self, p: &Point3<f64>, hint: u32) -> (u32, f64) {
        let d = |t: u32| {
            let [a, b, c] = self.mesh.corners(t as usize);
            (p - closest_point_on_triangle(p, &a, &b, &c).0).norm()
        };
        let bound = d(hint);
        let reach = (bound * (1.0 + 1e-5) + 1e-6) as f32;
        let x = local(&(p.coords - self.origin));
        match self.trimesh.project_local_point_and_get_location_with_max_dist(x, false, reach) {
            Some((_, (t, _))) if t != hint && d(t) < bound => (t, d(t)),
            _ => (hint, bound),
        }
    }
}

fn local(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x as f32, v.y as f32, v.z as f32)
}

/// Trajectories of `points` points over `steps` steps, as described above.
fn trajectories(mesh: &Mesh, points: usize, steps: usize) -> Vec<Vec<Point3<f64>>> {
    let (lo, hi) = mesh.bounds().expect("a mesh");
    let centre = Point3::from((lo.coords + hi.coords) * 0.5);
    let radius = (hi - lo).norm() * 0.5;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let unit = |rng: &mut rand_chacha::ChaCha8Rng| {
        Vector3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5).normalize()
    };
    (0..points)
        .map(|_| {
            let mut p = centre + unit(&mut rng) * (radius + rng.random_range(0.005..0.08));
            (0..steps)
                .map(|s| {
                    let lr =
                        0.008 * (0.01 + 0.99 * 0.5 * (1.0 + (std::f64::consts::PI * s as f64 / steps as f64).cos()));
                    let towards = (centre - p).normalize();
                    p += (towards * 0.5 + unit(&mut rng)) * lr;
                    p
                })
                .collect()
        })
        .collect()
}

fn main() {
    let Some(data) = common::shared_data() else {
        println!("../shared/data absent: nearest-triangle benchmark skipped");
        return;
    };
    for name in ["007_tuna_fish_can", "035_power_drill"] {
        let mesh = dina::mesh::load::load_mesh(
            &data.join(format!("objects/ycb/{name}.obj")),
            dina::mesh::load::DEFAULT_WELD_TOLERANCE,
        )
        .expect("mesh")
        .mesh;
        let paths = trajectories(&mesh, 400, 80);
        let queries = paths.len() * paths[0].len();
        let t = Instant::now();
        let old = Parry::new(&mesh);
        let old_build = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let new = TriangleBvh::new(&mesh);
        let new_build = t.elapsed().as_secs_f64() * 1e3;
        let mut aligned = new.clone();
        aligned.refit(&mesh);
        let (mut old_ms, mut new_ms, mut aligned_ms) = (Vec::new(), Vec::new(), Vec::new());
        let mut differ = 0;
        for _ in 0..5 {
            // Alternate old and new so that both see the same machine.
            let t = Instant::now();
            let mut a = Vec::with_capacity(queries);
            let mut hints: Vec<u32> = paths
                .iter()
                .map(|path| {
                    old.trimesh.project_local_point_and_get_location(local(&(path[0].coords - old.origin)), false).1 .0
                })
                .collect();
            for step in 0..paths[0].len() {
                for (path, hint) in paths.iter().zip(&mut hints) {
                    let (h, d) = old.nearest(&path[step], *hint);
                    *hint = h;
                    a.push(d);
                }
            }
            old_ms.push(t.elapsed().as_secs_f64() * 1e3);
            // dina's BVH, warm-started: its distances and the time (ms) they took.
            let walk = |bvh: &TriangleBvh| {
                let t = Instant::now();
                let mut d = Vec::with_capacity(queries);
                let mut hints: Vec<Option<u32>> = vec![None; paths.len()];
                for step in 0..paths[0].len() {
                    for (path, hint) in paths.iter().zip(&mut hints) {
                        let n = bvh.nearest(&path[step], *hint);
                        *hint = Some(n.triangle);
                        d.push(n.distance_squared.sqrt());
                    }
                }
                (d, t.elapsed().as_secs_f64() * 1e3)
            };
            let (b, ms) = walk(&new);
            new_ms.push(ms);
            let (c, ms) = walk(&aligned);
            aligned_ms.push(ms);
            differ = a.iter().zip(&b).filter(|(x, y)| (*x - *y).abs() > 1e-7).count()
                + b.iter().zip(&c).filter(|(x, y)| x != y).count();
        }
        let (o, n, a) = (common::median(old_ms), common::median(new_ms), common::median(aligned_ms));
        println!(
            "{name} ({} triangles), {queries} warm-started queries: parry {:.0} ns/query, dina's BVH {:.0} ns/query ({:.2}x), without its oriented boxes {:.0} ns/query ({:.2}x); build {old_build:.1} ms vs {new_build:.1} ms; {differ} distances differ (parry by more than 0.1 um)",
            mesh.triangles.len(),
            o * 1e6 / queries as f64,
            n * 1e6 / queries as f64,
            o / n,
            a * 1e6 / queries as f64,
            a / n,
        );
    }
}
