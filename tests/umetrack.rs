//! The UmeTrack hand against its reference definition, written out here independently of dina's
//! kinematics: 4x4 local transforms L_i = [R(a_i, t_i), p_i - R p_i], each digit's chain
//! W L_0 L_1 .. L_3 with its last three products as bones, the root and wrist bones W, and a
//! vertex sum_b w_b F_b [v; 1]. HOT3D poses a right hand by negating the wrist pose's x column.
//!
//! Agreement is to 0.2 micrometres: the file's axes are unit only to float precision, and dina
//! turns about the unit axis by t where the reference turns by |a| t.

mod common;

use dina::geometry::{Point3, Vector3};
use dina::hand::{kinematics, HandModel};
use nalgebra::{Matrix3, Matrix4, UnitQuaternion};
use std::path::{Path, PathBuf};

struct Reference {
    axes: Vec<Vector3<f64>>,
    rest: Vec<Vector3<f64>>,
    vertices: Vec<Vector3<f64>>,
    weights: Vec<Vec<f64>>,
    landmarks: Vec<Vector3<f64>>,
    limits: Vec<[f64; 2]>,
}

fn read_reference(path: &Path) -> Reference {
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let m = json.get("hand_model").unwrap_or(&json);
    let rows = |k: &str, scale: f64| -> Vec<Vector3<f64>> {
        m[k].as_array()
            .unwrap()
            .iter()
            .map(|r| Vector3::new(r[0].as_f64().unwrap(), r[1].as_f64().unwrap(), r[2].as_f64().unwrap()) * scale)
            .collect()
    };
    Reference {
        axes: rows("joint_rotation_axes", 1.0),
        rest: rows("joint_rest_positions", 1e-3),
        vertices: rows("mesh_vertices", 1e-3),
        weights: m["dense_bone_weights"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
            .collect(),
        landmarks: rows("landmark_rest_positions", 1e-3),
        limits: m["joint_limits"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| [r[0].as_f64().unwrap(), r[1].as_f64().unwrap()])
            .collect(),
    }
}

/// The reference's axis-angle a t: a rotation by |a t| about its direction, by Rodrigues'
/// formula cos t I + sin t [a]x + (1 - cos t) a a^T. (The file's axes are unit to float
/// precision only, so this turns by |a| t, up to 1e-7 more or less than dina's unit axes.)
fn rotation(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let aa = axis * angle;
    let t = aa.norm();
    if t == 0.0 {
        return Matrix3::identity();
    }
    let a = aa / t;
    let k = Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0);
    Matrix3::identity() * t.cos() + k * t.sin() + a * a.transpose() * (1.0 - t.cos())
}

fn local(a: &Vector3<f64>, p: &Vector3<f64>, t: f64) -> Matrix4<f64> {
    let r = rotation(a, t);
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&(p - r * p));
    m
}

/// The 17 bone transforms.
fn bones(r: &Reference, angles: &[f64; 20], wrist: &Matrix4<f64>) -> Vec<Matrix4<f64>> {
    let mut out = vec![*wrist, *wrist];
    for d in 0..5 {
        let mut t = *wrist;
        for i in 0..4 {
            let j = 4 * d + i;
            t *= local(&r.axes[j], &r.rest[j], angles[j]);
            if i > 0 {
                out.push(t);
            }
        }
    }
    out
}

fn reference_vertices(r: &Reference, angles: &[f64; 20], wrist: &Matrix4<f64>) -> Vec<Vector3<f64>> {
    let b = bones(r, angles, wrist);
    r.vertices
        .iter()
        .zip(&r.weights)
        .map(|(v, w)| {
            let h = v.push(1.0);
            let mut s = nalgebra::Vector4::zeros();
            for (k, x) in w.iter().enumerate() {
                s += *x * (b[k] * h);
            }
            s.xyz()
        })
        .collect()
}

