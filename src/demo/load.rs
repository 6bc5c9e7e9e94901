//! A demo's objects as meshes in the demo's world, and its hand as a model, a placement and an
//! articulation.

use super::{Anchor, HandAnchor, HandSource, MeshSource, Object};
use crate::geometry::pose::{rigid_parts, Placement};
use crate::geometry::Matrix4;
use crate::hand::file::{load_skinned_hand, HandError, HandWarning};
use crate::hand::HandModel;
use crate::mesh::load::{load_mesh, MeshError};
use crate::mesh::validate::MeshWarning;
use crate::mesh::Mesh;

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
            MeshSource::Memory { name, mesh } => {
                let loaded =
                    crate::mesh::load::load_given(std::path::Path::new(name), (**mesh).clone(), weld_tolerance)?;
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
    #[error(transparent)]
    Pose(#[from] PoseError),
}

/// A demo's joint angle that the hand model does not take.
#[derive(Debug, thiserror::Error)]
pub enum PoseError {
    /// `known` lists the model's joint angles.
    #[error("anchor.pose.{name}: no such joint angle; the hand has {}", .known.join(", "))]
    UnknownJoint { name: String, known: Vec<String> },
    /// The limits are in degrees, as the demo gives the angle.
    #[error("anchor.pose.{name} = {degrees} degrees is outside its limits [{lower:.0}, {upper:.0}]")]
    OutsideLimits { name: String, degrees: f64, lower: f64, upper: f64 },
}

impl HandAnchor {
    /// The hand model, with the loader's warnings.
    pub fn model(&self) -> Result<(HandModel, Vec<HandWarning>), HandError> {
        let (model, warnings) = match &self.hand {
            HandSource::Builtin => (crate::hand::builtin::builtin_hand(), Vec::new()),
            HandSource::Skinned(path) => load_skinned_hand(path).map(|l| (l.model, l.warnings))?,
            HandSource::Mano { path, betas, components, space } => {
                let m = crate::hand::mano::load_mano(path)
                    .map_err(|e| HandError { path: path.clone(), message: e.to_string() })?;
                let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                (crate::hand::mano::hand_model_in(&m, betas, *space, *components, name), Vec::new())
            }
        };
        let mut model = match self.side {
            Some(side) if side != model.side => model.mirrored(),
            _ => model,
        };
        if self.limits_include_pose {
            for (name, degrees) in &self.pose_degrees {
                if let Some(d) = model.dofs.iter_mut().find(|d| &d.name == name) {
                    let r = if d.angular { degrees.to_radians() } else { *degrees };
                    d.lower = d.lower.min(r);
                    d.upper = d.upper.max(r);
                }
            }
        }
        Ok((model, warnings))
    }

    /// The demo's articulation on `model`'s pose space (radians), checked against its limits.
    pub fn articulation(&self, model: &HandModel) -> Result<Vec<f64>, PoseError> {
        let mut theta = model.rest_articulation();
        for (name, degrees) in &self.pose_degrees {
            let k = model.dof_index(name).ok_or_else(|| PoseError::UnknownJoint {
                name: name.clone(),
                known: model.dofs.iter().map(|d| d.name.clone()).collect(),
            })?;
            let d = &model.dofs[k];
            let r = if d.angular { degrees.to_radians() } else { *degrees };
            if !(d.lower - 1e-9..=d.upper + 1e-9).contains(&r) {
                return Err(PoseError::OutsideLimits {
                    name: name.clone(),
                    degrees: *degrees,
                    lower: d.lower.to_degrees(),
                    upper: d.upper.to_degrees(),
                });
            }
            theta[k] = r.clamp(d.lower, d.upper);
        }
        Ok(theta)
    }

    /// The hand model's world placement (checked rigid when parsed).
    pub fn placement(&self) -> Placement {
        let (rotation, translation) = rigid_parts(&self.transform, 1e-6)
            .unwrap_or_else(|| (nalgebra::Rotation3::identity(), self.transform.fixed_view::<3, 1>(0, 3).into_owned()));
        Placement::new(rotation.into_inner(), translation)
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
                let articulation = h.articulation(&model)?;
                let placement = h.placement();
                let mesh = crate::hand::kinematics::posed_mesh(&model, &placement, &articulation);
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
