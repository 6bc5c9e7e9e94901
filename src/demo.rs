//! Demo files (TOML): one demo interaction, anchor and source with their world transforms, and
//! the method's settings. Parsing and checking only; every error names the file and the field.
//!
//! ```toml
//! [anchor]
//! mesh = "builtin:rack"        # a built-in object, or a mesh path relative to this file
//! transform = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]   # row-major, optional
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
//! ```

use crate::geometry::transform::validate_affine;
use crate::geometry::Matrix4;
use crate::mesh::load::{load_mesh, MeshError};
use crate::mesh::validate::MeshWarning;
use crate::mesh::Mesh;
use crate::objective::Weights;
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

#[derive(Clone, Debug, PartialEq, Deserialize)]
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
    pub anchor: Object,
    pub source: Object,
    pub interface: InterfaceConfig,
    pub objective: ObjectiveConfig,
    pub rina: RinaSettings,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    mesh: String,
    transform: Option<Vec<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDemo {
    anchor: RawObject,
    source: RawObject,
    #[serde(default)]
    interface: InterfaceConfig,
    #[serde(default)]
    objective: ObjectiveConfig,
    #[serde(default)]
    rina: RinaSettings,
}

/// The built-in default demo: the built-in mug hanging by its handle on the built-in rack.
pub const BUILTIN_DEMO: &str = include_str!("../tests/demos/builtin_mug_on_rack.toml");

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
        let demo = Demo {
            path: path.into(),
            anchor: object("anchor", raw.anchor)?,
            source: object("source", raw.source)?,
            interface: raw.interface,
            objective: raw.objective,
            rina: raw.rina,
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
        let w = &self.objective.weights;
        non_negative("objective.itf", w.itf)?;
        non_negative("objective.pen", w.pen)?;
        non_negative("objective.lambda", w.lambda)?;
        Ok(())
    }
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
        let d = Demo::parse(BUILTIN_DEMO, Path::new("builtin.toml")).unwrap();
        assert_eq!(d.anchor.mesh, MeshSource::Builtin("rack".into()));
        assert_eq!(d.rina.restarts, 10);
    }

    #[test]
    fn relative_paths_and_defaults() {
        let d = parse("[anchor]\nmesh = \"a.obj\"\n[source]\nmesh = \"builtin:mug\"\n").unwrap();
        assert_eq!(d.anchor.mesh, MeshSource::File(PathBuf::from("/demos/a.obj")));
        assert_eq!(d.anchor.transform, Matrix4::identity());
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
    }
}

#[cfg(test)]
mod builtin_pose {
    #[test]
    fn builtin_demo_pose_is_the_mug_on_the_peg() {
        let d = super::Demo::parse(super::BUILTIN_DEMO, std::path::Path::new("builtin.toml")).unwrap();
        let expected = crate::builtin::mug_on_peg_pose(&crate::builtin::MUG);
        let rows: Vec<String> = (0..4)
            .map(|r| {
                format!("[{}]", (0..4).map(|c| format!("{:.12}", expected[(r, c)])).collect::<Vec<_>>().join(", "))
            })
            .collect();
        assert!((d.source.transform - expected).abs().max() < 1e-9, "expected transform = [{}]", rows.join(", "));
    }
}
