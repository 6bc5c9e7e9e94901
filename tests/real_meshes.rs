//! Real scans from `../shared/data` (YCB objects, the mug rack). Skipped, saying so, when the
//! folder is absent (it is not part of the repository).

use dina::geometry::point_triangle::point_triangle_distance;
use dina::geometry::{Matrix4, Point3, Vector3};
use dina::interface::{Interaction, InterfaceSettings};
use dina::mesh::load::{load_mesh, DEFAULT_WELD_TOLERANCE};
use dina::mesh::validate::MeshWarning;
use std::path::PathBuf;

fn data_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: {} is absent; these tests need the shared data beside the repository", dir.display());
        None
    }
}

#[test]
fn every_ycb_scan_loads_with_honest_warnings() {
    let Some(dir) = data_dir() else { return };
    let mut files: Vec<_> = std::fs::read_dir(dir.join("objects/ycb")).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert_eq!(files.len(), 21);
    let mut with_non_manifold = 0;
    for f in &files {
        let loaded = load_mesh(f, DEFAULT_WELD_TOLERANCE).unwrap_or_else(|e| panic!("{e}"));
        let m = &loaded.mesh;
        assert!(m.vertices.len() > 1000 && m.triangles.len() > 2000, "{}", f.display());
        let (lo, hi) = m.bounds().unwrap();
        assert!((hi - lo).max() < 0.5, "{}: in metres", f.display());
        assert!(!loaded.warnings.iter().any(|w| matches!(w, MeshWarning::LooksLikeMillimetres { .. })));
        if loaded.warnings.iter().any(|w| matches!(w, MeshWarning::NonManifoldEdges(n) if *n < 20)) {
            with_non_manifold += 1;
        }
    }
    // The data README: "a few have 3 to 9 non-manifold edges".
    assert!(with_non_manifold >= 1, "the non-manifold scans are reported");
}

#[test]
fn mug_on_the_rack_itf() {
    let Some(dir) = data_dir() else { return };
    let rack = load_mesh(&dir.join("objects/rigid/simple_rack.obj"), DEFAULT_WELD_TOLERANCE).unwrap().mesh;
    let mug = load_mesh(&dir.join("objects/ycb/025_mug.obj"), DEFAULT_WELD_TOLERANCE).unwrap().mesh;
    // Put the mug next to the rack's top, a few centimetres off.
    let (rlo, rhi) = rack.bounds().unwrap();
    let (mlo, mhi) = mug.bounds().unwrap();
    let target =
        Point3::new(rhi.x + 0.5 * (mhi.x - mlo.x) + 0.01, 0.5 * (rlo.y + rhi.y), rhi.z - 0.5 * (mhi.z - mlo.z));
    let shift = target - nalgebra::center(&mlo, &mhi);
    let mug = mug.transformed(&Matrix4::new_translation(&Vector3::new(shift.x, shift.y, shift.z)));
    let it = Interaction::compute(&rack, &mug, &InterfaceSettings::default()).unwrap();
    assert!(it.itf.len() > 100, "ITF of {} points", it.itf.len());
    // Spot-check the distances against brute force over all of the mug's triangles.
    for k in (0..it.itf.len()).step_by(it.itf.len() / 40 + 1) {
        let p = it.itf.points[k];
        let brute = (0..mug.triangles.len())
            .map(|t| {
                let [a, b, c] = mug.corners(t);
                point_triangle_distance(&p, &a, &b, &c)
            })
            .fold(f64::INFINITY, f64::min);
        assert!((brute - it.itf.distance[k]).abs() < 1e-7);
    }
    // The ITF faces the mug: its points are on the mug's side of the rack.
    let mean_x = it.itf.points.iter().map(|p| p.x).sum::<f64>() / it.itf.len() as f64;
    let rack_mid = 0.5 * (rlo.x + rhi.x);
    assert!(mean_x > rack_mid, "ITF on the side of the rack that faces the mug");
}
