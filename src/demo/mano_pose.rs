//! MANO poses the way capture datasets and the common MANO layers (manopth, smplx) store them,
//! turned into a demo's hand placement and articulation (`[anchor.mano]` in a demo file).
//!
//! ```toml
//! [anchor]
//! hand = "MANO_RIGHT.pkl"
//! pose_space = "pca"           # what DINA optimises: "pca" (the paper's) or "axis_angle"
//! pca_components = 45
//! [anchor.mano]
//! file = "grasp.npz"           # optional: a .npz or .json holding the arrays below
//! hand_pose = "hand_pose"      # 45 axis-angle numbers (the 15 finger joints), or 48 with the
//!                              # global rotation first; inline numbers, or a key of `file`
//! # pca = [...]                # or PCA coefficients (any number), instead of hand_pose
//! global_orient = [0, 0, 0]    # axis-angle about the wrist joint (if not in a 48-number pose)
//! transl = [0, 0, 0]
//! betas = "betas"              # or [anchor] betas
//! flat_hand_mean = false       # false: the numbers are relative to MANO's mean pose
//! ```
//!
//! The pose the numbers stand for is F = m + h (axis-angle; m = hands_mean, or 0 with
//! `flat_hand_mean = true`) or F = m + sum_k c_k C_k (PCA), as in the layers; the hand is placed
//! by v = R(global_orient) (v_local - J_0) + J_0 + transl, J_0 the shaped wrist joint, then by
//! `[anchor] transform` if given. In the PCA pose space the articulation is the least-squares
//! PCA code of F (exact with all 45 components; with fewer, F's distance from their span is a
//! warning); in the axis-angle space it is F - hands_mean itself.

use crate::geometry::{Matrix4, Vector3};
use crate::hand::mano::{ManoModel, ManoPoseSpace};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A value inline, or the name of an array in the table's `file`.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum Given {
    Numbers(Vec<f64>),
    Key(String),
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawManoPose {
    pub file: Option<String>,
    pub hand_pose: Option<Given>,
    pub pca: Option<Given>,
    pub global_orient: Option<Given>,
    pub transl: Option<Given>,
    pub betas: Option<Given>,
    #[serde(default)]
    pub flat_hand_mean: bool,
}

/// What a MANO pose resolves to.
#[derive(Clone, Debug)]
pub struct ResolvedPose {
    /// The hand model's world placement (before `[anchor] transform`).
    pub placement: Matrix4<f64>,
    /// The articulation, by dof name (`pca_k`, or `aa_k` in the axis-angle space).
    pub pose: Vec<(String, f64)>,
    pub betas: Vec<f64>,
    pub warnings: Vec<String>,
}

