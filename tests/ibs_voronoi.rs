//! The IBS against brute force, and on known configurations.

use dina::builtin::{cuboid, sphere};
use dina::geometry::{Matrix4, Point3, Vector3};
use dina::interface::{compute_ibs, Ibs, Interaction, InterfaceSettings};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn blob(rng: &mut ChaCha8Rng, center: Vector3<f64>, n: usize, spread: f64) -> Vec<Point3<f64>> {
    (0..n)
        .map(|_| {
            Point3::from(
                center
                    + Vector3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5)
                        * spread,
            )
        })
        .collect()
}

/// Every point of every IBS triangle (corners and centroid) is equidistant from its generating
/// anchor and source samples and no closer to any other sample (anchor, source or shell).
fn assert_voronoi_property(anchor: &[Point3<f64>], source: &[Point3<f64>], ibs: &Ibs) {
    let all: Vec<Point3<f64>> = anchor.iter().chain(source).chain(&ibs.shell).copied().collect();
    let scale = all.iter().map(|p| p.coords.norm()).fold(0.0, f64::max).max(1.0);
    let tol = 1e-7 * scale;
    assert!(!ibs.triangles.is_empty());
    for (t, tri) in ibs.triangles.iter().enumerate() {
        let [a, s] = ibs.pairs[t];
        let (pa, ps) = (anchor[a as usize], source[s as usize]);
        let corners = tri.map(|v| ibs.vertices[v as usize]);
        let centroid = Point3::from((corners[0].coords + corners[1].coords + corners[2].coords) / 3.0);
        for x in corners.iter().chain([&centroid]) {
            let da = (x - pa).norm();
            let ds = (x - ps).norm();
            assert!((da - ds).abs() < tol, "triangle {t}: not equidistant ({da} vs {ds})");
            let nearest = all.iter().map(|q| (x - q).norm()).fold(f64::INFINITY, f64::min);
            assert!(nearest > da - tol, "triangle {t}: a sample is closer ({nearest}) than its generators ({da})");
        }
    }
}

/// Completeness by brute force: walking from an anchor sample to a source sample, the first
/// change of nearest-sample class from anchor to source crosses a Voronoi face between the
/// nearest anchor and nearest source samples there, which must be in the IBS.
fn assert_complete(anchor: &[Point3<f64>], source: &[Point3<f64>], ibs: &Ibs, rng: &mut ChaCha8Rng) {
    let nearest = |x: &Point3<f64>| -> (u8, usize, f64) {
        let mut best = (0u8, 0usize, f64::INFINITY);
        for (class, set) in [(0u8, anchor), (1u8, source), (2u8, &ibs.shell[..])] {
            for (i, q) in set.iter().enumerate() {
                let d = (x - q).norm();
                if d < best.2 {
                    best = (class, i, d);
                }
            }
        }
        best
    };
    let pairs: std::collections::HashSet<[u32; 2]> = ibs.pairs.iter().copied().collect();
    let mut checked = 0;
    for _ in 0..200 {
        let a = anchor[rng.random_range(0..anchor.len())];
        let s = source[rng.random_range(0..source.len())];
        let steps = 200;
        let at = |t: f64| a + (s - a) * t;
        let mut prev = nearest(&at(0.0));
        for k in 1..=steps {
            let t1 = k as f64 / steps as f64;
            let cur = nearest(&at(t1));
            if cur.0 != prev.0 {
                if prev.0 == 0 && cur.0 == 1 {
                    // Bisect to the crossing, then read the two labels on either side.
                    let (mut lo, mut hi) = ((k - 1) as f64 / steps as f64, t1);
                    for _ in 0..60 {
                        let mid = 0.5 * (lo + hi);
                        if nearest(&at(mid)).0 == 0 {
                            lo = mid
                        } else {
                            hi = mid
                        }
                    }
                    let (l, r) = (nearest(&at(lo)), nearest(&at(hi)));
                    if l.0 == 0 && r.0 == 1 {
                        assert!(
                            pairs.contains(&[l.1 as u32, r.1 as u32]),
                            "missing IBS face between anchor {} and source {}",
                            l.1,
                            r.1
                        );
                        checked += 1;
                    }
                }
                break;
            }
            prev = cur;
        }
    }
    assert!(checked > 20, "only {checked} crossings checked");
}

#[test]
fn random_point_sets_satisfy_the_voronoi_property() {
    for seed in 0..3 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let anchor = blob(&mut rng, Vector3::new(0.0, 0.0, 0.0), 300, 1.0);
        let source = blob(&mut rng, Vector3::new(0.8, 0.3, 0.0), 300, 1.0);
        let ibs = compute_ibs(&anchor, &source).unwrap();
        assert_voronoi_property(&anchor, &source, &ibs);
        assert_complete(&anchor, &source, &ibs, &mut rng);
    }
}

#[test]
fn duplicate_and_lattice_points_are_handled() {
    // A regular lattice (many co-spherical quadruples) with exact duplicates and an anchor
    // sample that coincides with a source sample.
    let mut anchor = Vec::new();
    let mut source = Vec::new();
    for i in 0..6 {
        for j in 0..6 {
            for k in 0..3 {
                anchor.push(Point3::new(i as f64, j as f64, k as f64) * 0.1);
                source.push(Point3::new(i as f64, j as f64, (k + 3) as f64) * 0.1);
            }
        }
    }
    anchor.extend_from_slice(&anchor.clone()[..10]);
    source.push(anchor[5]);
    let ibs = compute_ibs(&anchor, &source).unwrap();
    assert_voronoi_property(&anchor, &source, &ibs);
    // The lattice IBS is the plane z = 0.25 between the layers k = 2 and k = 3.
    let inner = ibs.vertices.iter().filter(|v| v.x > 0.05 && v.x < 0.45 && v.y > 0.05 && v.y < 0.45);
    let mut n = 0;
    for v in inner {
        assert!((v.z - 0.25).abs() < 1e-9, "IBS vertex off the lattice mid-plane: {v:?}");
        n += 1;
    }
    assert!(n > 20);
}

