//! Demo files (TOML): one demo interaction, anchor and source with their world transforms, and
//! the method's settings. Parsing and checking only; every error names the file and the field.
//!
//! ```toml
//! [anchor]
//! mesh = "builtin:rack"        # a built-in object, or a mesh path relative to this file
//! transform = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]   # row-major, optional
//!
//! # or, for a hand (the deformable anchor of DINA):
//! # hand = "builtin"           # or a skinned-hand/1 .json path relative to this file
//! # side = "left"              # optional: mirror the model into a left (or right) hand
//! # transform = ...            # the hand model's world placement (rigid)
//! # [anchor.pose]              # joint angles in degrees by dof name (missing: 0, the rest pose)
//! # index1_flex = 40.0
//!
//! [source]
//! mesh = "../meshes/mug.obj"
//!
//! [interface]                  # optional: how the ITF is extracted
//! samples = 5000
//!
//! [objective]                  # optional: weights and points of L_ITF and L_PEN
//! lambda = 2.0
//!
//! [rina]                       # optional: the rigid optimiser
//! restarts = 10
//!
//! [dina]                       # optional: the deformable step (hand anchors only)
//! iterations = 200
//! ```

use crate::geometry::pose::rigid_parts;
use crate::geometry::transform::validate_affine;
use crate::geometry::Matrix4;
use crate::hand::file::{load_skinned_hand, HandError, HandWarning};
use crate::hand::HandModel;
use crate::mesh::load::{load_mesh, MeshError};
use crate::mesh::validate::MeshWarning;
use crate::mesh::Mesh;
use crate::objective::articulated::Placement;
use crate::objective::Weights;
use crate::optimise::dina::DinaSettings;
use crate::optimise::rina::RinaSettings;
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error("{}: cannot read the demo file ({source}); check the path", .path.display())]
    Unreadable { path: PathBuf, source: std::io::Error },
    #[error("{}: {message}", .path.display())]
    Invalid { path: PathBuf, message: String },
}

/// Where a mesh comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshSource {
    Builtin(String),
    File(PathBuf),
}

impl MeshSource {
    /// `builtin:NAME`, or a path taken relative to `base`.
    pub fn parse(text: &str, base: &Path) -> Result<Self, String> {
        match text.strip_prefix("builtin:") {
            Some(b) if crate::builtin::NAMES.contains(&b) => Ok(MeshSource::Builtin(b.into())),
            Some(b) => Err(format!(
                "no built-in object 'builtin:{b}'; the built-ins are {}",
                crate::builtin::NAMES.map(|n| format!("builtin:{n}")).join(", ")
            )),
            None => Ok(MeshSource::File(base.join(text))),
        }
    }

    /// How it is written in demo files and outputs.
    pub fn name(&self) -> String {
        match self {
            MeshSource::Builtin(n) => format!("builtin:{n}"),
            MeshSource::File(p) => p.display().to_string(),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub mesh: MeshSource,
    pub transform: Matrix4<f64>,
}

/// Where a hand model comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum HandSource {
    Builtin,
    /// A `skinned-hand/1` JSON file.
    Skinned(PathBuf),
    /// A MANO model file (`MANO_RIGHT.pkl`), with its shape and PCA pose space's size.
    Mano {
        path: PathBuf,
        betas: Vec<f64>,
        components: usize,
    },
}

/// A hand anchor: the model, its world placement (rigid) and the demo's joint angles.
#[derive(Clone, Debug, PartialEq)]
pub struct HandAnchor {
    pub hand: HandSource,
    /// The side wanted; a model of the other side is mirrored (left hands from right ones).
    pub side: Option<crate::hand::Side>,
    pub transform: Matrix4<f64>,
    /// (dof name, degrees), as written.
    pub pose_degrees: Vec<(String, f64)>,
}

/// The demo's anchor: a rigid object, or a hand.
#[derive(Clone, Debug, PartialEq)]
pub enum Anchor {
    Rigid(Object),
    Hand(HandAnchor),
}

#[derive(Clone, Debug, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct InterfaceConfig {
    /// Surface samples per object for the IBS (paper authors' code: 5000).
    pub samples: usize,
    pub seed: u64,
}

