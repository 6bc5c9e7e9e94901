//! The UmeTrack hand (Han et al., SIGGRAPH 2022): the open articulated hand that HOT3D ships
//! beside MANO, as a generic model (`generic_hand_model.json`) or calibrated per subject
//! (`umetrack_hand_user_profile.json`). Both are JSON, millimetres, a left hand.
//!
//! The model, as its reference forward kinematics defines it: 22 one-axis joints, four per digit
//! (thumb, index, middle, ring, pinky) and two at the wrist. Joint i turns by angle t_i about its
//! axis a_i through its rest position p_i: L_i(x) = p_i + Rot(a_i, t_i) (x - p_i). A digit's
//! frames are F_1 = W L_0 L_1, F_2 = F_1 L_2, F_3 = F_2 L_3 (W the wrist pose), and with the root
//! and the wrist (both W) they make 17 bones; a vertex is sum_b w_b F_b(x) (linear blend). The two
//! wrist joints carry no bone, and HOT3D leaves them at zero, so they are not in the pose space.
//!
//! In dina's terms ([`HandModel`], MANO's 16 joints): the root and wrist bones are the wrist joint;
//! a digit's three frames are its three MANO joints; the first frame's two axes are two dofs of
//! the digit's root joint, the first turning about its own pivot ([`super::Dof::pivot`]) where it
//! does not sit at the root (the thumb's). Angles are the model's own, with its joint limits; dof
//! names follow our hands' (`index1_abduct`, `index1_flex`, `thumb1_flex`...), so `dina grasp`
//! drives them. The keypoints are the model's landmarks: its fingertips, and its joint landmarks,
//! which sit at the joints' pivots. Its 788-vertex mesh is open at the wrist; dina closes it with
//! one more vertex and a fan, as it does MANO's, so the first 788 vertices are UmeTrack's.
//!
//! A right hand is the left model mirrored through x = 0, which poses exactly as HOT3D's loader
//! does by negating the wrist pose's x axis ([`HandModel::mirrored`]).

use super::file::{HandError, LoadedHand};
use super::{Dof, HandModel, PoseSpace, Side, Skin, PARENTS};
use crate::geometry::{Point3, Vector3};
use crate::mesh::Mesh;
use serde::Deserialize;
use std::path::Path;

/// UmeTrack's joints and bones per hand.
pub const JOINTS: usize = 22;
pub const BONES: usize = 17;
pub const LANDMARKS: usize = 21;

/// Each digit's root joint in MANO's order (thumb, index, middle, ring, pinky).
const DIGIT_ROOT: [usize; 5] = [13, 1, 4, 10, 7];
const DIGIT_NAME: [&str; 5] = ["thumb", "index", "middle", "ring", "pinky"];

/// The model's arrays, in metres.
#[derive(Clone, Debug)]
pub struct UmetrackModel {
    pub axes: Vec<Vector3<f64>>,
    pub rest: Vec<Point3<f64>>,
    pub limits: Vec<[f64; 2]>,
    pub landmarks: Vec<Point3<f64>>,
    pub landmark_bones: Vec<[usize; 3]>,
    pub landmark_weights: Vec<[f64; 3]>,
    pub vertices: Vec<Point3<f64>>,
    pub triangles: Vec<[u32; 3]>,
    /// Per vertex, the weight of each of the 17 bones.
    pub weights: Vec<[f64; BONES]>,
}

#[derive(Deserialize)]
struct Raw {
    joint_rotation_axes: Vec<[f64; 3]>,
    joint_rest_positions: Vec<[f64; 3]>,
    joint_limits: Option<Vec<[f64; 2]>>,
    landmark_rest_positions: Vec<[f64; 3]>,
    landmark_rest_bone_indices: Vec<[f64; 3]>,
    landmark_rest_bone_weights: Vec<[f64; 3]>,
    mesh_vertices: Option<Vec<[f64; 3]>>,
    mesh_triangles: Option<Vec<[f64; 3]>>,
    dense_bone_weights: Option<Vec<Vec<f64>>>,
}

/// Whether a JSON document is an UmeTrack hand model (a generic model, or a HOT3D profile that
/// wraps one in `hand_model`).
pub fn is_umetrack(json: &serde_json::Value) -> bool {
    let model = json.get("hand_model").unwrap_or(json);
    model.get("joint_rotation_axes").is_some() && model.get("joint_rest_positions").is_some()
}

