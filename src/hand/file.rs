//! Hand files: `skinned-hand/1`, a JSON skeleton and skin beside an OBJ mesh in the rest pose
//! (format in `../shared/data/README.md`), and UmeTrack models, read by [`super::umetrack`].
//! Every problem is reported with the file and what to fix.
//!
//! A skeleton must sit inside its skin. One exported in another frame than its mesh (the CC0
//! MakeHuman hand's joints are 5.5 cm off its mesh) is found by centring the bones in the
//! vertices they carry ([`registration_offset`]), moved, and reported as a warning.

use super::skeleton::registration_offset;
use super::{HandModel, Side, Skin, JOINT_NAMES, PARENTS};
use crate::distance::SurfaceDistance;
use crate::geometry::{Point3, Vector3};
use crate::mesh::load::load_raw;
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", .path.display())]
pub struct HandError {
    pub path: PathBuf,
    pub message: String,
}

#[derive(Deserialize)]
struct RawHand {
    format: String,
    #[serde(default)]
    side: Option<String>,
    #[serde(default)]
    units: Option<String>,
    mesh: String,
    vertex_count: usize,
    joint_names: Vec<String>,
    parents: Vec<i64>,
    joints: Vec<[f64; 3]>,
    bone_tails: Vec<[f64; 3]>,
    skin: Vec<(i64, i64, f64)>,
}

/// Loads a hand file: a `skinned-hand/1` JSON file and the mesh it names, or an UmeTrack hand
/// model ([`super::umetrack`]), told apart by their keys.
pub fn load_skinned_hand(path: &Path) -> Result<LoadedHand, HandError> {
    let fail = |message: String| HandError { path: path.into(), message };
    let text = crate::text::read_text(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => fail("no such file; check the path".into()),
        _ => fail(format!("cannot read the file ({e}); check that it is a readable file")),
    })?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| fail(format!("not JSON: {e}; a hand file is a skinned-hand/1 file or an UmeTrack hand model")))?;
    if super::umetrack::is_umetrack(&json) {
        return super::umetrack::load(path, json);
    }
    let raw: RawHand = serde_json::from_value(json).map_err(|e| {
        fail(format!("not a skinned-hand/1 file ({e}), nor an UmeTrack hand model (see docs/captured.md)"))
    })?;
    if raw.format != "skinned-hand/1" {
        return Err(fail(format!("format is '{}'; dina reads 'skinned-hand/1'", raw.format)));
    }
    let side = match raw.side.as_deref() {
        None => Side::Right,
        Some(s) => s.parse().map_err(|e| fail(format!("side {e}")))?,
    };
    if let Some(units) = raw.units.as_deref() {
        if units != "metres" && units != "meters" {
            return Err(fail(format!("units are '{units}'; dina expects metres (scale the file)")));
        }
    }
    if raw.joint_names != JOINT_NAMES {
        return Err(fail(format!("joint_names must be the 16 MANO joints in order: {}", JOINT_NAMES.join(", "))));
    }
    let expected: Vec<i64> = PARENTS.iter().map(|p| p.map_or(-1, |p| p as i64)).collect();
    if raw.parents != expected {
        return Err(fail(format!("parents must be MANO's tree {expected:?}, found {:?}", raw.parents)));
    }
    let points = |name: &str, list: &[[f64; 3]]| -> Result<[Point3<f64>; 16], HandError> {
        if list.len() != 16 || list.iter().flatten().any(|x| !x.is_finite()) {
            return Err(fail(format!("{name} must hold 16 finite [x, y, z] points")));
        }
        Ok(std::array::from_fn(|j| Point3::from(list[j])))
    };
    let joints = points("joints", &raw.joints)?;
    let tails = points("bone_tails", &raw.bone_tails)?;

    let mesh_path = path.parent().unwrap_or(Path::new(".")).join(&raw.mesh);
    let rest = load_raw(&mesh_path).map_err(|e| fail(format!("its mesh: {e}")))?;
    if rest.vertices.len() != raw.vertex_count {
        return Err(fail(format!(
            "vertex_count is {} but {} has {} vertices",
            raw.vertex_count,
            mesh_path.display(),
            rest.vertices.len()
        )));
    }
    let mut lists = vec![Vec::new(); rest.vertices.len()];
    for (k, &(v, j, w)) in raw.skin.iter().enumerate() {
        if v < 0 || v as usize >= lists.len() || !(0..16).contains(&j) || !w.is_finite() || w < 0.0 {
            return Err(fail(format!(
                "skin entry {k} is [{v}, {j}, {w}]: the vertex must be below {}, the joint below 16, the weight finite and not negative",
                lists.len()
            )));
        }
        if w > 0.0 {
            lists[v as usize].push((j as usize, w));
        }
    }
    for (v, list) in lists.iter().enumerate() {
        let total: f64 = list.iter().map(|x| x.1).sum();
        if (total - 1.0).abs() > 1e-3 {
            return Err(fail(format!("the skin weights of vertex {v} sum to {total:.4}, not 1")));
        }
    }
    let skin = Skin::from_lists(&lists);
    let mut warnings = Vec::new();
    let (mut joints, mut tails) = (joints, tails);
    let dominant: Vec<usize> = (0..rest.vertices.len()).map(|v| skin.dominant(v)).collect();
    let offset = registration_offset(&rest.vertices, &dominant, &joints, &tails);
    if offset.norm() > OFFSET_TOLERANCE {
        joints = joints.map(|p| p + offset);
        tails = tails.map(|p| p + offset);
        warnings.push(HandWarning::SkeletonOffset(offset));
    }
    let surface = SurfaceDistance::new(&rest);
    for j in 1..16 {
        let c = surface.closest(&joints[j]);
        if !surface.signed(&joints[j], c).inside && c.distance > OFFSET_TOLERANCE {
            return Err(fail(format!(
                "joint '{}' lies {:.1} mm outside the hand's mesh: the skeleton does not fit this mesh",
                JOINT_NAMES[j],
                c.distance * 1e3
            )));
        }
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let model = HandModel::new(name, side, rest, joints, tails, skin).map_err(|e| fail(e.to_string()))?;
    Ok(LoadedHand { model, warnings })
}