impl Default for InterfaceConfig {
    fn default() -> Self {
        Self { samples: crate::sampling::DEFAULT_SAMPLES, seed: 0 }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectiveConfig {
    #[serde(flatten)]
    pub weights: Weights,
    /// At most this many anchor vertices are tested for penetration (an even stride over the
    /// vertex list when the anchor has more).
    pub pen_anchor_points: usize,
    /// Target surface samples tested for being inside the anchor.
    pub pen_target_samples: usize,
    /// At most this many ITF points enter L_ITF (an even stride over the ITF when it is
    /// larger): the cost of the optimisation is linear in it.
    pub max_itf_points: usize,
}

impl Default for ObjectiveConfig {
    fn default() -> Self {
        Self { weights: Weights::default(), pen_anchor_points: 2000, pen_target_samples: 2000, max_itf_points: 200 }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Demo {
    pub path: PathBuf,
    pub anchor: Anchor,
    pub source: Object,
    pub interface: InterfaceConfig,
    pub objective: ObjectiveConfig,
    pub rina: RinaSettings,
    pub dina: DinaSettings,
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
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDemo {
    anchor: RawAnchor,
    source: RawObject,
    #[serde(default)]
    interface: InterfaceConfig,
    #[serde(default)]
    objective: ObjectiveConfig,
    #[serde(default)]
    rina: RinaSettings,
    #[serde(default)]
    dina: DinaSettings,
}

/// The built-in default demo: the built-in hand grasping the built-in can (made by `dina grasp`).
pub const BUILTIN_DEMO: &str = include_str!("../tests/demos/builtin_hand_on_can.toml");

/// The built-in rigid demo: the built-in mug hanging by its handle on the built-in rack.
pub const BUILTIN_RIGID_DEMO: &str = include_str!("../tests/demos/builtin_mug_on_rack.toml");

impl Object {
    /// The object's mesh in world coordinates (its transform applied), with the loader's
    /// warnings (none for built-ins).
    pub fn mesh(&self, weld_tolerance: f64) -> Result<(Mesh, Vec<MeshWarning>), MeshError> {
        match &self.mesh {
            MeshSource::Builtin(name) => {
                // Names are checked when the demo is parsed.
                let mesh = crate::builtin::by_name(name).unwrap_or_default();
                Ok((mesh.transformed(&self.transform), Vec::new()))
            }
            MeshSource::File(path) => {
                let loaded = load_mesh(path, weld_tolerance)?;
                Ok((loaded.mesh.transformed(&self.transform), loaded.warnings))
            }
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum AnchorError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Hand(#[from] HandError),
    #[error("{0}")]
    Pose(String),
}

impl HandAnchor {
    /// The hand model, with the loader's warnings.
    pub fn model(&self) -> Result<(HandModel, Vec<HandWarning>), HandError> {
        let (model, warnings) = match &self.hand {
            HandSource::Builtin => (crate::hand::builtin::builtin_hand(), Vec::new()),
            HandSource::Skinned(path) => load_skinned_hand(path).map(|l| (l.model, l.warnings))?,
            HandSource::Mano { path, betas, components } => {
                let m =
                    crate::hand::mano::load_mano(path).map_err(|message| HandError { path: path.clone(), message })?;
                let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                (crate::hand::mano::hand_model(&m, betas, *components, name), Vec::new())
            }
        };
        match self.side {
            Some(side) if side != model.side => Ok((model.mirrored(), warnings)),
            _ => Ok((model, warnings)),
        }
    }

    /// The demo's articulation on `model`'s pose space (radians), checked against its limits.
    pub fn articulation(&self, model: &HandModel) -> Result<Vec<f64>, String> {
        let mut theta = model.rest_articulation();
        for (name, degrees) in &self.pose_degrees {
            let k = model.dof_index(name).ok_or_else(|| {
                let names: Vec<&str> = model.dofs.iter().map(|d| d.name.as_str()).collect();
                format!("anchor.pose.{name}: no such joint angle; the hand has {}", names.join(", "))
            })?;
            let d = &model.dofs[k];
            let r = if d.angular { degrees.to_radians() } else { *degrees };
            if !(d.lower - 1e-9..=d.upper + 1e-9).contains(&r) {
                return Err(format!(
                    "anchor.pose.{name} = {degrees} degrees is outside its limits [{:.0}, {:.0}]",
                    d.lower.to_degrees(),
                    d.upper.to_degrees()
                ));
            }
            theta[k] = r.clamp(d.lower, d.upper);
        }
        Ok(theta)
    }

    /// The hand model's world placement (checked rigid when parsed).
    pub fn placement(&self) -> Placement {
        let (rotation, translation) = rigid_parts(&self.transform, 1e-6)
            .unwrap_or_else(|| (nalgebra::Rotation3::identity(), self.transform.fixed_view::<3, 1>(0, 3).into_owned()));
        Placement { rotation: rotation.into_inner(), translation }
    }
}

impl Anchor {
    /// The anchor's world transform (for a hand: the model's placement).
    pub fn transform(&self) -> &Matrix4<f64> {
        match self {
            Anchor::Rigid(o) => &o.transform,
            Anchor::Hand(h) => &h.transform,
        }
    }

    /// How it is written in outputs.
    pub fn name(&self) -> String {
        match self {
            Anchor::Rigid(o) => o.mesh.name(),
            Anchor::Hand(h) => match &h.hand {
                HandSource::Builtin => "hand:builtin".into(),
                HandSource::Skinned(p) => format!("hand:{}", p.display()),
                HandSource::Mano { path, .. } => format!("hand:{}", path.display()),
            },
        }
    }

    /// The anchor's mesh in the demo's world (a hand in the demo's pose), with warnings.
    pub fn mesh(&self, weld_tolerance: f64) -> Result<(Mesh, Vec<String>), AnchorError> {
        self.load(weld_tolerance).map(|l| (l.mesh, l.warnings))
    }

    /// The anchor loaded: its mesh in the demo's world and, for a hand, the model, placement
    /// and the demo's articulation.
    pub fn load(&self, weld_tolerance: f64) -> Result<LoadedAnchor, AnchorError> {
        match self {
            Anchor::Rigid(o) => {
                let (mesh, warnings) = o.mesh(weld_tolerance)?;
                Ok(LoadedAnchor { mesh, hand: None, warnings: warnings.iter().map(|w| w.to_string()).collect() })
            }
            Anchor::Hand(h) => {
                let (model, warnings) = h.model()?;
                let articulation = h.articulation(&model).map_err(AnchorError::Pose)?;
                let placement = h.placement();
                let mesh = posed_hand_mesh(&model, &placement, &articulation);
                Ok(LoadedAnchor {
                    mesh,
                    hand: Some(DemoHand { model, placement, articulation }),
                    warnings: warnings.iter().map(|w| w.to_string()).collect(),
                })
            }
        }
    }
}

/// A demo's hand: the model, its world placement and the demo's articulation.
#[derive(Clone, Debug)]
pub struct DemoHand {
    pub model: HandModel,
    pub placement: Placement,
    pub articulation: Vec<f64>,
}

/// An anchor as loaded (see [`Anchor::load`]).
#[derive(Clone, Debug)]
pub struct LoadedAnchor {
    pub mesh: Mesh,
    pub hand: Option<DemoHand>,
    pub warnings: Vec<String>,
}

/// A hand's mesh at an articulation, placed in the world.
pub fn posed_hand_mesh(model: &HandModel, placement: &Placement, articulation: &[f64]) -> Mesh {
    use crate::hand::kinematics;
    let v = kinematics::skin(model, &kinematics::frames(model, articulation));
    Mesh::new(v.iter().map(|p| placement.apply(p)).collect(), model.rest.triangles.clone())
}

impl Demo {
    pub fn load(path: &Path) -> Result<Self, DemoError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| DemoError::Unreadable { path: path.into(), source })?;
        Self::parse(&text, path)
    }

    /// Parses demo text; `path` names it in errors and anchors relative mesh paths.
    pub fn parse(text: &str, path: &Path) -> Result<Self, DemoError> {
        let invalid = |message: String| DemoError::Invalid { path: path.into(), message };
        let raw: RawDemo = toml::from_str(text).map_err(|e| invalid(e.to_string().trim_end().replace('\n', "\n  ")))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let object = |name: &str, o: RawObject| -> Result<Object, DemoError> {
            let mesh = MeshSource::parse(&o.mesh, base).map_err(|e| invalid(format!("{name}.mesh: {e}")))?;
            let transform = match o.transform {
                None => Matrix4::identity(),
                Some(rows) => matrix(&rows).map_err(|e| invalid(format!("{name}.transform: {e}")))?,
            };
            Ok(Object { mesh, transform })
        };
        let anchor = match (raw.anchor.mesh, raw.anchor.hand) {
            (Some(mesh), None) => {
                if raw.anchor.pose.is_some()
                    || raw.anchor.side.is_some()
                    || raw.anchor.betas.is_some()
                    || raw.anchor.pca_components.is_some()
                {
                    return Err(invalid(
                        "anchor.pose, side, betas, pca_components: only a hand anchor has them; remove them or use hand = ..."
                            .into(),
                    ));
                }
                Anchor::Rigid(object("anchor", RawObject { mesh, transform: raw.anchor.transform })?)
            }
            (None, Some(hand)) => {
                let source = if hand == "builtin" {
                    HandSource::Builtin
                } else if hand.ends_with(".json") {
                    HandSource::Skinned(base.join(&hand))
                } else if hand.ends_with(".pkl") {
                    let components = raw.anchor.pca_components.unwrap_or(crate::hand::mano::DEFAULT_COMPONENTS);
                    if !(1..=45).contains(&components) {
                        return Err(invalid(format!("anchor.pca_components: {components}; MANO has 1 to 45")));
                    }
                    let betas = raw.anchor.betas.clone().unwrap_or_default();
                    if betas.len() > 10 || betas.iter().any(|b| !b.is_finite()) {
                        return Err(invalid("anchor.betas: at most 10 finite numbers (MANO's shape)".into()));
                    }
                    HandSource::Mano { path: base.join(&hand), betas, components }
                } else {
                    return Err(invalid(format!(
                        "anchor.hand: '{hand}' is neither \"builtin\" nor a skinned-hand/1 .json file"
                    )));
                };
                if !matches!(source, HandSource::Mano { .. })
                    && (raw.anchor.betas.is_some() || raw.anchor.pca_components.is_some())
                {
                    return Err(invalid("anchor.betas, anchor.pca_components: only for MANO (.pkl) hands".into()));
                }
                let transform = match raw.anchor.transform {
                    None => Matrix4::identity(),
                    Some(rows) => matrix(&rows).map_err(|e| invalid(format!("anchor.transform: {e}")))?,
                };
                if rigid_parts(&transform, 1e-6).is_none() {
                    return Err(invalid(
                        "anchor.transform: a hand's placement must be rigid (a rotation and a translation, no scale or mirror; use a left hand file for a left hand)".into(),
                    ));
                }
                let pose_degrees: Vec<(String, f64)> = raw.anchor.pose.unwrap_or_default().into_iter().collect();
                if let Some((name, v)) = pose_degrees.iter().find(|(_, v)| !v.is_finite()) {
                    return Err(invalid(format!("anchor.pose.{name}: {v} is not a number of degrees")));
                }
                let side = match raw.anchor.side.as_deref() {
                    None => None,
                    Some("right") => Some(crate::hand::Side::Right),
                    Some("left") => Some(crate::hand::Side::Left),
                    Some(other) => return Err(invalid(format!("anchor.side: '{other}'; use \"right\" or \"left\""))),
                };
                Anchor::Hand(HandAnchor { hand: source, side, transform, pose_degrees })
            }
            (Some(_), Some(_)) => return Err(invalid("anchor: give either mesh or hand, not both".into())),
            (None, None) => {
                return Err(invalid("anchor: missing mesh (a rigid anchor) or hand (a hand anchor)".into()))
            }
        };
        let demo = Demo {
            path: path.into(),
            anchor,
            source: object("source", raw.source)?,
            interface: raw.interface,
            objective: raw.objective,
            rina: raw.rina,
            dina: raw.dina,
        };
        demo.check().map_err(invalid)?;
        Ok(demo)
    }

    fn check(&self) -> Result<(), String> {
        let positive = |name: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(format!("{name} must be a positive number, found {v}"))
            }
        };
        let non_negative = |name: &str, v: f64| {
            if v >= 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(format!("{name} must be a number >= 0, found {v}"))
            }
        };
        if self.interface.samples == 0 {
            return Err("interface.samples must be at least 1".into());
        }
        let r = &self.rina;
        if r.restarts == 0 || r.iterations == 0 {
            return Err("rina.restarts and rina.iterations must be at least 1".into());
        }
        if self.objective.max_itf_points == 0 || r.screen_points == 0 || r.round == 0 {
            return Err("objective.max_itf_points, rina.screen_points and rina.round must be at least 1".into());
        }
        non_negative("rina.prune_ratio", r.prune_ratio)?;
        positive("rina.lr_rotation", r.lr_rotation)?;
        positive("rina.lr_translation", r.lr_translation)?;
        positive("rina.lr_final_fraction", r.lr_final_fraction)?;
        non_negative("rina.translation_std", r.translation_std)?;
        non_negative("rina.min_improvement", r.min_improvement)?;
        non_negative("rina.merge_translation", r.merge_translation)?;
        non_negative("rina.merge_rotation_deg", r.merge_rotation_deg)?;
        let d = &self.dina;
        if d.iterations == 0 {
            return Err("dina.iterations must be at least 1".into());
        }
        positive("dina.lr_rotation", d.lr_rotation)?;
        positive("dina.lr_translation", d.lr_translation)?;
        positive("dina.lr_articulation", d.lr_articulation)?;
        positive("dina.lr_final_fraction", d.lr_final_fraction)?;
        non_negative("dina.min_improvement", d.min_improvement)?;
        non_negative("dina.regulariser", d.regulariser)?;
        let w = &self.objective.weights;
        non_negative("objective.itf", w.itf)?;
        non_negative("objective.pen", w.pen)?;
        non_negative("objective.lambda", w.lambda)?;
        Ok(())
    }
}

/// A demo file for a hand anchor (what `dina grasp` writes): `hand` and `source` as they go in
/// the file (paths relative to it, or built-in names), the hand's placement, its joint angles
/// in degrees, and a comment (each line prefixed with `# `).
pub fn hand_demo_toml(
    comment: &str,
    hand: &str,
    side: crate::hand::Side,
    placement: &Matrix4<f64>,
    pose_degrees: &[(String, f64)],
    source: &str,
    source_transform: &Matrix4<f64>,
) -> String {
    let matrix = |m: &Matrix4<f64>| {
        let rows: Vec<String> = (0..4)
            .map(|r| format!("  [{}]", (0..4).map(|c| format!("{:.9}", m[(r, c)])).collect::<Vec<_>>().join(", ")))
            .collect();
        format!("[\n{},\n]", rows.join(",\n"))
    };
    let quote = |s: &str| toml::Value::String(s.to_string()).to_string();
    let mut out = String::new();
    for line in comment.lines() {
        out += &format!("# {line}\n");
    }
    let side = if side == crate::hand::Side::Left { "left" } else { "right" };
    out += &format!(
        "\n[anchor]\nhand = {}\nside = \"{side}\"\ntransform = {}\n\n[anchor.pose]\n",
        quote(hand),
        matrix(placement)
    );
    for (name, degrees) in pose_degrees {
        out += &format!("{name} = {degrees:.3}\n");
    }
    out += &format!("\n[source]\nmesh = {}\ntransform = {}\n", quote(source), matrix(source_transform));
    out
}

/// A 4x4 matrix from 4 rows of 4 numbers (row-major), checked to be an invertible affine map.
fn matrix(rows: &[Vec<f64>]) -> Result<Matrix4<f64>, String> {
    if rows.len() != 4 || rows.iter().any(|r| r.len() != 4) {
        let shape: Vec<String> = rows.iter().map(|r| r.len().to_string()).collect();
        return Err(format!(
            "must be 4 rows of 4 numbers (row-major), found {} rows of [{}] numbers",
            rows.len(),
            shape.join(", ")
        ));
    }
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let m = Matrix4::from_row_slice(&flat);
    validate_affine(&m)?;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Demo, String> {
        Demo::parse(text, Path::new("/demos/x.toml")).map_err(|e| e.to_string())
    }

    #[test]
    fn builtin_demo_parses() {
        let d = Demo::parse(BUILTIN_RIGID_DEMO, Path::new("builtin.toml")).unwrap();
        assert!(matches!(&d.anchor, Anchor::Rigid(o) if o.mesh == MeshSource::Builtin("rack".into())));
        let d = Demo::parse(BUILTIN_DEMO, Path::new("builtin.toml")).unwrap();
        let Anchor::Hand(h) = &d.anchor else { panic!("the default demo is a hand") };
        assert_eq!(h.hand, HandSource::Builtin);
        let (model, _) = h.model().unwrap();
        assert!(h.articulation(&model).unwrap().iter().any(|a| *a > 0.3), "the fingers are closed");
        assert_eq!(d.rina.restarts, 10);
    }

    #[test]
    fn relative_paths_and_defaults() {
        let d = parse("[anchor]\nmesh = \"a.obj\"\n[source]\nmesh = \"builtin:mug\"\n").unwrap();
        assert_eq!(d.anchor.name(), "/demos/a.obj");
        assert_eq!(d.anchor.transform(), &Matrix4::identity());
        assert_eq!(d.objective.weights.lambda, 2.0);
    }

    #[test]
    fn errors_name_the_file_and_field() {
        let e = parse("[anchor]\nmesh = \"a.obj\"\ncolour = 3\n[source]\nmesh = \"b.obj\"\n").unwrap_err();
        assert!(e.contains("/demos/x.toml") && e.contains("colour"), "{e}");
        let e =
            parse("[anchor]\nmesh = \"a.obj\"\ntransform = [[1,0,0],[0,1,0],[0,0,1]]\n[source]\nmesh = \"b.obj\"\n")
                .unwrap_err();
        assert!(e.contains("anchor.transform") && e.contains("4 rows of 4"), "{e}");
        let e = parse("[anchor]\nmesh = \"builtin:teapot\"\n[source]\nmesh = \"b.obj\"\n").unwrap_err();
        assert!(e.contains("anchor.mesh") && e.contains("builtin:mug"), "{e}");
        let e = parse("[anchor]\nmesh = \"a.obj\"\n[source]\nmesh = \"b.obj\"\n[rina]\nrestarts = 0\n").unwrap_err();
        assert!(e.contains("rina.restarts"), "{e}");
        let e =
            parse("[anchor]\nmesh = \"a.obj\"\n[source]\nmesh = \"b.obj\"\n[rina]\nlr_rotaton = 0.1\n").unwrap_err();
        assert!(e.contains("lr_rotaton"), "{e}");
        let e = parse("[source]\nmesh = \"b.obj\"\n").unwrap_err();
        assert!(e.contains("anchor"), "{e}");
        let e = parse("[anchor]\nhand = \"MANO_RIGHT.pkl\"\npca_components = 50\n[source]\nmesh = \"b.obj\"\n")
            .unwrap_err();
        assert!(e.contains("anchor.pca_components"), "{e}");
        let e = parse("[anchor]\nhand = \"builtin\"\nmesh = \"a.obj\"\n[source]\nmesh = \"b.obj\"\n").unwrap_err();
        assert!(e.contains("not both"), "{e}");
        let e = parse(
            "[anchor]\nhand = \"builtin\"\ntransform = [[2,0,0,0],[0,2,0,0],[0,0,2,0],[0,0,0,1]]\n[source]\nmesh = \"b.obj\"\n",
        )
        .unwrap_err();
        assert!(e.contains("anchor.transform") && e.contains("rigid"), "{e}");
        let d =
            parse("[anchor]\nhand = \"builtin\"\n[anchor.pose]\nindex1_flx = 3\n[source]\nmesh = \"b.obj\"\n").unwrap();
        let Anchor::Hand(h) = &d.anchor else { panic!() };
        let e = h.articulation(&crate::hand::builtin::builtin_hand()).unwrap_err();
        assert!(e.contains("anchor.pose.index1_flx") && e.contains("index1_flex"), "{e}");
        let d = parse("[anchor]\nhand = \"builtin\"\n[anchor.pose]\nindex2_flex = 170\n[source]\nmesh = \"b.obj\"\n")
            .unwrap();
        let Anchor::Hand(h) = &d.anchor else { panic!() };
        let e = h.articulation(&crate::hand::builtin::builtin_hand()).unwrap_err();
        assert!(e.contains("outside its limits"), "{e}");
    }
}

#[cfg(test)]
mod builtin_pose {
    #[test]
    fn builtin_demo_pose_is_the_mug_on_the_peg() {
        let d = super::Demo::parse(super::BUILTIN_RIGID_DEMO, std::path::Path::new("builtin.toml")).unwrap();
        let expected = crate::builtin::mug_on_peg_pose(&crate::builtin::MUG);
        let rows: Vec<String> = (0..4)
            .map(|r| {
                format!("[{}]", (0..4).map(|c| format!("{:.12}", expected[(r, c)])).collect::<Vec<_>>().join(", "))
            })
            .collect();
        assert!((d.source.transform - expected).abs().max() < 1e-9, "expected transform = [{}]", rows.join(", "));
    }
}
