//! ITF distances against brute force over all source triangles.

use dina::builtin::{default_scene, torus};
use dina::geometry::point_triangle::point_triangle_distance;
use dina::geometry::{Matrix4, Vector3};
use dina::interface::{Interaction, InterfaceSettings};
use dina::mesh::Mesh;

fn brute_force(p: &dina::geometry::Point3<f64>, mesh: &Mesh) -> f64 {
    (0..mesh.triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            point_triangle_distance(p, &a, &b, &c)
        })
        .fold(f64::INFINITY, f64::min)
}

fn check(anchor: &Mesh, source: &Mesh) {
    let settings = InterfaceSettings { anchor_samples: 2000, source_samples: 2000, seed: 11 };
    let it = Interaction::compute(anchor, source, &settings).unwrap();
    assert!(it.itf.len() > 50);
    for k in 0..it.itf.len() {
        let p = it.itf.points[k];
        let exact = brute_force(&p, source);
        assert!(
            (it.itf.distance[k] - exact).abs() < 1e-7,
            "ITF point {k}: {} vs brute force {exact}",
            it.itf.distance[k]
        );
        assert!(((p - it.itf.closest[k]).norm() - it.itf.distance[k]).abs() < 1e-12);
        assert_eq!(it.itf.points[k], it.anchor_samples.points[it.itf.indices[k] as usize]);
    }
}

#[test]
fn builtin_scene_distances_match_brute_force() {
    let (rack, ring) = default_scene();
    check(&rack, &ring);
}

#[test]
fn interlocked_tori_distances_match_brute_force() {
    let a = torus(0.05, 0.01, 40, 16);
    let b = torus(0.05, 0.01, 40, 16).transformed(
        &(Matrix4::new_translation(&Vector3::new(0.05, 0.0, 0.0))
            * Matrix4::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)),
    );
    check(&a, &b);
}