fn angles_within(r: &Reference, seed: u64) -> [f64; 20] {
    let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    std::array::from_fn(|i| {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let u = (state >> 11) as f64 / (1u64 << 53) as f64;
        r.limits[i][0] + u * (r.limits[i][1] - r.limits[i][0])
    })
}

fn wrist_pose(seed: u64) -> Matrix4<f64> {
    let q = UnitQuaternion::from_euler_angles(0.3 + seed as f64, -1.1, 0.7 * seed as f64);
    let mut m = q.to_homogeneous();
    m[(0, 3)] = 0.1;
    m[(1, 3)] = 0.75;
    m[(2, 3)] = -0.2;
    m
}

fn files(data: &Path) -> Vec<PathBuf> {
    vec![
        data.join("captured/umetrack/generic_hand_model.json"),
        data.join("captured/hot3d/Quest3/P0002_273c2819/umetrack_hand_user_profile.json"),
        data.join("captured/hot3d/Aria/P0003_c701bd11/umetrack_hand_user_profile.json"),
    ]
}

fn load(path: &Path) -> HandModel {
    dina::hand::file::load_skinned_hand(path).unwrap_or_else(|e| panic!("{e}")).model
}

fn posed(model: &HandModel, angles: &[f64; 20], wrist: &Matrix4<f64>) -> Vec<Vector3<f64>> {
    let v = kinematics::skin(model, &kinematics::frames(model, angles));
    v.iter().map(|p| (wrist * p.to_homogeneous()).xyz()).collect()
}

fn max_gap(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max)
}

#[test]
fn left_hands_pose_as_the_reference_definition() {
    let Some(data) = common::shared_data() else { return };
    for path in files(&data) {
        let r = read_reference(&path);
        let model = load(&path);
        assert_eq!(model.dofs.len(), 20);
        assert_eq!(model.rest.vertices.len(), r.vertices.len() + 1, "the wrist closed by one vertex");
        for seed in 0..4 {
            let (angles, wrist) = (angles_within(&r, seed), wrist_pose(seed));
            let ours = posed(&model, &angles, &wrist);
            let gap = max_gap(&ours[..r.vertices.len()], &reference_vertices(&r, &angles, &wrist));
            assert!(gap < 2e-7, "{}: seed {seed}: {gap} m", path.display());
        }
    }
}

#[test]
fn right_hands_pose_as_hot3d_mirrors_them() {
    let Some(data) = common::shared_data() else { return };
    for path in files(&data) {
        let r = read_reference(&path);
        let right = load(&path).mirrored();
        assert_eq!(right.side, dina::hand::Side::Right);
        for seed in 0..3 {
            let (angles, wrist) = (angles_within(&r, seed), wrist_pose(seed));
            let mut flipped = wrist;
            for row in 0..4 {
                flipped[(row, 0)] = -flipped[(row, 0)];
            }
            let gap = max_gap(
                &posed(&right, &angles, &wrist)[..r.vertices.len()],
                &reference_vertices(&r, &angles, &flipped),
            );
            assert!(gap < 2e-7, "{}: seed {seed}: {gap} m", path.display());
        }
        // Mirrored, the surface still faces out (positive volume).
        let m = &right.rest;
        let vol: f64 = (0..m.triangles.len())
            .map(|t| {
                let [a, b, c] = m.corners(t);
                a.coords.dot(&b.coords.cross(&c.coords))
            })
            .sum();
        assert!(vol > 0.0);
    }
}

