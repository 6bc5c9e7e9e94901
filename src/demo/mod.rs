//! Demos: one demo interaction, anchor and source with their world transforms, and the method's
//! settings. The types are here; [`parse`] reads and checks demo files (TOML; every error names
//! the file and the field), [`load`] turns a demo's objects into meshes and hand models,
//! [`write`] writes demo files, [`bundle`] packs a run's inputs with their files.
//!
//! ```toml
//! [anchor]
//! mesh = "builtin:rack"        # a built-in object, or a mesh path relative to this file
//! transform = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]   # row-major, optional
//!
//! # or, for a hand (the deformable anchor of DINA):
//! # hand = "builtin"           # or a hand .json (skinned-hand/1, UmeTrack) relative to this file
//! # side = "left"              # optional: mirror the model into a left (or right) hand
//! # transform = ...            # the hand model's world placement (rigid)
//! # joint_limits = "model"     # or "include_pose": limits widened to take in the pose (captured hands)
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
//! iterations = 400
//! ```

mod as_run;
pub mod bundle;
pub mod keypoints;
pub mod limits;
pub mod load;
pub mod mano_pose;
pub mod overrides;
pub mod parse;
pub mod preset;
pub mod write;

pub use as_run::{AsRun, AsRunError};
pub use load::{AnchorError, DemoHand, LoadedAnchor, PoseError};
pub use write::hand_demo_toml;

use crate::geometry::Matrix4;
use crate::settings::{DinaSettings, ObjectiveConfig, RinaSettings};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error("{}: cannot read the demo file ({source}); check the path", .path.display())]
    Unreadable { path: PathBuf, source: std::io::Error },
    #[error("{}: {problem}", .path.display())]
    Invalid { path: PathBuf, problem: parse::DemoProblem },
}

/// A `builtin:NAME` that names no built-in object.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("no built-in object 'builtin:{}'; the built-ins are {}", .0, crate::builtin::NAMES.map(|n| format!("builtin:{n}")).join(", "))]
pub struct UnknownBuiltin(pub String);

/// Where a mesh comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshSource {
    Builtin(String),
    File(PathBuf),
    /// A mesh handed over in memory (the Python package's arrays), as given: loading welds and
    /// checks it as it would a file. `name` names it in messages. Not written to demo files; a
    /// recording's replay plan stores it as a PLY file.
    #[serde(skip)]
    Memory {
        name: String,
        mesh: std::sync::Arc<crate::mesh::Mesh>,
    },
}

impl MeshSource {
    /// `builtin:NAME`, or a path taken relative to `base`.
    pub fn parse(text: &str, base: &Path) -> Result<Self, UnknownBuiltin> {
        match text.strip_prefix("builtin:") {
            Some(b) if crate::builtin::NAMES.contains(&b) => Ok(MeshSource::Builtin(b.into())),
            Some(b) => Err(UnknownBuiltin(b.into())),
            None => Ok(MeshSource::File(base.join(text))),
        }
    }

    /// How it is written in demo files and outputs.
    pub fn name(&self) -> String {
        match self {
            MeshSource::Builtin(n) => format!("builtin:{n}"),
            MeshSource::File(p) => p.display().to_string(),
            MeshSource::Memory { name, .. } => name.clone(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Object {
    pub mesh: MeshSource,
    #[serde(with = "crate::geometry::transform::rows")]
    pub transform: Matrix4<f64>,
}

/// Where a hand model comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HandSource {
    Builtin,
    /// A `skinned-hand/1` JSON file.
    Skinned(PathBuf),
    /// A MANO model file (`MANO_RIGHT.pkl`), with its shape, the pose space DINA optimises in
    /// and the PCA space's size.
    Mano {
        path: PathBuf,
        betas: Vec<f64>,
        components: usize,
        #[serde(default)]
        space: crate::hand::mano::ManoPoseSpace,
    },
}

/// A hand anchor: the model, its world placement (rigid) and the demo's joint angles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandAnchor {
    pub hand: HandSource,
    /// The side wanted; a model of the other side is mirrored (left hands from right ones).
    pub side: Option<crate::hand::Side>,
    #[serde(with = "crate::geometry::transform::rows")]
    pub transform: Matrix4<f64>,
    /// (dof name, degrees), as written.
    pub pose_degrees: Vec<(String, f64)>,
    /// `[anchor] joint_limits = "include_pose"`: each joint's limits widened to take in the
    /// demo's own angle (a captured hand can pass its model's limits; its pose is kept as
    /// captured, and DINA may stay as far out as the capture went).
    #[serde(default)]
    pub limits_include_pose: bool,
}

/// The demo's anchor: a rigid object, or a hand.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Anchor {
    Rigid(Object),
    Hand(HandAnchor),
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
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

/// How the results are scored against the demo (`[score]`). The IBS differences compare the
/// demo's IBS with each result's, both built from `samples` samples per object: the demo's
/// first `samples` interface samples, a result's anchor samples riding on it, and as many drawn
/// on the target. The paper does not say how densely its scores' IBS is sampled;
/// `docs/benchmark.md` ("How densely the scores sample") measures what the density moves.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreConfig {
    /// Samples per object of the scores' IBS ([`DEFAULT_SCORE_SAMPLES`]); 0 or above the
    /// demo's `interface.samples`: that, so that the scores reuse the demo's own IBS.
    pub samples: usize,
    /// The scores' own draws (the target's samples, Zhao et al.'s points): 0 draws them from the
    /// demo's `interface.seed`, K > 0 afresh, a K-th time, for the same result. Scoring one
    /// result with several redraws shows the scores' noise.
    pub redraw: u64,
}

/// Samples per object of the scores' IBS by default: half the interface's 5000. The IBS
/// differences it gives sit within their own noise of those at 5000 on the realistic set, and a
/// result's IBS costs half as much (`docs/benchmark.md`, "How densely the scores sample").
pub const DEFAULT_SCORE_SAMPLES: usize = 2500;

impl Default for ScoreConfig {
    fn default() -> Self {
        Self { samples: DEFAULT_SCORE_SAMPLES, redraw: 0 }
    }
}

impl ScoreConfig {
    /// Samples per object of the scores' IBS for a demo of `interface` samples per object.
    pub fn samples_of(&self, interface: usize) -> usize {
        match self.samples {
            0 => interface,
            n => n.min(interface),
        }
    }