/// What is wrong with an UmeTrack hand model, by the field that holds it.
#[derive(Debug, thiserror::Error)]
pub enum UmetrackError {
    #[error("not an UmeTrack hand model: {0}")]
    NotUmetrack(serde_json::Error),
    #[error("{0} holds a number that is not finite")]
    NotFinite(&'static str),
    #[error("{name} has {n} rows; an UmeTrack hand has {want}")]
    Rows { name: &'static str, n: usize, want: usize },
    #[error("joint_rotation_axes[{joint}] has length {length:.4}; a rotation axis is a unit vector")]
    AxisLength { joint: usize, length: f64 },
    #[error("joint_limits[{joint}] is [{lo}, {hi}]; limits are radians, lower <= upper")]
    Limits { joint: usize, lo: f64, hi: f64 },
    #[error("joint_limits is missing; dina keeps the hand within the model's own limits")]
    NoLimits,
    #[error("mesh_vertices, mesh_triangles and dense_bone_weights are needed: dina poses the hand's mesh")]
    NoMesh,
    #[error("mesh_triangles[{triangle}] is {corners:?}; vertex indices run from 0 to {last}")]
    Triangle { triangle: usize, corners: [f64; 3], last: usize },
    #[error("mesh_triangles is empty")]
    NoTriangles,
    #[error("dense_bone_weights[{vertex}] must hold {} finite weights, none negative", BONES)]
    Weights { vertex: usize },
    #[error("dense_bone_weights[{vertex}] sums to {total:.4}, not 1")]
    WeightSum { vertex: usize, total: f64 },
    #[error("landmark_rest_bone_indices[{landmark}] is {bones:?}; bones run from 0 to {}", BONES - 1)]
    LandmarkBones { landmark: usize, bones: [f64; 3] },
    #[error("landmark {landmark} ({digit} fingertip) is not carried by the digit's last bone ({last}) alone")]
    Fingertip { landmark: usize, digit: &'static str, last: usize },
    /// The joint's name.
    #[error("bone {0} has no length")]
    NoLength(&'static str),
}

/// Reads an UmeTrack model from its JSON (millimetres; metres inside).
pub fn parse(json: serde_json::Value) -> Result<UmetrackModel, UmetrackError> {
    let json = match json {
        serde_json::Value::Object(mut map) if map.contains_key("hand_model") => {
            map.remove("hand_model").unwrap_or_default()
        }
        other => other,
    };
    let raw: Raw = serde_json::from_value(json).map_err(UmetrackError::NotUmetrack)?;
    let mm = |p: &[f64; 3]| Point3::new(p[0] * 1e-3, p[1] * 1e-3, p[2] * 1e-3);
    let finite = |name: &'static str, rows: &[[f64; 3]]| {
        if rows.iter().flatten().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(UmetrackError::NotFinite(name))
        }
    };
    let count = |name: &'static str, n: usize, want: usize| {
        if n == want {
            Ok(())
        } else {
            Err(UmetrackError::Rows { name, n, want })
        }
    };
    count("joint_rotation_axes", raw.joint_rotation_axes.len(), JOINTS)?;
    count("joint_rest_positions", raw.joint_rest_positions.len(), JOINTS)?;
    count("landmark_rest_positions", raw.landmark_rest_positions.len(), LANDMARKS)?;
    count("landmark_rest_bone_indices", raw.landmark_rest_bone_indices.len(), LANDMARKS)?;
    count("landmark_rest_bone_weights", raw.landmark_rest_bone_weights.len(), LANDMARKS)?;
    finite("joint_rotation_axes", &raw.joint_rotation_axes)?;
    finite("joint_rest_positions", &raw.joint_rest_positions)?;
    finite("landmark_rest_positions", &raw.landmark_rest_positions)?;
    finite("landmark_rest_bone_weights", &raw.landmark_rest_bone_weights)?;
    let mut axes = Vec::with_capacity(JOINTS);
    for (i, a) in raw.joint_rotation_axes.iter().enumerate() {
        let v = Vector3::from(*a);
        let n = v.norm();
        if (n - 1.0).abs() > 1e-3 {
            return Err(UmetrackError::AxisLength { joint: i, length: n });
        }
        axes.push(v / n);
    }
    let limits = match raw.joint_limits {
        Some(l) => {
            count("joint_limits", l.len(), JOINTS)?;
            for (i, [lo, hi]) in l.iter().enumerate() {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi && hi - lo <= 2.0 * std::f64::consts::PI) {
                    return Err(UmetrackError::Limits { joint: i, lo: *lo, hi: *hi });
                }
            }
            l
        }
        None => return Err(UmetrackError::NoLimits),
    };
    let (Some(vertices), Some(triangles), Some(weights)) =
        (raw.mesh_vertices, raw.mesh_triangles, raw.dense_bone_weights)
    else {
        return Err(UmetrackError::NoMesh);
    };
    finite("mesh_vertices", &vertices)?;
    count("dense_bone_weights", weights.len(), vertices.len())?;
    let n = vertices.len();
    let mut tris = Vec::with_capacity(triangles.len());
    for (t, tri) in triangles.iter().enumerate() {
        let ok = tri.iter().all(|&i| i.fract() == 0.0 && i >= 0.0 && (i as usize) < n);
        if !ok {
            return Err(UmetrackError::Triangle { triangle: t, corners: *tri, last: n.saturating_sub(1) });
        }
        tris.push(tri.map(|i| i as u32));
    }
    if tris.is_empty() {
        return Err(UmetrackError::NoTriangles);
    }
    let mut dense = Vec::with_capacity(n);
    for (v, w) in weights.iter().enumerate() {
        if w.len() != BONES || w.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(UmetrackError::Weights { vertex: v });
        }
        let total: f64 = w.iter().sum();
        if (total - 1.0).abs() > 1e-3 {
            return Err(UmetrackError::WeightSum { vertex: v, total });
        }
        dense.push(std::array::from_fn(|b| w[b]));
    }
    let mut landmark_bones = Vec::with_capacity(LANDMARKS);
    for (l, b) in raw.landmark_rest_bone_indices.iter().enumerate() {
        if b.iter().any(|&i| i.fract() != 0.0 || !(0.0..BONES as f64).contains(&i)) {
            return Err(UmetrackError::LandmarkBones { landmark: l, bones: *b });
        }
        landmark_bones.push(b.map(|i| i as usize));
    }
    Ok(UmetrackModel {
        axes,
        rest: raw.joint_rest_positions.iter().map(mm).collect(),
        limits,
        landmarks: raw.landmark_rest_positions.iter().map(mm).collect(),
        landmark_bones,
        landmark_weights: raw.landmark_rest_bone_weights,
        vertices: vertices.iter().map(mm).collect(),
        triangles: tris,
        weights: dense,
    })
}