fn interaction(anchor: &dina::mesh::Mesh, source: &dina::mesh::Mesh, samples: usize) -> Interaction {
    let settings = InterfaceSettings { anchor_samples: samples, source_samples: samples, seed: 3 };
    Interaction::compute(anchor, source, &settings).unwrap()
}

/// Two parallel square plates 0.2 apart: the IBS is the mid-plane and the ITF is the facing side.
#[test]
fn parallel_squares() {
    let plate = cuboid(Vector3::new(0.5, 0.5, 0.01), 2);
    let anchor = plate.clone();
    let source = plate.transformed(&Matrix4::new_translation(&Vector3::new(0.0, 0.0, 0.22)));
    let it = interaction(&anchor, &source, 4000);
    // Away from the rims, the IBS lies on z = 0.11.
    let central: Vec<_> =
        it.ibs.vertices.iter().filter(|v| v.x.abs() < 0.35 && v.y.abs() < 0.35 && v.z > 0.0 && v.z < 0.22).collect();
    assert!(central.len() > 100);
    for v in &central {
        assert!((v.z - 0.11).abs() < 0.01, "IBS vertex off the mid-plane: {v:?}");
    }
    // Facing side (z = +0.01): central samples all in the ITF; back side (z = -0.01): none.
    let in_itf: std::collections::HashSet<u32> = it.itf.indices.iter().copied().collect();
    let pts = &it.anchor_samples.points;
    let facing: Vec<usize> = (0..pts.len())
        .filter(|&i| (pts[i].z - 0.01).abs() < 1e-9 && pts[i].x.abs() < 0.4 && pts[i].y.abs() < 0.4)
        .collect();
    assert!(facing.len() > 500);
    assert!(facing.iter().all(|&i| in_itf.contains(&(i as u32))), "every central facing sample is in the ITF");
    let back = |p: &Point3<f64>| (p.z + 0.01).abs() < 1e-9 && p.x.abs() < 0.45 && p.y.abs() < 0.45;
    assert!(pts.iter().filter(|p| back(p)).count() > 500);
    assert!(!it.itf.points.iter().any(back), "no back-side sample in the ITF");
    // The facing samples' distance to the source is the gap.
    for (k, &i) in it.itf.indices.iter().enumerate() {
        let p = pts[i as usize];
        if (p.z - 0.01).abs() < 1e-9 && p.x.abs() < 0.45 && p.y.abs() < 0.45 {
            assert!((it.itf.distance[k] - 0.2).abs() < 1e-9);
        }
    }
}

/// Two unit spheres 3 apart along x: the IBS near the axis is the plane x = 1.5, the ITF is on
/// the facing side and its distances are |p - c_s| - 1 up to the mesh's faceting. On a convex
/// surface a sample's cell contains its outward normal ray, so every sample whose ray meets the
/// mid-plane before the shell (those within about 30 degrees of the axis) is in the ITF.
#[test]
fn two_spheres() {
    let s = sphere(1.0, 48, 96);
    let source = s.transformed(&Matrix4::new_translation(&Vector3::new(3.0, 0.0, 0.0)));
    let it = interaction(&s, &source, 5000);
    let near_axis: Vec<_> = it.ibs.vertices.iter().filter(|v| v.y.abs() < 0.5 && v.z.abs() < 0.5).collect();
    assert!(near_axis.len() > 50);
    assert!(near_axis.iter().all(|v| (v.x - 1.5).abs() < 0.02), "IBS near the axis on x = 1.5");
    let c = Point3::new(3.0, 0.0, 0.0);
    for (p, d) in it.itf.points.iter().zip(&it.itf.distance) {
        assert!(p.x > -0.2, "ITF point {p:?} is on the far side");
        assert!(((p - c).norm() - 1.0 - d).abs() < 0.01);
    }
    let in_itf: std::collections::HashSet<u32> = it.itf.indices.iter().copied().collect();
    let pts = &it.anchor_samples.points;
    assert!(
        (0..pts.len()).filter(|&i| pts[i].x > 0.85).all(|i| in_itf.contains(&(i as u32))),
        "the cap facing the source is in the ITF"
    );
}

/// A box resting on a plate: co-planar samples (the box's bottom and the plate's top are the
/// same plane) are degenerate input for the Voronoi diagram.
#[test]
fn box_touching_a_plane() {
    let boxy =
        cuboid(Vector3::new(0.1, 0.1, 0.1), 1).transformed(&Matrix4::new_translation(&Vector3::new(0.0, 0.0, 0.1)));
    let plate =
        cuboid(Vector3::new(0.5, 0.5, 0.01), 1).transformed(&Matrix4::new_translation(&Vector3::new(0.0, 0.0, -0.01)));
    let it = interaction(&boxy, &plate, 3000);
    assert_voronoi_property(&it.anchor_samples.points, &it.source_samples.points, &it.ibs);
    // The bottom face touches: its samples are in the ITF at (numerically) zero distance.
    let bottom: Vec<usize> =
        it.itf.points.iter().enumerate().filter(|(_, p)| p.z.abs() < 1e-12).map(|(k, _)| k).collect();
    assert!(bottom.len() > 50, "bottom samples in the ITF: {}", bottom.len());
    assert!(bottom.iter().all(|&k| it.itf.distance[k] < 1e-12));
}
