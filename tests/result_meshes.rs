//! Results a user can take away: `dina run --output-mesh` and
//! `--output-mesh-rina` write the anchor where DINA and RINA put it, `--output-target` the
//! target, all in world coordinates. Scored here by brute force, independently of dina's own
//! metrics code (every triangle for the distances, the generalised winding number for inside),
//! they give the contact precision, recall and F1 and the penetration volume `dina run` reports.

use dina::geometry::point_triangle::point_triangle_distance;
use dina::geometry::Point3;
use dina::mesh::Mesh;
use std::process::Command;

mod common;

fn winding(mesh: &Mesh, p: &Point3<f64>) -> f64 {
    common::winding_number(mesh, p)
}

fn distance(mesh: &Mesh, p: &Point3<f64>) -> f64 {
    (0..mesh.triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            point_triangle_distance(p, &a, &b, &c)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Anchor vertices within 2 mm of the object or inside it.
fn contact(anchor: &Mesh, object: &Mesh) -> Vec<bool> {
    anchor.vertices.iter().map(|v| distance(object, v) <= 0.002 || winding(object, v) > 0.5).collect()
}

/// 5 mm voxels over the target's bounding box whose centres are inside both, cm^3.
fn penetration_cm3(target: &Mesh, anchor: &Mesh) -> f64 {
    let (lo, hi) = target.bounds().unwrap();
    let n = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / 0.005).ceil() as usize).max(1));
    let mut count = 0;
    for i in 0..n[0] {
        for j in 0..n[1] {
            for k in 0..n[2] {
                let c = lo + nalgebra::Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * 0.005;
                if winding(anchor, &c) > 0.5 && winding(target, &c) > 0.5 {
                    count += 1;
                }
            }
        }
    }
    count as f64 * 0.125
}

fn f1(predicted: &[bool], truth: &[bool]) -> (f64, f64, f64) {
    let both = predicted.iter().zip(truth).filter(|(p, t)| **p && **t).count() as f64;
    let (p, t) = (predicted.iter().filter(|x| **x).count() as f64, truth.iter().filter(|x| **x).count() as f64);
    let (precision, recall) = (both / p.max(1.0), both / t.max(1.0));
    let f1 = if precision + recall > 0.0 { 2.0 * precision * recall / (precision + recall) } else { 0.0 };
    (precision, recall, f1)
}

#[test]
fn result_meshes_score_as_dina_run_reports() {
    let dir = std::env::temp_dir().join(format!("dina-result-meshes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = |name: &str| dir.join(name).display().to_string();
    // The built-in hand demo against its own can made 1.4 times wider: RINA's rigid hand
    // penetrates it, DINA opens the fingers.
    let out = Command::new(env!("CARGO_BIN_EXE_dina"))
        .args(["run", "--target", "builtin:can", "--target-transform", "1.4 0 0 0  0 1.4 0 0  0 0 1 0  0 0 0 1"])
        .args(["--restarts", "2", "--iterations", "20", "--score", "fast"])
        .args(["--output", &path("r.json"), "--output-mesh", &path("dina.obj")])
        .args(["--output-mesh-rina", &path("rina.ply"), "--output-target", &path("target.obj")])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("r.json")).unwrap()).unwrap();
    let load = |name: &str| dina::mesh::load::load_raw(&dir.join(name)).unwrap();
    let target = load("target.obj");
    // The demo's truth, from the demo as written: the built-in hand's pose on the built-in can.
    let demo = dina::demo::Demo::parse(dina::demo::BUILTIN_DEMO, "builtin.toml".as_ref()).unwrap();
    let loaded = dina::pipeline::load_demo(&demo, dina::mesh::load::DEFAULT_WELD_TOLERANCE).unwrap();
    let (demo_anchor, source) = (loaded.anchor.mesh, loaded.source);
    let truth = contact(&demo_anchor, &source);
    let demo_v = penetration_cm3(&source, &demo_anchor);
    let mut penetrating = 0;
    for (mesh, phase) in [("rina.ply", "rina"), ("dina.obj", "dina")] {
        let anchor = load(mesh);
        assert_eq!(anchor.triangles, demo_anchor.triangles, "{mesh}: the hand's own topology");
        let (p, r, f) = f1(&contact(&anchor, &target), &truth);
        let v = penetration_cm3(&target, &anchor);
        let s = &json["scores"][phase];
        let num = |k: &str| s[k].as_f64().unwrap();
        eprintln!("{phase}: brute force P {p:.4} R {r:.4} F1 {f:.4} V {v:.3}; dina {s}");
        for (name, ours) in [("precision", p), ("recall", r), ("f1", f)] {
            assert!((num(name) - ours).abs() < 1e-9, "{phase} {name}: dina {} vs brute force {ours}", num(name));
        }
        assert!(
            (num("penetration_cm3") - v).abs() < 1e-9,
            "{phase} V: dina {} vs brute force {v}",
            num("penetration_cm3")
        );
        assert!((num("dv_cm3") - (v - demo_v).abs()).abs() < 1e-9);
        penetrating += usize::from(v > 0.0);
    }
    assert!(penetrating > 0, "a case with penetration, so the volume is really compared");
    std::fs::remove_dir_all(&dir).ok();
}