/// Bone b's joint in MANO's order: the root and wrist bones are the wrist; a digit's three
/// frames are its three joints.
pub fn bone_joint(b: usize) -> usize {
    match b {
        0 | 1 => 0,
        _ => DIGIT_ROOT[(b - 2) / 3] + (b - 2) % 3,
    }
}

/// UmeTrack joint i's MANO-order joint (the wrist's two for i >= 20).
pub fn joint_of(i: usize) -> usize {
    if i >= 20 {
        return 0;
    }
    DIGIT_ROOT[i / 4] + (i % 4).saturating_sub(1)
}

/// UmeTrack joint i's dof name in our hands' terms.
pub fn dof_name(i: usize) -> String {
    let (digit, k) = (i / 4, i % 4);
    let name = DIGIT_NAME[digit];
    // The thumb's first axis flexes it across the palm and its second lifts it out of the
    // palm's plane; the fingers' first axis spreads them and the second flexes them.
    match (digit, k) {
        (0, 0) => "thumb1_flex".into(),
        (0, 1) => "thumb1_abduct".into(),
        (_, 0) => format!("{name}1_abduct"),
        (_, 1) => format!("{name}1_flex"),
        (_, k) => format!("{name}{k}_flex"),
    }
}

/// The model as a dina hand (left, as UmeTrack defines it).
pub fn hand_model(m: &UmetrackModel, name: String) -> Result<HandModel, UmetrackError> {
    // Skin: each vertex's bones, on MANO's joints, weights as stored (no renormalisation, so
    // the mesh poses as the reference's does).
    let mut skin = Skin { offsets: vec![0], ..Default::default() };
    let push_vertex = |w: &[f64; BONES], skin: &mut Skin| {
        let mut per = [0.0; 16];
        for (b, x) in w.iter().enumerate() {
            per[bone_joint(b)] += x;
        }
        for (j, x) in per.iter().enumerate() {
            if *x > 0.0 {
                skin.joint.push(j as u8);
                skin.weight.push(*x);
            }
        }
        skin.offsets.push(skin.joint.len() as u32);
    };
    for w in &m.weights {
        push_vertex(w, &mut skin);
    }
    // The wrist opening closed by a fan about each loop's mean (mean weights too).
    let mut vertices = m.vertices.clone();
    let mut triangles = m.triangles.clone();
    for lp in crate::mesh::boundary::boundary_loops(&m.triangles) {
        let n = lp.len() as f64;
        let centre = lp.iter().fold(Vector3::zeros(), |s, &i| s + m.vertices[i as usize].coords / n);
        let mut w = [0.0; BONES];
        for &i in &lp {
            for (acc, x) in w.iter_mut().zip(&m.weights[i as usize]) {
                *acc += x / n;
            }
        }
        let c = vertices.len() as u32;
        vertices.push(Point3::from(centre));
        push_vertex(&w, &mut skin);
        for k in 0..lp.len() {
            triangles.push([lp[k], lp[(k + 1) % lp.len()], c]);
        }
    }
    let mut rest = Mesh::new(vertices, triangles);
    if signed_volume(&rest) < 0.0 {
        rest.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }

    // Joints: the wrist at the wrist landmark; each MANO joint at the pivot of the frame's last
    // axis (where its bone starts); tails at the next joint, the last at the fingertip.
    let mut joints = [m.landmarks[5]; 16];
    let mut tails = [Point3::origin(); 16];
    let mut tips = [Point3::origin(); 5];
    for d in 0..5 {
        let root = DIGIT_ROOT[d];
        for k in 0..3 {
            joints[root + k] = m.rest[4 * d + 1 + k];
        }
        tails[root] = m.rest[4 * d + 2];
        tails[root + 1] = m.rest[4 * d + 3];
        // The fingertip landmark, carried by the digit's last frame.
        let last = 2 + 3 * d + 2;
        let (bones, weights) = (m.landmark_bones[d], m.landmark_weights[d]);
        let heaviest = (0..3).max_by(|&a, &b| weights[a].total_cmp(&weights[b])).unwrap_or(0);
        if bones[heaviest] != last || weights[heaviest] < 0.999 {
            return Err(UmetrackError::Fingertip { landmark: d, digit: DIGIT_NAME[d], last });
        }
        tips[d] = m.landmarks[d];
        tails[root + 2] = tips[d];
    }
    tails[0] = joints[4];
    for j in 1..16 {
        if (tails[j] - joints[j]).norm() < 1e-6 {
            return Err(UmetrackError::NoLength(super::JOINT_NAMES[j]));
        }
        debug_assert!(PARENTS[j].is_some());
    }
    let dofs = (0..20)
        .map(|i| {
            let joint = joint_of(i);
            let pivot = (m.rest[i] != joints[joint]).then_some(m.rest[i]);
            Dof {
                name: dof_name(i),
                joint,
                axis: m.axes[i],
                lower: m.limits[i][0],
                upper: m.limits[i][1],
                angular: true,
                pivot,
            }
        })
        .collect();
    Ok(HandModel {
        name,
        side: Side::Left,
        rest,
        joints,
        tails,
        skin,
        dofs,
        pose_space: PoseSpace::ModelAxes,
        tip_landmarks: Some(tips),
    })
}

