//! Hand models: the built-in hand's shape and skin, the CC0 skinned hand from `../shared/data`,
//! mirroring, joint limits.

mod common;

use dina::geometry::{Point3, Vector3};
use dina::hand::{builtin::builtin_hand, file::load_skinned_hand, kinematics, skeleton::palm_frame, HandModel};
use dina::mesh::{validate::edge_counts, Mesh};
use std::collections::HashSet;

fn volume(mesh: &Mesh, vertices: &[Point3<f64>]) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize].coords);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

/// Closed, every edge shared by two triangles, each directed edge once (consistent winding), and
/// a positive volume (faces point out).
fn assert_watertight(mesh: &Mesh) {
    assert_eq!(edge_counts(mesh), (0, 0), "boundary and non-manifold edges");
    let mut directed = HashSet::new();
    for &[a, b, c] in &mesh.triangles {
        for e in [(a, b), (b, c), (c, a)] {
            assert!(directed.insert(e), "edge {e:?} twice in the same direction");
        }
    }
    assert!(volume(mesh, &mesh.vertices) > 0.0);
}

fn posed(hand: &HandModel, theta: &[f64]) -> Vec<Point3<f64>> {
    kinematics::skin(hand, &kinematics::frames(hand, theta))
}

#[test]
fn builtin_hand_is_a_closed_adult_right_hand() {
    let hand = builtin_hand();
    assert_watertight(&hand.rest);
    let n = hand.rest.vertices.len();
    assert!((1500..=5000).contains(&n), "{n} vertices");
    // Wrist to the middle fingertip, and the palm's width at the finger roots.
    let (normal, across) = palm_frame(&hand.joints, hand.side).unwrap();
    let along = (hand.joints[4] - hand.joints[0]).normalize();
    let length = hand.rest.vertices.iter().map(|p| (p - hand.joints[0]).dot(&along)).fold(f64::MIN, f64::max);
    assert!((0.17..=0.20).contains(&length), "wrist to fingertip {length}");
    let knuckles = hand.joints[4].y;
    let width: Vec<f64> = hand
        .rest
        .vertices
        .iter()
        .enumerate()
        .filter(|(v, p)| (p.y - (knuckles - 0.01)).abs() < 0.004 && hand.skin.dominant(*v) < 13)
        .map(|(_, p)| p.coords.dot(&across))
        .collect();
    let palm = width.iter().copied().fold(f64::MIN, f64::max) - width.iter().copied().fold(f64::MAX, f64::min);
    assert!((0.075..=0.09).contains(&palm), "palm width {palm}");
    assert!(normal.z < -0.99, "the right hand's palm faces -z");
    for v in 0..n {
        let total: f64 = hand.skin.influences(v).map(|x| x.1).sum();
        assert!((total - 1.0).abs() < 1e-9);
    }
}

#[test]
fn fingers_bent_ninety_degrees_keep_their_thickness() {
    let hand = builtin_hand();
    let rest_volume = volume(&hand.rest, &hand.rest.vertices);
    for joint in [2, 5, 8, 11, 1, 4, 7, 10] {
        let k = hand.dofs.iter().position(|d| d.joint == joint && d.name.ends_with("flex")).unwrap();
        let mut theta = hand.rest_articulation();
        theta[k] = 90f64.to_radians();
        let f = kinematics::frames(&hand, &theta);
        let v = posed(&hand, &theta);
        // Volume: LBS loses some at a bent joint; a collapsing joint loses far more.
        let ratio = volume(&hand.rest, &v) / rest_volume;
        assert!(ratio > 0.97, "joint {joint}: volume ratio {ratio}");
        // Thickness at the joint: the skin around the pivot stays at least 60 % of its rest
        // distance (50/50 blending at 90 degrees gives cos 45 = 71 %).
        let near: Vec<usize> =
            (0..v.len()).filter(|&i| (hand.rest.vertices[i] - hand.joints[joint]).norm() < 0.012).collect();
        assert!(!near.is_empty());
        let rest_min =
            near.iter().map(|&i| (hand.rest.vertices[i] - hand.joints[joint]).norm()).fold(f64::MAX, f64::min);
        let posed_min = near.iter().map(|&i| (v[i] - f.pivot[joint]).norm()).fold(f64::MAX, f64::min);
        assert!(posed_min > 0.6 * rest_min, "joint {joint}: {posed_min} vs rest {rest_min}");
    }
}

#[test]
fn flexion_closes_towards_the_palm_on_both_sides() {
    for hand in [builtin_hand(), builtin_hand().mirrored()] {
        let (normal, _) = palm_frame(&hand.joints, hand.side).unwrap();
        let mut theta = hand.rest_articulation();
        for (k, d) in hand.dofs.iter().enumerate() {
            if d.name.ends_with("flex") {
                theta[k] = 0.5 * d.upper;
            }
        }
        let f = kinematics::frames(&hand, &theta);
        for tip in [3, 6, 9, 12] {
            let moved = f.apply(tip, &hand.tails[tip]) - hand.tails[tip];
            assert!(moved.dot(&normal) > 0.02, "{:?} fingertip {tip} moved {moved:?}", hand.side);
        }
        let thumb = f.apply(15, &hand.tails[15]) - hand.tails[15];
        let to_palm = Point3::from((hand.joints[1].coords + hand.joints[4].coords) / 2.0) - hand.tails[15];
        assert!(thumb.dot(&to_palm.normalize()) > 0.01, "{:?} thumb tip moved {thumb:?}", hand.side);
        assert!(volume(&hand.rest, &hand.rest.vertices) > 0.0, "mirrored faces still point out");
    }
}

