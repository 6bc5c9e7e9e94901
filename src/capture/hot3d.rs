//! HOT3D sequences (Banerjee et al., CVPR 2025) as their data loaders read them: per frame both
//! hands' UmeTrack pose (`umetrack_hand_pose_trajectory.jsonl`: the wrist's translation and
//! quaternion wxyz, 22 joint angles), the same hands as MANO parameters
//! (`mano_hand_pose_trajectory.jsonl`), every object's world pose (`dynamic_objects.csv`), the
//! subject's UmeTrack hand (`umetrack_hand_user_profile.json`) and the availability masks
//! (`masks/mask_*_pose_available.csv`, per camera stream). Hand "0" is the left, "1" the right.
//! The object library is a folder of `UID.glb` meshes with `instance.json` naming each uid.

use crate::geometry::Matrix4;
use crate::hand::Side;
use nalgebra::{Quaternion, Translation3, UnitQuaternion};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", .path.display())]
pub struct CaptureError {
    pub path: PathBuf,
    pub message: String,
}

fn fail(path: &Path, message: impl Into<String>) -> CaptureError {
    CaptureError { path: path.into(), message: message.into() }
}

/// One hand in one frame, as UmeTrack poses it.
#[derive(Clone, Debug, PartialEq)]
pub struct UmetrackPose {
    /// The wrist's world pose (rigid).
    pub wrist: Matrix4<f64>,
    /// The 22 joint angles, radians.
    pub joint_angles: Vec<f64>,
}

/// One hand in one frame, as MANO parameters (HOT3D: smplx with 15 PCA coefficients, not a flat
/// hand mean; the wrist rotation as `global_orient`, its translation added after).
#[derive(Clone, Debug, PartialEq)]
pub struct ManoPose {
    pub pca: Vec<f64>,
    pub wrist: Matrix4<f64>,
    pub betas: Vec<f64>,
}

#[derive(Clone, Debug, Default)]
pub struct Frame {
    pub timestamp: i64,
    /// Left, right.
    pub hands: [Option<UmetrackPose>; 2],
    /// The objects' world poses, by uid.
    pub objects: BTreeMap<String, Matrix4<f64>>,
    /// What the masks say (true where they say nothing).
    pub hand_pose_available: bool,
    pub object_pose_available: bool,
}

/// A sequence's frames and files.
#[derive(Clone, Debug)]
pub struct Sequence {
    pub dir: PathBuf,
    pub frames: Vec<Frame>,
    pub profile: PathBuf,
}

pub fn side_index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

/// A rigid transform from a translation and a quaternion (w, x, y, z), checked.
fn rigid(t: &[f64], q: &[f64]) -> Option<Matrix4<f64>> {
    if t.len() != 3 || q.len() != 4 || t.iter().chain(q).any(|x| !x.is_finite()) {
        return None;
    }
    let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
    if (quat.norm() - 1.0).abs() > 1e-3 {
        return None;
    }
    let r = UnitQuaternion::from_quaternion(quat);
    Some(Translation3::new(t[0], t[1], t[2]).to_homogeneous() * r.to_homogeneous())
}

fn read(path: &Path) -> Result<String, CaptureError> {
    crate::text::read_text(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => fail(path, "missing: a HOT3D sequence folder holds it; check the folder"),
        _ => fail(path, format!("cannot read it ({e})")),
    })
}

/// The lines of a `.jsonl` file, parsed, with their line numbers.
fn json_lines(path: &Path) -> Result<Vec<(usize, serde_json::Value)>, CaptureError> {
    let text = read(path)?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v = serde_json::from_str(line).map_err(|e| fail(path, format!("line {}: not JSON ({e})", i + 1)))?;
        out.push((i + 1, v));
    }
    Ok(out)
}

fn numbers(v: &serde_json::Value) -> Option<Vec<f64>> {
    v.as_array()?.iter().map(|x| x.as_f64()).collect()
}

/// A hand's wrist pose from `{"wrist_xform": {"t_xyz", "q_wxyz"}}`.
fn wrist(hand: &serde_json::Value) -> Option<Matrix4<f64>> {
    let x = hand.get("wrist_xform")?;
    rigid(&numbers(x.get("t_xyz")?)?, &numbers(x.get("q_wxyz")?)?)
}

