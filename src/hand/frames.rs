//! The posed frames of a hand's joints: what forward kinematics computes and skinning and the
//! gradients read.

use crate::geometry::{Point3, Vector3};
use nalgebra::Matrix3;

/// The posed frames of all joints, and the posed axes of all dofs.
#[derive(Clone, Debug)]
pub struct Frames {
    pub rotation: [Matrix3<f64>; 16],
    pub translation: [Vector3<f64>; 16],
    /// Posed pivot of each joint, G_parent(o_j).
    pub pivot: [Point3<f64>; 16],
    /// Posed axis of each dof.
    pub axis: Vec<Vector3<f64>>,
    /// Posed point each dof turns about: its joint's pivot, or the dof's own
    /// ([`crate::hand::Dof::pivot`]) carried by the rotations before it.
    pub dof_pivot: Vec<Point3<f64>>,
    /// A MANO hand's per-joint rotations and its posed template (blend shapes applied).
    pub mano: Option<ManoFrames>,
}

/// MANO's part of [`Frames`].
#[derive(Clone, Debug)]
pub struct ManoFrames {
    /// Axis-angle and rotation of each joint relative to its parent.
    pub aa: [Vector3<f64>; 16],
    pub local: [Matrix3<f64>; 16],
    /// v_shaped + posedirs . pose feature, in MANO's own frame.
    pub base: Vec<Point3<f64>>,
}

impl Frames {
    /// G_j(x).
    pub fn apply(&self, j: usize, x: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rotation[j] * x.coords + self.translation[j])
    }
}