#[test]
fn clamping_holds_the_limits() {
    let hand = builtin_hand();
    let mut theta: Vec<f64> = (0..hand.dofs.len()).map(|k| if k % 2 == 0 { 10.0 } else { -10.0 }).collect();
    hand.clamp(&mut theta);
    for (t, d) in theta.iter().zip(&hand.dofs) {
        assert!(*t == d.lower || *t == d.upper);
        assert!(d.lower < 0.0 && d.upper > 0.0 && d.upper <= 110f64.to_radians() + 1e-12, "{}", d.name);
    }
    // No finger joint twists: every finger dof turns about an axis across its bone.
    for d in hand.dofs.iter().filter(|d| d.joint < 13) {
        let bone: Vector3<f64> = (hand.tails[d.joint] - hand.joints[d.joint]).normalize();
        assert!(d.axis.dot(&bone).abs() < 1e-9, "{} twists", d.name);
    }
}

#[test]
fn cc0_skinned_hand_loads_and_articulates() {
    let Some(data) = common::shared_data() else { return };
    let path = data.join("hands/makehuman_right_hand.json");
    let loaded = load_skinned_hand(&path).unwrap();
    let hand = loaded.model;
    assert!(
        matches!(loaded.warnings[..], [dina::hand::file::HandWarning::SkeletonOffset(t)] if (t.norm() - 0.055).abs() < 0.005)
    );
    assert_eq!(hand.rest.vertices.len(), 1686);
    assert_watertight(&hand.rest);
    assert_eq!(hand.dofs.len(), 21);
    // Rest articulation reproduces the file's mesh exactly.
    let rest = posed(&hand, &hand.rest_articulation());
    assert!(rest.iter().zip(&hand.rest.vertices).all(|(a, b)| (a - b).norm() < 1e-12));
    // The fingers of this mesh curl slightly towards the palm at rest: our palm normal agrees.
    let (normal, _) = palm_frame(&hand.joints, hand.side).unwrap();
    let bend = (hand.tails[6] - hand.joints[6]).normalize() - (hand.tails[4] - hand.joints[4]).normalize();
    assert!(bend.dot(&normal) > 0.0);
    let mut theta = hand.rest_articulation();
    for (k, d) in hand.dofs.iter().enumerate() {
        if d.name.ends_with("flex") {
            theta[k] = 0.8 * d.upper;
        }
    }
    let ratio = volume(&hand.rest, &posed(&hand, &theta)) / volume(&hand.rest, &hand.rest.vertices);
    assert!(ratio > 0.85, "a closed fist keeps its volume: {ratio}");
}

#[test]
fn bad_skinned_hand_files_say_what_is_wrong() {
    let dir = std::env::temp_dir().join(format!("dina-hand-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [("{}", "not a skinned-hand/1 file"), (r#"{"format": "skinned-hand/2"}"#, "not a skinned-hand/1 file")];
    for (text, expected) in cases {
        let p = dir.join("hand.json");
        std::fs::write(&p, text).unwrap();
        let e = load_skinned_hand(&p).unwrap_err().to_string();
        assert!(e.contains("hand.json") && e.contains(expected), "{e}");
    }
    let Some(data) = common::shared_data() else { return };
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("hands/makehuman_right_hand.json")).unwrap()).unwrap();
    let mesh = data.join("hands/makehuman_right_hand.obj");
    let edits: [(&str, serde_json::Value, &str); 5] = [
        ("format", "skinned-hand/2".into(), "dina reads 'skinned-hand/1'"),
        ("vertex_count", 1000.into(), "vertex_count is 1000"),
        ("parents", serde_json::json!([-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 13]), "MANO's tree"),
        ("mesh", "missing.obj".into(), "no such file"),
        ("units", "millimetres".into(), "expects metres"),
    ];
    for (key, value, expected) in edits {
        let mut v = good.clone();
        v[key] = value;
        if key != "mesh" {
            v["mesh"] = mesh.display().to_string().into();
        }
        let p = dir.join("hand.json");
        std::fs::write(&p, v.to_string()).unwrap();
        let e = load_skinned_hand(&p).unwrap_err().to_string();
        assert!(e.contains(expected), "{key}: {e}");
    }
    let mut v = good.clone();
    v["mesh"] = mesh.display().to_string().into();
    v["skin"][0][2] = 0.5.into();
    let p = dir.join("hand.json");
    std::fs::write(&p, v.to_string()).unwrap();
    assert!(load_skinned_hand(&p).unwrap_err().to_string().contains("sum to"));
    std::fs::remove_dir_all(&dir).ok();
}