#[test]
fn keypoints_are_the_landmarks() {
    let Some(data) = common::shared_data() else { return };
    use dina::hand::keypoints::{keypoints, tip_vertices};
    let path = &files(&data)[1];
    let r = read_reference(path);
    let model = load(path);
    let angles = angles_within(&r, 7);
    let k = keypoints(&model, &angles, &tip_vertices(&model));
    // The landmarks by the reference: each carried rigidly by its bone.
    let b = bones(&r, &angles, &Matrix4::identity());
    let landmark = |l: usize, bone: usize| (b[bone] * r.landmarks[l].push(1.0)).xyz();
    // (landmark, its bone) for dina's keypoints in the `mano` order; thumb1 has no landmark.
    let expected: [(usize, Option<(usize, usize)>); 21] = [
        (0, Some((5, 1))),
        (1, Some((8, 1))),
        (2, Some((9, 5))),
        (3, Some((10, 6))),
        (4, Some((11, 1))),
        (5, Some((12, 8))),
        (6, Some((13, 9))),
        (7, Some((17, 1))),
        (8, Some((18, 14))),
        (9, Some((19, 15))),
        (10, Some((14, 1))),
        (11, Some((15, 11))),
        (12, Some((16, 12))),
        (13, None),
        (14, Some((6, 2))),
        (15, Some((7, 3))),
        (16, Some((0, 4))),
        (17, Some((1, 7))),
        (18, Some((2, 10))),
        (19, Some((3, 13))),
        (20, Some((4, 16))),
    ];
    for (i, e) in expected {
        if let Some((l, bone)) = e {
            let gap = (k[i].coords - landmark(l, bone)).norm();
            // Joint landmarks and pivots coincide in the file to float precision.
            assert!(gap < 2e-7, "keypoint {i} vs landmark {l}: {gap}");
        }
    }
    // thumb1 is the pivot of the thumb's second axis, where its first bone starts.
    assert!((k[13].coords - (b[2] * r.rest[1].push(1.0)).xyz()).norm() < 2e-7);
}

#[test]
fn one_finger_by_hand() {
    // The index's middle joint (UmeTrack joint 6) at 90 degrees alone: the distal landmark
    // (on bone 6) turns about the joint's axis through its pivot, by Rodrigues' formula.
    let Some(data) = common::shared_data() else { return };
    let path = &files(&data)[0];
    let r = read_reference(path);
    let model = load(path);
    let mut angles = [0.0; 20];
    angles[6] = std::f64::consts::FRAC_PI_2.min(r.limits[6][1]);
    let (a, p, x) = (r.axes[6], r.rest[6], r.landmarks[10]);
    let t = angles[6];
    let v = x - p;
    let a = a.normalize();
    let by_hand = p + v * t.cos() + a.cross(&v) * t.sin() + a * a.dot(&v) * (1.0 - t.cos());
    use dina::hand::keypoints::{keypoints, tip_vertices};
    let k = keypoints(&model, &angles, &tip_vertices(&model));
    assert!((k[3].coords - by_hand).norm() < 1e-9, "index3 pivot {:?} vs {by_hand:?}", k[3]);
    // Rest landmarks are where the file puts them (the index tip, millimetres in the file).
    let rest = keypoints(&model, &[0.0; 20], &tip_vertices(&model));
    assert!((rest[17].coords - r.landmarks[1]).norm() < 1e-15);
    assert!(rest[17].coords.norm() > 0.1, "metres: the index tip is over 10 cm from the wrist");
}

#[test]
fn gradient_through_own_pivots_matches_finite_differences() {
    let Some(data) = common::shared_data() else { return };
    let model = load(&files(&data)[1]).mirrored();
    let theta: Vec<f64> =
        model.dofs.iter().enumerate().map(|(k, d)| 0.4 * d.lower + 0.6 * d.upper - 0.01 * k as f64).collect();
    let c: Vec<Vector3<f64>> = (0..model.rest.vertices.len())
        .map(|v| Vector3::new((v as f64 * 0.37).sin(), (v as f64 * 0.11).cos(), 0.3))
        .collect();
    let loss = |t: &[f64]| -> f64 {
        kinematics::skin(&model, &kinematics::frames(&model, t)).iter().zip(&c).map(|(p, c)| p.coords.dot(c)).sum()
    };
    let g = kinematics::articulation_gradient(&model, &kinematics::frames(&model, &theta), &c);
    for k in 0..theta.len() {
        let (mut up, mut down) = (theta.clone(), theta.clone());
        up[k] += 1e-6;
        down[k] -= 1e-6;
        let fd = (loss(&up) - loss(&down)) / 2e-6;
        assert!((fd - g[k]).abs() < 1e-6 * (1.0 + fd.abs()), "{}: fd {fd} vs {}", model.dofs[k].name, g[k]);
    }
    assert!(model.dofs.iter().any(|d| d.pivot.is_some()), "the thumb's first axis has its own pivot");
}

