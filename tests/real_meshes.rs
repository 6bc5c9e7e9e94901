//! Real scans from `../shared/data` (YCB objects, the mug rack). Skipped, saying so, when the
//! folder is absent (it is not part of the repository).

mod common;

use dina::geometry::point_triangle::point_triangle_distance;
use dina::interface::{Interaction, InterfaceSettings};
use dina::mesh::load::{load_mesh, DEFAULT_WELD_TOLERANCE};
use dina::mesh::validate::MeshWarning;
use std::path::PathBuf;

fn data_dir() -> Option<PathBuf> {
    common::shared_data()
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
    if data_dir().is_none() {
        return;
    }
    let demo = dina::demo::Demo::load(&common::root().join("tests/demos/ycb_mug_on_rack.toml")).unwrap();
    let (rack, _) = demo.anchor.mesh(DEFAULT_WELD_TOLERANCE).unwrap();
    let (mug, warnings) = demo.source.mesh(DEFAULT_WELD_TOLERANCE).unwrap();
    assert!(!warnings.iter().any(|w| matches!(w, MeshWarning::LooksLikeMillimetres { .. })));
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
    // The mug hangs on the peg: the closest ITF points are within a few millimetres, on the peg.
    let (k, d) =
        it.itf.distance.iter().enumerate().fold((0, f64::INFINITY), |b, (k, &d)| if d < b.1 { (k, d) } else { b });
    assert!(d < 0.003, "closest ITF point {d} m from the mug");
    assert!(it.itf.points[k].x > 0.04, "it is on the peg, away from the post: {:?}", it.itf.points[k]);
}