/// `timestamp[ns],stream_id,mask` rows: per timestamp, whether every stream that speaks says
/// true. A missing file says nothing.
fn mask(path: &Path) -> Result<BTreeMap<i64, bool>, CaptureError> {
    let mut out = BTreeMap::new();
    if !path.exists() {
        return Ok(out);
    }
    let text = read(path)?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    if header.trim() != "timestamp[ns],stream_id,mask" {
        return Err(fail(path, format!("header is '{header}'; HOT3D masks have timestamp[ns],stream_id,mask")));
    }
    for (i, line) in lines.enumerate() {
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let (Some(Ok(t)), Some(m)) = (cols.first().map(|c| c.parse::<i64>()), cols.get(2)) else {
            return Err(fail(path, format!("line {}: '{line}' is not timestamp,stream,True|False", i + 2)));
        };
        let ok = match *m {
            "True" => true,
            "False" => false,
            _ => return Err(fail(path, format!("line {}: mask '{m}' is neither True nor False", i + 2))),
        };
        *out.entry(t).or_insert(true) &= ok;
    }
    Ok(out)
}

/// Every object's world pose per timestamp, from `dynamic_objects.csv`.
fn object_poses(path: &Path) -> Result<BTreeMap<i64, BTreeMap<String, Matrix4<f64>>>, CaptureError> {
    let text = read(path)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').map(str::trim).collect();
    let want =
        ["object_uid", "timestamp[ns]", "t_wo_x[m]", "t_wo_y[m]", "t_wo_z[m]", "q_wo_w", "q_wo_x", "q_wo_y", "q_wo_z"];
    let col: Vec<usize> = want
        .iter()
        .map(|w| header.iter().position(|h| h == w))
        .collect::<Option<_>>()
        .ok_or_else(|| fail(path, format!("the header must name {}", want.join(","))))?;
    let mut out: BTreeMap<i64, BTreeMap<String, Matrix4<f64>>> = BTreeMap::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |k: usize| cols.get(col[k]).copied().unwrap_or("");
        let bad = || fail(path, format!("line {}: not an object pose ({line})", i + 2));
        let t: i64 = get(1).parse().map_err(|_| bad())?;
        let v: Vec<f64> = (2..9).map(|k| get(k).parse::<f64>()).collect::<Result<_, _>>().map_err(|_| bad())?;
        let m = rigid(&v[..3], &v[3..]).ok_or_else(bad)?;
        out.entry(t).or_default().insert(get(0).to_string(), m);
    }
    Ok(out)
}

/// Reads a sequence folder: its UmeTrack trajectory, object poses, masks and profile.
pub fn load_sequence(dir: &Path) -> Result<Sequence, CaptureError> {
    if !dir.is_dir() {
        return Err(fail(
            dir,
            "not a folder: give a HOT3D sequence folder (it holds umetrack_hand_pose_trajectory.jsonl)",
        ));
    }
    let trajectory = dir.join("umetrack_hand_pose_trajectory.jsonl");
    let lines = json_lines(&trajectory)?;
    let objects = object_poses(&dir.join("dynamic_objects.csv"))?;
    let hand_mask = mask(&dir.join("masks/mask_hand_pose_available.csv"))?;
    let object_mask = mask(&dir.join("masks/mask_object_pose_available.csv"))?;
    let mut frames = Vec::new();
    for (line, v) in lines {
        let bad = |what: &str| fail(&trajectory, format!("line {line}: {what}"));
        let timestamp = v.get("timestamp_ns").and_then(|t| t.as_i64()).ok_or_else(|| bad("no timestamp_ns"))?;
        let poses = v.get("hand_poses").ok_or_else(|| bad("no hand_poses"))?;
        let mut hands = [None, None];
        for (k, key) in ["0", "1"].iter().enumerate() {
            let Some(h) = poses.get(*key) else { continue };
            let wrist = wrist(h)
                .ok_or_else(|| bad(&format!("hand {key}: wrist_xform is not a translation and a unit quaternion")))?;
            let joint_angles = h
                .get("joint_angles")
                .and_then(numbers)
                .filter(|a| a.len() == crate::hand::umetrack::JOINTS && a.iter().all(|x| x.is_finite()))
                .ok_or_else(|| bad(&format!("hand {key}: joint_angles must be 22 finite numbers")))?;
            hands[k] = Some(UmetrackPose { wrist, joint_angles });
        }
        frames.push(Frame {
            timestamp,
            hands,
            objects: objects.get(&timestamp).cloned().unwrap_or_default(),
            hand_pose_available: hand_mask.get(&timestamp).copied().unwrap_or(true),
            object_pose_available: object_mask.get(&timestamp).copied().unwrap_or(true),
        });
    }
    if frames.is_empty() {
        return Err(fail(&trajectory, "holds no frame"));
    }
    frames.sort_by_key(|f| f.timestamp);
    Ok(Sequence { dir: dir.into(), frames, profile: dir.join("umetrack_hand_user_profile.json") })
}