/// Why the mesh a hand file names could not be found out.
#[derive(Debug, thiserror::Error)]
pub enum NamedMeshError {
    #[error("{}: cannot read ({error})", .path.display())]
    Unreadable { path: PathBuf, error: std::io::Error },
    #[error("{}: not JSON ({error})", .path.display())]
    NotJson { path: PathBuf, error: serde_json::Error },
    #[error("{}: no mesh", .path.display())]
    NoMesh { path: PathBuf },
}

/// The mesh file a hand file names: a `skinned-hand/1` file's `mesh`, resolved against the file;
/// `None` for an UmeTrack model, which holds its own mesh.
pub fn named_mesh(path: &Path) -> Result<Option<PathBuf>, NamedMeshError> {
    let text = crate::text::read_text(path).map_err(|error| NamedMeshError::Unreadable { path: path.into(), error })?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|error| NamedMeshError::NotJson { path: path.into(), error })?;
    if super::umetrack::is_umetrack(&json) {
        return Ok(None);
    }
    let mesh = json.get("mesh").and_then(|m| m.as_str()).ok_or_else(|| NamedMeshError::NoMesh { path: path.into() })?;
    Ok(Some(path.parent().unwrap_or(Path::new(".")).join(mesh)))
}

/// A skeleton further than this from the centre of its skin is moved there (metres).
pub const OFFSET_TOLERANCE: f64 = 0.002;

/// What was odd about a hand file, and what was done about it.
#[derive(Clone, Debug, PartialEq)]
pub enum HandWarning {
    /// The joints were not centred in the skin they carry (exported in another frame): they were
    /// moved by this translation, metres.
    SkeletonOffset(Vector3<f64>),
}

impl std::fmt::Display for HandWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HandWarning::SkeletonOffset(t) => write!(
                f,
                "the skeleton sits {:.1} mm away from the middle of its skin; dina moved the joints by ({:.1}, {:.1}, {:.1}) mm to centre the bones in their fingers",
                t.norm() * 1e3,
                t.x * 1e3,
                t.y * 1e3,
                t.z * 1e3
            ),
        }
    }
}

/// A hand as loaded, with its warnings.
#[derive(Clone, Debug)]
pub struct LoadedHand {
    pub model: HandModel,
    pub warnings: Vec<HandWarning>,
}