/// Six times the signed volume, sum of a . (b x c): positive for an outward closed surface.
fn signed_volume(mesh: &Mesh) -> f64 {
    (0..mesh.triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            a.coords.dot(&b.coords.cross(&c.coords))
        })
        .sum()
}

/// Loads an UmeTrack model file already read as JSON.
pub fn load(path: &Path, json: serde_json::Value) -> Result<LoadedHand, HandError> {
    let fail = |message: String| HandError { path: path.into(), message };
    let m =
        parse(json).map_err(|e| fail(format!("{e} (see the UmeTrack hand's format in ../shared/data/README.md)")))?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let model = hand_model(&m, name).map_err(|e| fail(e.to_string()))?;
    Ok(LoadedHand { model, warnings: Vec::new() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_joint_and_bone_lands_on_a_mano_joint_in_order() {
        // Bones: root and wrist on the wrist, then each digit's three frames on its joints.
        assert_eq!(
            (0..BONES).map(bone_joint).collect::<Vec<_>>(),
            [0, 0, 13, 14, 15, 1, 2, 3, 4, 5, 6, 10, 11, 12, 7, 8, 9]
        );
        // A digit's first two joints turn its root joint.
        assert_eq!((0..8).map(joint_of).collect::<Vec<_>>(), [13, 13, 14, 15, 1, 1, 2, 3]);
        assert_eq!(dof_name(0), "thumb1_flex");
        assert_eq!(dof_name(1), "thumb1_abduct");
        assert_eq!(dof_name(4), "index1_abduct");
        assert_eq!(dof_name(5), "index1_flex");
        assert_eq!(dof_name(19), "pinky3_flex");
        let names: std::collections::HashSet<String> = (0..20).map(dof_name).collect();
        assert_eq!(names.len(), 20);
    }
}