/// The MANO parameters of one hand at one timestamp.
pub fn mano_pose(dir: &Path, timestamp: i64, side: Side) -> Result<ManoPose, CaptureError> {
    let path = dir.join("mano_hand_pose_trajectory.jsonl");
    let key = ["0", "1"][side_index(side)];
    for (line, v) in json_lines(&path)? {
        if v.get("timestamp_ns").and_then(|t| t.as_i64()) != Some(timestamp) {
            continue;
        }
        let bad = |what: &str| fail(&path, format!("line {line}: hand {key}: {what}"));
        let h = v
            .get("hand_poses")
            .and_then(|p| p.get(key))
            .ok_or_else(|| bad("this hand has no MANO pose in this frame"))?;
        let pca = h
            .get("pose")
            .and_then(numbers)
            .filter(|p| p.len() == 15)
            .ok_or_else(|| bad("pose must be 15 PCA coefficients"))?;
        let betas = h
            .get("betas")
            .and_then(numbers)
            .filter(|b| b.len() == 10)
            .ok_or_else(|| bad("betas must be 10 numbers"))?;
        let wrist = wrist(h).ok_or_else(|| bad("wrist_xform is not a translation and a unit quaternion"))?;
        return Ok(ManoPose { pca, wrist, betas });
    }
    Err(fail(&path, format!("no MANO pose at timestamp {timestamp}")))
}

/// An object library: `instance.json` (uid -> name) beside `UID.glb` meshes.
#[derive(Clone, Debug)]
pub struct ObjectLibrary {
    pub dir: PathBuf,
    pub names: BTreeMap<String, String>,
}

impl ObjectLibrary {
    pub fn load(dir: &Path) -> Result<Self, CaptureError> {
        if !dir.is_dir() {
            return Err(fail(dir, "not a folder: give HOT3D's object library (UID.glb files and instance.json)"));
        }
        let path = dir.join("instance.json");
        let mut names = BTreeMap::new();
        if path.exists() {
            let json: serde_json::Value =
                serde_json::from_str(&read(&path)?).map_err(|e| fail(&path, format!("not JSON ({e})")))?;
            let map = json.as_object().ok_or_else(|| fail(&path, "not an object of uid -> instance"))?;
            for (uid, v) in map {
                let name = v.get("instance_name").and_then(|n| n.as_str()).unwrap_or(uid);
                names.insert(uid.clone(), name.to_string());
            }
        }
        Ok(Self { dir: dir.into(), names })
    }

    pub fn name(&self, uid: &str) -> String {
        self.names.get(uid).cloned().unwrap_or_else(|| uid.to_string())
    }

    /// The mesh of `uid`, if the library has it.
    pub fn mesh(&self, uid: &str) -> Option<PathBuf> {
        ["glb", "gltf"].iter().map(|e| self.dir.join(format!("{uid}.{e}"))).find(|p| p.is_file())
    }

    /// The uid that `key` names (a uid, or an instance name).
    pub fn resolve(&self, key: &str) -> Option<String> {
        if self.names.contains_key(key) || self.mesh(key).is_some() {
            return Some(key.to_string());
        }
        self.names.iter().find(|(_, n)| n.as_str() == key).map(|(u, _)| u.clone())
    }
}