    /// The seed of the scores' draws for a demo drawn from `seed`.
    pub fn seed(&self, seed: u64) -> u64 {
        match self.redraw {
            0 => seed,
            k => seed ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(17),
        }
    }
}

/// A demo: the interaction to reproduce and the method's settings. A serde type, so a run's
/// replay plan ([`bundle`]) stores it as it is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Demo {
    /// The file it was read from (names it in errors; relative mesh paths were resolved
    /// against it).
    pub path: PathBuf,
    pub anchor: Anchor,
    pub source: Object,
    pub interface: InterfaceConfig,
    pub objective: ObjectiveConfig,
    pub rina: RinaSettings,
    pub dina: DinaSettings,
    #[serde(default)]
    pub score: ScoreConfig,
    /// The preset its method settings follow (`[method] preset`, or `dina run --preset`).
    #[serde(default)]
    pub preset: preset::Preset,
}

/// The built-in default demo: the built-in hand grasping the built-in can (made by `dina grasp`).
pub const BUILTIN_DEMO: &str = include_str!("../../tests/demos/builtin_hand_on_can.toml");

/// The built-in rigid demo: the built-in mug hanging by its handle on the built-in rack.
pub const BUILTIN_RIGID_DEMO: &str = include_str!("../../tests/demos/builtin_mug_on_rack.toml");

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Demo, DemoError> {
        Demo::parse(text, Path::new("/demos/x.toml"))
    }

    /// The message `text` is refused with.
    fn refused(text: &str) -> String {
        parse(text).unwrap_err().to_string()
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
        let e = refused("[anchor]\nmesh = \"a.obj\"\ncolour = 3\n[source]\nmesh = \"b.obj\"\n");
        assert!(e.contains("/demos/x.toml") && e.contains("colour"), "{e}");
        let e =
            refused("[anchor]\nmesh = \"a.obj\"\ntransform = [[1,0,0],[0,1,0],[0,0,1]]\n[source]\nmesh = \"b.obj\"\n");
        assert!(e.contains("anchor.transform") && e.contains("4 rows of 4"), "{e}");
        let e = refused("[anchor]\nmesh = \"builtin:teapot\"\n[source]\nmesh = \"b.obj\"\n");
        assert!(e.contains("anchor.mesh") && e.contains("builtin:mug"), "{e}");
        let e = refused("[anchor]\nmesh = \"a.obj\"\n[source]\nmesh = \"b.obj\"\n[rina]\nrestarts = 0\n");
        assert!(e.contains("rina.restarts"), "{e}");
        let e = refused("[anchor]\nmesh = \"a.obj\"\n[source]\nmesh = \"b.obj\"\n[rina]\nlr_rotaton = 0.1\n");
        assert!(e.contains("lr_rotaton"), "{e}");
        let e = refused("[source]\nmesh = \"b.obj\"\n");
        assert!(e.contains("anchor"), "{e}");
        let e = refused("[anchor]\nhand = \"MANO_RIGHT.pkl\"\npca_components = 50\n[source]\nmesh = \"b.obj\"\n");
        assert!(e.contains("anchor.pca_components"), "{e}");
        let e = refused("[anchor]\nhand = \"builtin\"\nmesh = \"a.obj\"\n[source]\nmesh = \"b.obj\"\n");
        assert!(e.contains("not both"), "{e}");
        let both = parse("[anchor]\nhand = \"builtin\"\nmesh = \"a.obj\"\n[source]\nmesh = \"b.obj\"\n");
        assert!(matches!(both, Err(DemoError::Invalid { problem: parse::DemoProblem::MeshAndHand, .. })));
        let e = refused(
            "[anchor]\nhand = \"builtin\"\ntransform = [[2,0,0,0],[0,2,0,0],[0,0,2,0],[0,0,0,1]]\n[source]\nmesh = \"b.obj\"\n",
        );
        assert!(e.contains("anchor.transform") && e.contains("rigid"), "{e}");
        let d =
            parse("[anchor]\nhand = \"builtin\"\n[anchor.pose]\nindex1_flx = 3\n[source]\nmesh = \"b.obj\"\n").unwrap();
        let Anchor::Hand(h) = &d.anchor else { panic!() };
        let e = h.articulation(&crate::hand::builtin::builtin_hand()).unwrap_err().to_string();
        assert!(e.contains("anchor.pose.index1_flx") && e.contains("index1_flex"), "{e}");
        let d = parse("[anchor]\nhand = \"builtin\"\n[anchor.pose]\nindex2_flex = 170\n[source]\nmesh = \"b.obj\"\n")
            .unwrap();
        let Anchor::Hand(h) = &d.anchor else { panic!() };
        let e = h.articulation(&crate::hand::builtin::builtin_hand()).unwrap_err().to_string();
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
