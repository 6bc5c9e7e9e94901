//! A posed hand in the hand's own terms, so that another implementation of the same model
//! reproduces its mesh: joint angles for our hands; for MANO, the PCA coefficients and the 45
//! axis-angle numbers they stand for, the global orientation and translation as the common MANO
//! layers (manopth, smplx) apply them, and the shape.

use super::{HandModel, PoseSpace, Side};
use crate::geometry::transform::rows;
use crate::geometry::{Matrix4, Vector3};
use std::collections::BTreeMap;

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "pose_space", rename_all = "snake_case")]
pub enum HandParameters {
    /// Our hands (built-in, skinned-hand/1, UmeTrack): the joint angles, degrees, by name; the model's world
    /// placement (row-major 4x4) maps its rest-pose coordinates to the world.
    JointAngles { side: Side, joint_angles_degrees: BTreeMap<String, f64>, hand_transform: [[f64; 4]; 4] },
    /// A MANO hand. `hand_pose` (45 axis-angle numbers, the 15 finger joints in MANO's order) is
    /// `hands_mean + pca . hands_components[..K]`: give it with `flat_hand_mean=True` and no PCA,
    /// or give `pca` with `use_pca=True`, `num_pca_comps=K`, `flat_hand_mean=False`. With
    /// `global_orient` (axis-angle) and `transl`, a MANO layer puts the hand where dina did:
    /// v = R(global_orient) (v_local - J_0) + J_0 + transl, J_0 the shaped wrist joint. The
    /// mesh dina writes has one more vertex (the wrist closed, as ContactOpt does); the first 778
    /// are MANO's. `mirrored`: a left hand made by mirroring a right model (x -> -x), which no
    /// MANO layer reproduces from these numbers alone.
    Mano {
        side: Side,
        mirrored: bool,
        pca: Vec<f64>,
        hand_pose: Vec<f64>,
        global_orient: [f64; 3],
        transl: [f64; 3],
        betas: Vec<f64>,
        hand_transform: [[f64; 4]; 4],
    },
}

/// The parameters of `model` at `articulation`, placed in the world by `world` (the model's
/// rest-pose coordinates to the world: the demo's placement composed with the analogy's rigid
/// map); `betas` the MANO shape the model was built with.
pub fn hand_parameters(model: &HandModel, betas: &[f64], world: &Matrix4<f64>, articulation: &[f64]) -> HandParameters {
    match &model.pose_space {
        PoseSpace::JointAngles | PoseSpace::ModelAxes => HandParameters::JointAngles {
            side: model.side,
            joint_angles_degrees: model
                .dofs
                .iter()
                .zip(articulation)
                .map(|(d, a)| (d.name.clone(), if d.angular { a.to_degrees() } else { *a }))
                .collect(),
            hand_transform: rows::of(world),
        },
        PoseSpace::Mano(rig) => {
            let hand_pose = rig.axis_angles(articulation);
            let r = world.fixed_view::<3, 3>(0, 0).into_owned();
            let t = Vector3::new(world[(0, 3)], world[(1, 3)], world[(2, 3)]);
            let j0 = Vector3::from(rig.joints[0]);
            let rotation = nalgebra::Rotation3::from_matrix_unchecked(r);
            let orient = rotation.scaled_axis();
            // R (v - J0) + J0 + transl = R v + t.
            let transl = t + r * j0 - j0;
            HandParameters::Mano {
                side: model.side,
                mirrored: rig.mirrored,
                pca: articulation.to_vec(),
                hand_pose,
                global_orient: [orient.x, orient.y, orient.z],
                transl: [transl.x, transl.y, transl.z],
                betas: betas.to_vec(),
                hand_transform: rows::of(world),
            }
        }
    }
}
