//! Reading and checking demo files (TOML). Unknown keys, wrong shapes and bad values are errors
//! that name the file and the field.

use super::limits::LimitError;
use super::mano_pose::ManoPoseError;
use super::preset::PresetClash;
use super::{Anchor, Demo, DemoError, HandAnchor, HandSource, MeshSource, Object, UnknownBuiltin};
use crate::geometry::pose::rigid_parts;
use crate::geometry::transform::{validate_affine, TransformError};
use crate::geometry::Matrix4;
use crate::hand::mano::ManoError;
use crate::hand::UnknownSide;
use crate::settings::{DinaSettings, ObjectiveConfig, RinaSettings};
use serde::Deserialize;
use std::path::Path;

/// The largest MANO shape coefficient a demo may give: betas are in standard deviations of the
/// model's shape space, and captured hands stay within a few.
const MAX_BETA: f64 = 100.0;

/// What is wrong in a demo file, by the field (the file is [`DemoError::Invalid`]'s).
/// Wrapped errors' texts are part of the messages, so they are not also
/// their `source()`: the command line prints an error's sources after it.
#[derive(Debug, thiserror::Error)]
pub enum DemoProblem {
    /// TOML's message, its lines indented below the file's name.
    #[error("{0}")]
    Toml(String),
    #[error("[dina]: the deformable step is for hand anchors; this demo's anchor is rigid (remove [dina], or use hand = ...)")]
    DinaOnRigid,
    #[error(transparent)]
    Limit(#[from] LimitError),
    #[error(transparent)]
    Preset(#[from] PresetClash),
    /// `object` is the table: `anchor` or `source`.
    #[error("{object}.mesh: {error}")]
    Mesh { object: &'static str, error: UnknownBuiltin },
    #[error("{object}.transform: {error}")]
    Transform { object: &'static str, error: MatrixError },
    #[error("anchor.pose, side, betas, pca_components, pose_space, mano, joint_limits: only a hand anchor has them; remove them or use hand = ...")]
    HandKeysOnRigid,
    #[error("anchor: give either mesh or hand, not both")]
    MeshAndHand,
    #[error("anchor: missing mesh (a rigid anchor) or hand (a hand anchor)")]
    NoAnchor,
    #[error("anchor.betas, pca_components, pose_space, [anchor.mano]: only for MANO (.pkl) hands")]
    ManoKeys,
    #[error("anchor.transform: a hand's placement must be rigid (a rotation and a translation, no scale or mirror; use a left hand file for a left hand)")]
    NotRigid,
    #[error("anchor.pose.{name}: {degrees} is not a number of degrees")]
    PoseNotANumber { name: String, degrees: f64 },
    #[error("anchor.side: {0}")]
    Side(UnknownSide),
    #[error("anchor.joint_limits: '{0}'; use \"model\" (the hand model's limits) or \"include_pose\" (widened to take in the demo's pose)")]
    JointLimits(String),
    #[error("anchor.pca_components: {0}; MANO has 1 to 45")]
    Components(usize),
    #[error(
        "anchor.betas: at most 10 numbers from -{} to {} (MANO's shape, in standard deviations)",
        MAX_BETA,
        MAX_BETA
    )]
    Betas,
    #[error(
        "anchor.hand: '{0}' is neither \"builtin\", a hand .json file (skinned-hand/1 or UmeTrack) nor a MANO .pkl"
    )]
    UnknownHand(String),
    #[error("anchor.pose and [anchor.mano]: give the pose once")]
    PoseTwice,
    #[error("anchor.hand: {0}")]
    Mano(ManoError),
    #[error("anchor.side: a captured MANO pose is for the model's own side; a mirrored model has no MANO parameters (use the other side's MANO file)")]
    ManoSide,
    #[error(transparent)]
    ManoPose(#[from] ManoPoseError),
}

/// A demo's transform that is not a 4x4 invertible affine map.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MatrixError {
    /// `lengths` are the rows' lengths.
    #[error("must be 4 rows of 4 numbers (row-major), found {} rows of [{}] numbers", .lengths.len(), .lengths.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", "))]
    Shape { lengths: Vec<usize> },
    #[error(transparent)]
    Affine(#[from] TransformError),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    mesh: String,
    transform: Option<Vec<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAnchor {
    mesh: Option<String>,
    hand: Option<String>,
    side: Option<String>,
    betas: Option<Vec<f64>>,
    pca_components: Option<usize>,
    transform: Option<Vec<Vec<f64>>>,
    pose: Option<std::collections::BTreeMap<String, f64>>,
    pose_space: Option<crate::hand::mano::ManoPoseSpace>,
    mano: Option<super::mano_pose::RawManoPose>,
    joint_limits: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDemo {
    anchor: RawAnchor,
    source: RawObject,
    #[serde(default)]
    interface: super::InterfaceConfig,
    #[serde(default)]
    objective: ObjectiveConfig,
    #[serde(default)]
    rina: RinaSettings,
    dina: Option<DinaSettings>,
    #[serde(default)]
    score: super::ScoreConfig,
    method: Option<RawMethod>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMethod {
    preset: super::preset::Preset,
}

impl Demo {
    pub fn load(path: &Path) -> Result<Self, DemoError> {
        let text =
            crate::text::read_text(path).map_err(|source| DemoError::Unreadable { path: path.into(), source })?;
        Self::parse(&text, path)
    }

    /// Parses demo text; `path` names it in errors and anchors relative mesh paths.
    pub fn parse(text: &str, path: &Path) -> Result<Self, DemoError> {
        let invalid = |problem: DemoProblem| DemoError::Invalid { path: path.into(), problem };
        let raw: RawDemo = toml::from_str(crate::text::strip_bom(text))
            .map_err(|e| invalid(DemoProblem::Toml(e.to_string().trim_end().replace('\n', "\n  "))))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let anchor = anchor(raw.anchor, base, path).map_err(invalid)?;
        let mut demo = Demo {
            path: path.into(),
            anchor,
            source: object("source", raw.source, base).map_err(invalid)?,
            interface: raw.interface,
            objective: raw.objective,
            rina: raw.rina,
            dina: raw.dina.clone().unwrap_or_default(),
            score: raw.score,
            preset: Default::default(),
        };
        if let Some(method) = &raw.method {
            apply_preset(method, text, &mut demo).map_err(invalid)?;
        }
        if raw.dina.is_some() && matches!(demo.anchor, Anchor::Rigid(_)) {
            return Err(invalid(DemoProblem::DinaOnRigid));
        }
        demo.check().map_err(|e| invalid(e.into()))?;
        Ok(demo)
    }

    /// Every method setting within its range ([`super::limits`]).
    pub(crate) fn check(&self) -> Result<(), LimitError> {
        super::limits::check(self)
    }
}

/// `[method]`'s preset applied to the demo, once no setting it decides is written beside it:
/// that setting would be silently overridden.
fn apply_preset(method: &RawMethod, text: &str, demo: &mut Demo) -> Result<(), DemoProblem> {
    let table: toml::Table = toml::from_str(text).unwrap_or_default();
    let given = |key: &str| {
        let (section, name) = key.split_once('.').unwrap_or((key, ""));
        table.get(section).and_then(|s| s.get(name)).is_some()
    };
    super::preset::check_clash(method.preset, given, "[method] preset = \"paper\"")?;
    super::preset::apply(method.preset, demo);
    Ok(())
}

/// An object table (`name` is its key, for errors): its mesh, relative to `base`, and its
/// transform.
fn object(name: &'static str, o: RawObject, base: &Path) -> Result<Object, DemoProblem> {
    let mesh = MeshSource::parse(&o.mesh, base).map_err(|error| DemoProblem::Mesh { object: name, error })?;
    let transform = match o.transform {
        None => Matrix4::identity(),
        Some(rows) => matrix(&rows).map_err(|error| DemoProblem::Transform { object: name, error })?,
    };
    Ok(Object { mesh, transform })
}

/// `[anchor]`: a rigid mesh or a hand, whichever it gives (and only one).
fn anchor(mut a: RawAnchor, base: &Path, path: &Path) -> Result<Anchor, DemoProblem> {
    match (a.mesh.take(), a.hand.take()) {
        (Some(mesh), None) => {
            if a.pose.is_some()
                || a.side.is_some()
                || a.betas.is_some()
                || a.pca_components.is_some()
                || a.pose_space.is_some()
                || a.mano.is_some()
                || a.joint_limits.is_some()
            {
                return Err(DemoProblem::HandKeysOnRigid);
            }
            Ok(Anchor::Rigid(object("anchor", RawObject { mesh, transform: a.transform }, base)?))
        }
        (None, Some(hand)) => hand_anchor(&hand, a, base, path).map(Anchor::Hand),
        (Some(_), Some(_)) => Err(DemoProblem::MeshAndHand),
        (None, None) => Err(DemoProblem::NoAnchor),
    }
}

/// A hand anchor: the hand file `hand` names, its placement, pose, side and joint limits.
/// `path` is the demo file's, for warnings.
fn hand_anchor(hand: &str, a: RawAnchor, base: &Path, path: &Path) -> Result<HandAnchor, DemoProblem> {
    let mut source = hand_source(hand, &a, base)?;
    if !matches!(source, HandSource::Mano { .. })
        && (a.betas.is_some() || a.pca_components.is_some() || a.pose_space.is_some() || a.mano.is_some())
    {
        return Err(DemoProblem::ManoKeys);
    }
    let mut transform = match &a.transform {
        None => Matrix4::identity(),
        Some(rows) => matrix(rows).map_err(|error| DemoProblem::Transform { object: "anchor", error })?,
    };
    if rigid_parts(&transform, 1e-6).is_none() {
        return Err(DemoProblem::NotRigid);
    }
    let mut pose_degrees: Vec<(String, f64)> = a.pose.clone().unwrap_or_default().into_iter().collect();
    if let (Some(mano), HandSource::Mano { path: model_path, betas, components, space }) = (&a.mano, &mut source) {
        let resolved = captured_mano(mano, &a, model_path, *space, *components, base, path)?;
        *betas = resolved.betas;
        transform *= resolved.placement;
        pose_degrees = resolved.pose;
    }
    if let Some((name, v)) = pose_degrees.iter().find(|(_, v)| !v.is_finite()) {
        return Err(DemoProblem::PoseNotANumber { name: name.clone(), degrees: *v });
    }
    let side = a.side.as_deref().map(str::parse::<crate::hand::Side>).transpose();
    let side = side.map_err(DemoProblem::Side)?;
    let limits_include_pose = match a.joint_limits.as_deref() {
        None | Some("model") => false,
        Some("include_pose") => true,
        Some(other) => return Err(DemoProblem::JointLimits(other.into())),
    };
    Ok(HandAnchor { hand: source, side, transform, pose_degrees, limits_include_pose })
}

/// The hand model `anchor.hand` names (relative to `base`), with a MANO hand's shape and pose
/// space checked.
fn hand_source(hand: &str, a: &RawAnchor, base: &Path) -> Result<HandSource, DemoProblem> {
    if hand == "builtin" {
        Ok(HandSource::Builtin)
    } else if hand.ends_with(".json") {
        Ok(HandSource::Skinned(base.join(hand)))
    } else if hand.ends_with(".pkl") {
        let components = a.pca_components.unwrap_or(crate::hand::mano::DEFAULT_COMPONENTS);
        if !(1..=45).contains(&components) {
            return Err(DemoProblem::Components(components));
        }
        let betas = a.betas.clone().unwrap_or_default();
        if betas.len() > 10 || betas.iter().any(|b| !b.is_finite() || b.abs() > MAX_BETA) {
            return Err(DemoProblem::Betas);
        }
        Ok(HandSource::Mano { path: base.join(hand), betas, components, space: a.pose_space.unwrap_or_default() })
    } else {
        Err(DemoProblem::UnknownHand(hand.into()))
    }
}

/// `[anchor.mano]`, the pose as captured, resolved against the model itself (its mean, its
/// PCA basis and its wrist joint), so the model at `model_path` is read here. Its warnings
/// are printed, naming the demo file `path`.
fn captured_mano(
    mano: &super::mano_pose::RawManoPose,
    a: &RawAnchor,
    model_path: &Path,
    space: crate::hand::mano::ManoPoseSpace,
    components: usize,
    base: &Path,
    path: &Path,
) -> Result<super::mano_pose::ResolvedPose, DemoProblem> {
    if a.pose.is_some() {
        return Err(DemoProblem::PoseTwice);
    }
    let m = crate::hand::mano::load_mano(model_path).map_err(DemoProblem::Mano)?;
    let wanted = a.side.as_deref().and_then(|s| s.parse::<crate::hand::Side>().ok());
    if wanted.is_some_and(|s| s != m.side) {
        return Err(DemoProblem::ManoSide);
    }
    let inline = a.betas.as_deref();
    let resolved = super::mano_pose::resolve(mano, base, &m, inline, space, components)?;
    for w in &resolved.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(resolved)
}

/// A 4x4 matrix from 4 rows of 4 numbers (row-major), checked to be an invertible affine map.
fn matrix(rows: &[Vec<f64>]) -> Result<Matrix4<f64>, MatrixError> {
    if rows.len() != 4 || rows.iter().any(|r| r.len() != 4) {
        return Err(MatrixError::Shape { lengths: rows.iter().map(|r| r.len()).collect() });
    }
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let m = Matrix4::from_row_slice(&flat);
    validate_affine(&m)?;
    Ok(m)
}
