//! The inside test behind L_PEN (pseudo-normals at the closest point) against an independent
//! brute force, the generalised winding number (sum of signed solid angles over all triangles,
//! Jacobson et al. 2013), on built-in solids and on the real scans of ../shared/data (which
//! have a few non-manifold edges and small holes).

mod common;

use dina::distance::SurfaceDistance;
use dina::geometry::Vector3;
use dina::mesh::Mesh;
use rand::Rng;

use common::winding_number;

/// Share of random points in the (slightly enlarged) bounding box where the two tests agree.
fn agreement(mesh: &Mesh, n: usize, seed: u64) -> (f64, usize) {
    let q = SurfaceDistance::new(mesh);
    let (lo, hi) = mesh.bounds().unwrap();
    let pad = (hi - lo) * 0.05;
    let mut rng = dina::sampling::rng(seed, 9);
    let mut agree = 0;
    let mut inside = 0;
    for _ in 0..n {
        let f = Vector3::new(rng.random(), rng.random(), rng.random());
        let p = lo - pad + (hi - lo + 2.0 * pad).component_mul(&f);
        let w = winding_number(mesh, &p) > 0.5;
        inside += w as usize;
        agree += (q.contains(&p) == w) as usize;
    }
    (agree as f64 / n as f64, inside)
}

#[test]
fn builtin_solids_agree_everywhere() {
    // Single closed surfaces: exact. The rack and the mug are two closed parts that overlap; a
    // point inside one part whose nearest surface is the other part's buried surface is called
    // outside, which only happens inside the overlap.
    for (name, mesh, expect) in [
        ("sphere", dina::builtin::sphere(0.05, 24, 48), 1.0),
        ("torus", dina::builtin::torus(0.05, 0.015, 48, 24), 1.0),
        ("rack", dina::builtin::peg_rack(), 0.99),
        ("mug", dina::builtin::mug(&dina::builtin::MUG), 0.95),
    ] {
        let (share, inside) = agreement(&mesh, 2000, 1);
        assert!(inside > 50, "{name}: enough inside points ({inside})");
        assert!(share >= expect, "{name}: pseudo-normal test agrees with the winding number on {share}");
    }
}

#[test]
fn real_scans_agree_almost_everywhere() {
    let Some(data) = common::shared_data() else { return };
    let dir = data.join("objects");
    for file in [
        "ycb/025_mug.obj",
        "ycb/011_banana.obj",
        "ycb/035_power_drill.obj",
        "ycb/037_scissors.obj",
        "ycb/019_pitcher_base.obj",
        "rigid/simple_rack.obj",
    ] {
        let mesh = dina::mesh::load::load_mesh(&dir.join(file), dina::mesh::load::DEFAULT_WELD_TOLERANCE).unwrap().mesh;
        let (share, inside) = agreement(&mesh, 400, 2);
        println!("{file}: {:.2} % agreement, {inside} inside", share * 100.0);
        assert!(inside > 10, "{file}: enough inside points ({inside})");
        assert!(share >= 0.99, "{file}: agreement {:.3}", share);
    }
}