#[test]
fn broken_models_are_refused_with_the_reason() {
    let Some(data) = common::shared_data() else { return };
    let text = std::fs::read_to_string(files(&data)[0].clone()).unwrap();
    let dir = common::scratch("umetrack-broken");
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["joint_rest_positions"].as_array_mut().unwrap().pop();
    let short = dir.join("short.json");
    std::fs::write(&short, json.to_string()).unwrap();
    let e = dina::hand::file::load_skinned_hand(&short).unwrap_err().to_string();
    assert!(e.contains("short.json") && e.contains("joint_rest_positions has 21 rows"), "{e}");
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["mesh_triangles"][3][1] = serde_json::json!(100000.0);
    let bad = dir.join("bad.json");
    std::fs::write(&bad, json.to_string()).unwrap();
    let e = dina::hand::file::load_skinned_hand(&bad).unwrap_err().to_string();
    assert!(e.contains("mesh_triangles[3]"), "{e}");
    let _ = Point3::<f64>::origin();
}

#[test]
fn every_captured_frame_imports_as_hot3d_poses_it() {
    // Each hand of each frame of both sample sequences, through the demo file `dina import
    // hot3d` writes and back, against the reference posing from the trajectory itself.
    use dina::capture::demo::{demo_toml, CapturedHand};
    use dina::capture::hot3d::load_sequence;
    let Some(data) = common::shared_data() else { return };
    let mut worst: f64 = 0.0;
    for seq in ["Quest3/P0002_273c2819", "Aria/P0003_c701bd11"] {
        let dir = data.join("captured/hot3d").join(seq);
        let sequence = load_sequence(&dir).unwrap();
        let r = read_reference(&sequence.profile);
        let names: Vec<String> = load(&sequence.profile).dofs.iter().map(|d| d.name.clone()).collect();
        let profile = sequence.profile.display().to_string();
        for frame in &sequence.frames {
            for (k, side) in [dina::hand::Side::Left, dina::hand::Side::Right].into_iter().enumerate() {
                let Some(pose) = &frame.hands[k] else { continue };
                let hand = CapturedHand::Umetrack { profile: &profile, pose, dof_names: &names };
                let text = demo_toml("", &hand, side, "builtin:can", &Matrix4::identity(), true);
                let demo = dina::demo::Demo::parse(&text, &dir.join("demo.toml")).unwrap();
                let dina::demo::Anchor::Hand(h) = &demo.anchor else { panic!() };
                let (model, _) = h.model().unwrap();
                let theta = h.articulation(&model).unwrap();
                let ours = kinematics::posed_mesh(&model, &h.placement(), &theta);
                let mut wrist = pose.wrist;
                if side == dina::hand::Side::Right {
                    for row in 0..4 {
                        wrist[(row, 0)] = -wrist[(row, 0)];
                    }
                }
                let angles: [f64; 20] = std::array::from_fn(|i| pose.joint_angles[i]);
                let reference = reference_vertices(&r, &angles, &wrist);
                let ours: Vec<Vector3<f64>> = ours.vertices[..reference.len()].iter().map(|p| p.coords).collect();
                worst = worst.max(max_gap(&ours, &reference));
            }
        }
    }
    // The file's rounding (joint angles to 1e-6 degrees, transforms to 1e-9) and float axes.
    assert!(worst < 1e-6, "worst vertex {worst} m from HOT3D's posing");
    eprintln!("worst vertex {:.2e} m from HOT3D's posing", worst);
}