/// What is wrong with `[anchor.mano]`, by the field. Wrapped errors' texts are part of the messages, so they are not also
/// their `source()`: the command line prints an error's sources after it.
#[derive(Debug, thiserror::Error)]
pub enum ManoPoseError {
    #[error("anchor.mano.file: {0}")]
    File(PoseFileError),
    #[error("anchor.mano.betas and anchor.betas: give the shape once")]
    BetasTwice,
    #[error("anchor.mano.betas: {0} numbers; MANO's shape has at most 10")]
    TooManyBetas(usize),
    /// `name` is the pose space's dof.
    #[error("anchor.mano: the pose's {name} is {value:.3}, beyond the pose space's limit of {limit} (a pose far from any hand?)")]
    BeyondLimit { name: String, value: f64, limit: f64 },
    #[error("anchor.mano.{field} = \"{key}\" names an array, but there is no anchor.mano.file")]
    NoFile { field: &'static str, key: String },
    /// `arrays` are the float arrays the file has.
    #[error("anchor.mano.{field}: {} has no float array '{key}'; it has {}", .file.display(), if .arrays.is_empty() { "none".to_string() } else { .arrays.join(", ") })]
    NoArray { field: &'static str, file: PathBuf, key: String, arrays: Vec<String> },
    #[error("anchor.mano.{field}: {value} is not a finite number")]
    NotFinite { field: &'static str, value: f64 },
    #[error("anchor.mano.{field}: {n} numbers; it is 3")]
    NotThree { field: &'static str, n: usize },
    #[error("anchor.mano: give hand_pose or pca, not both")]
    HandPoseAndPca,
    #[error("anchor.mano: give hand_pose (axis-angle) or pca (PCA coefficients)")]
    NoFingerPose,
    #[error("anchor.mano.hand_pose has 48 numbers (the global rotation first) and global_orient is given too; give one of them")]
    OrientTwice,
    #[error("anchor.mano.hand_pose: {0} numbers; MANO's pose is 45 axis-angle numbers (15 joints x 3), or 48 with the global rotation first")]
    HandPoseLength(usize),
    #[error("anchor.mano.pca: {0} coefficients; MANO has 1 to 45")]
    PcaLength(usize),
    /// The least-squares solve of the PCA code failed; the text is nalgebra's.
    #[error("anchor.mano: {0}")]
    Solve(&'static str),
}

/// Why a MANO pose file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum PoseFileError {
    #[error("{}: cannot read it as .npz ({error})", .path.display())]
    NotNpz { path: PathBuf, error: std::io::Error },
    #[error("{}: array '{name}': {error}", .path.display())]
    Array { path: PathBuf, name: String, error: std::io::Error },
    #[error("{}: cannot read it ({error})", .path.display())]
    Unreadable { path: PathBuf, error: std::io::Error },
    #[error("{}: not JSON ({error})", .path.display())]
    NotJson { path: PathBuf, error: serde_json::Error },
    #[error("{}: not a JSON object", .path.display())]
    NotObject { path: PathBuf },
    #[error("{}: a MANO pose file is .npz or .json", .path.display())]
    Extension { path: PathBuf },
}

/// The arrays of a `.npz` or `.json` file, flattened, by name.
fn read_arrays(path: &Path) -> Result<BTreeMap<String, Vec<f64>>, PoseFileError> {
    let array = |name: &str| {
        let (path, name) = (path.to_path_buf(), name.to_string());
        move |error| PoseFileError::Array { path, name, error }
    };
    match path.extension().and_then(|e| e.to_str()) {
        Some("npz") => {
            let mut npz = npyz::npz::NpzArchive::open(path)
                .map_err(|error| PoseFileError::NotNpz { path: path.into(), error })?;
            let names: Vec<String> = npz.array_names().map(String::from).collect();
            let mut out = BTreeMap::new();
            for name in names {
                let Some(file) = npz.by_name(&name).map_err(array(&name))? else {
                    continue;
                };
                let float = match file.dtype() {
                    npyz::DType::Plain(t) if t.type_char() == npyz::TypeChar::Float => Some(t.size_field()),
                    _ => None,
                };
                let values = match float {
                    Some(8) => file.into_vec::<f64>(),
                    Some(4) => file.into_vec::<f32>().map(|v| v.into_iter().map(f64::from).collect()),
                    _ => continue, // not a float array (strings, ints): not a pose
                }
                .map_err(array(&name))?;
                out.insert(name, values);
            }
            Ok(out)
        }
        Some("json") => {
            let text =
                crate::text::read_text(path).map_err(|error| PoseFileError::Unreadable { path: path.into(), error })?;
            let value: serde_json::Value =
                serde_json::from_str(&text).map_err(|error| PoseFileError::NotJson { path: path.into(), error })?;
            let serde_json::Value::Object(map) = value else {
                return Err(PoseFileError::NotObject { path: path.into() });
            };
            fn flatten(v: &serde_json::Value, out: &mut Vec<f64>) -> bool {
                match v {
                    serde_json::Value::Number(n) => n.as_f64().map(|x| out.push(x)).is_some(),
                    serde_json::Value::Array(a) => a.iter().all(|x| flatten(x, out)),
                    _ => false,
                }
            }
            Ok(map
                .iter()
                .filter_map(|(k, v)| {
                    let mut out = Vec::new();
                    flatten(v, &mut out).then(|| (k.clone(), out))
                })
                .collect())
        }
        _ => Err(PoseFileError::Extension { path: path.into() }),
    }
}

/// Rodrigues: the rotation of axis-angle `r`.
fn rotation(r: &Vector3<f64>) -> nalgebra::Matrix3<f64> {
    nalgebra::Rotation3::from_scaled_axis(*r).into_inner()
}

/// Resolves `raw` for MANO model `m` (file paths relative to `base`); `inline_betas` from
/// `[anchor] betas`. Errors name the field.
pub fn resolve(
    raw: &RawManoPose,
    base: &Path,
    m: &ManoModel,
    inline_betas: Option<&[f64]>,
    space: ManoPoseSpace,
    components: usize,
) -> Result<ResolvedPose, ManoPoseError> {
    let file = raw.file.as_ref().map(|f| base.join(f));
    let arrays = match &file {
        Some(f) => read_arrays(f).map_err(ManoPoseError::File)?,
        None => BTreeMap::new(),
    };
    let fields = Fields { file, arrays };
    let mut orient = three("global_orient", fields.value("global_orient", &raw.global_orient)?)?;
    let hand = fields.value("hand_pose", &raw.hand_pose)?;
    let pca = fields.value("pca", &raw.pca)?;
    let full = finger_pose(raw, m, hand, pca, &mut orient)?;
    let transl = three("transl", fields.value("transl", &raw.transl)?)?;
    let betas = match (fields.value("betas", &raw.betas)?, inline_betas) {
        (Some(_), Some(_)) => return Err(ManoPoseError::BetasTwice),
        (Some(b), None) => b,
        (None, b) => b.map(|b| b.to_vec()).unwrap_or_default(),
    };
    if betas.len() > 10 {
        return Err(ManoPoseError::TooManyBetas(betas.len()));
    }
    let mut warnings = Vec::new();
    let pose = articulation(m, &full, space, components, &mut warnings)?;
    let limit = crate::hand::mano_rig::PCA_LIMIT;
    if let Some((name, v)) = pose.iter().find(|(_, v)| v.abs() > limit) {
        return Err(ManoPoseError::BeyondLimit { name: name.clone(), value: *v, limit });
    }
    let placement = placement(m, &betas, &orient, &transl);
    Ok(ResolvedPose { placement, pose, betas, warnings })
}

/// Where `[anchor.mano]`'s fields find their numbers: inline, or in `file`'s arrays.
struct Fields {
    file: Option<std::path::PathBuf>,
    arrays: BTreeMap<String, Vec<f64>>,
}

impl Fields {
    /// The numbers of field `field`, if given, checked finite.
    fn value(&self, field: &'static str, given: &Option<Given>) -> Result<Option<Vec<f64>>, ManoPoseError> {
        let v = match given {
            None => return Ok(None),
            Some(Given::Numbers(v)) => v.clone(),
            Some(Given::Key(key)) => {
                let Some(f) = &self.file else {
                    return Err(ManoPoseError::NoFile { field, key: key.clone() });
                };
                self.arrays.get(key).cloned().ok_or_else(|| ManoPoseError::NoArray {
                    field,
                    file: f.clone(),
                    key: key.clone(),
                    arrays: self.arrays.keys().cloned().collect(),
                })?
            }
        };
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(ManoPoseError::NotFinite { field, value: *x });
        }
        Ok(Some(v))
    }
}

/// A 3-vector field (zero when not given).
fn three(field: &'static str, v: Option<Vec<f64>>) -> Result<Vector3<f64>, ManoPoseError> {
    match v {
        None => Ok(Vector3::zeros()),
        Some(v) if v.len() == 3 => Ok(Vector3::new(v[0], v[1], v[2])),
        Some(v) => Err(ManoPoseError::NotThree { field, n: v.len() }),
    }
}

/// F, the 45 finger axis-angles that `hand_pose` or `pca` stand for (exactly one of them is
/// given). A 48-number `hand_pose` holds the global rotation first, which sets `orient`.
fn finger_pose(
    raw: &RawManoPose,
    m: &ManoModel,
    hand: Option<Vec<f64>>,
    pca: Option<Vec<f64>>,
    orient: &mut Vector3<f64>,
) -> Result<Vec<f64>, ManoPoseError> {
    let mean: Vec<f64> = if raw.flat_hand_mean { vec![0.0; 45] } else { m.hands_mean.clone() };
    match (hand, pca) {
        (Some(_), Some(_)) => Err(ManoPoseError::HandPoseAndPca),
        (None, None) => Err(ManoPoseError::NoFingerPose),
        (Some(h), None) => {
            let h = match h.len() {
                45 => h,
                48 => {
                    if raw.global_orient.is_some() {
                        return Err(ManoPoseError::OrientTwice);
                    }
                    *orient = Vector3::new(h[0], h[1], h[2]);
                    h[3..].to_vec()
                }
                n => return Err(ManoPoseError::HandPoseLength(n)),
            };
            Ok((0..45).map(|i| mean[i] + h[i]).collect())
        }
        (None, Some(c)) => {
            if c.is_empty() || c.len() > 45 {
                return Err(ManoPoseError::PcaLength(c.len()));
            }
            Ok((0..45)
                .map(|i| mean[i] + c.iter().zip(&m.hands_components).map(|(c, comp)| c * comp[i]).sum::<f64>())
                .collect())
        }
    }
}

/// The articulation of finger pose `full` in the pose space DINA optimises, by dof name. In
/// the PCA space with fewer than 45 components a pose off their span gets a warning.
fn articulation(
    m: &ManoModel,
    full: &[f64],
    space: ManoPoseSpace,
    components: usize,
    warnings: &mut Vec<String>,
) -> Result<Vec<(String, f64)>, ManoPoseError> {
    let offset: Vec<f64> = (0..45).map(|i| full[i] - m.hands_mean[i]).collect();
    Ok(match space {
        ManoPoseSpace::AxisAngle => offset.iter().enumerate().map(|(k, v)| (format!("aa_{k}"), *v)).collect(),
        ManoPoseSpace::Pca => {
            // Least squares: C^T c = F - m over the first K components.
            let k = components.clamp(1, 45);
            let c = nalgebra::DMatrix::from_fn(45, k, |i, j| m.hands_components[j][i]);
            let rhs = nalgebra::DVector::from_column_slice(&offset);
            let code = c.clone().svd(true, true).solve(&rhs, 1e-12).map_err(ManoPoseError::Solve)?;
            let residual = (&c * &code - &rhs).norm();
            if residual > 1e-6 {
                warnings.push(format!(
                    "the pose is {residual:.4} rad (axis-angle) from the span of the first {k} PCA components, and DINA starts from the nearest pose in it; use pca_components = 45 or pose_space = \"axis_angle\" to keep it as given"
                ));
            }
            code.iter().enumerate().map(|(j, v)| (format!("pca_{j}"), *v)).collect()
        }
    })
}

/// The hand's placement: v = R(orient) (v_local - J_0) + J_0 + transl, J_0 the wrist joint of
/// the hand shaped by `betas`.
fn placement(m: &ManoModel, betas: &[f64], orient: &Vector3<f64>, transl: &Vector3<f64>) -> Matrix4<f64> {
    let j0 = Vector3::from(m.joints(&m.shaped(betas))[0]);
    let r = rotation(orient);
    let mut placement = Matrix4::identity();
    placement.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    placement.fixed_view_mut::<3, 1>(0, 3).copy_from(&(j0 + transl - r * j0));
    placement
}
