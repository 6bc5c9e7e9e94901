//! What a captured hand touches: per frame, hand and object, the hand's nearest distance to the
//! object and how many of its vertices are in contact (within 2 mm of the surface or inside, as
//! the paper's contact metric counts them), so a user sees which frames hold a grasp.

use super::hot3d::{side_index, Sequence, UmetrackPose};
use crate::distance::SurfaceDistance;
use crate::geometry::{Matrix4, Point3};
use crate::hand::{kinematics, HandModel, Side};
use crate::metrics::CONTACT_THRESHOLD;
use std::collections::BTreeMap;

/// One hand against one object in one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Touch {
    pub frame: usize,
    pub side: Side,
    pub uid: String,
    /// The nearest hand vertex's distance to the surface (0 when one is inside), metres.
    pub nearest: f64,
    /// Hand vertices within 2 mm of the surface or inside it.
    pub within: usize,
    /// The deepest vertex inside, metres.
    pub deepest: f64,
}

/// The UmeTrack hand (`left`, the model as its file defines it) posed as a frame gives it, in
/// the world: a right hand is the model mirrored.
pub fn posed_hand(left: &HandModel, right: &HandModel, side: Side, pose: &UmetrackPose) -> Vec<Point3<f64>> {
    let model = if side == Side::Left { left } else { right };
    let angles = &pose.joint_angles[..model.dofs.len().min(pose.joint_angles.len())];
    let local = kinematics::skin(model, &kinematics::frames(model, angles));
    local.iter().map(|p| Point3::from((pose.wrist * p.to_homogeneous()).xyz())).collect()
}

/// `vertices` (world) against `object` (its own frame, at `pose` in the world).
pub fn touch(vertices: &[Point3<f64>], object: &SurfaceDistance, pose: &Matrix4<f64>) -> (f64, usize, f64) {
    let inverse = pose.try_inverse().unwrap_or_else(Matrix4::identity);
    let (mut nearest, mut within, mut deepest) = (f64::INFINITY, 0, 0.0f64);
    for v in vertices {
        let p = Point3::from((inverse * v.to_homogeneous()).xyz());
        // A vertex surely further than the nearest so far (and than the threshold) changes nothing.
        if object.outside_lower_bound(&p) > nearest.max(CONTACT_THRESHOLD) {
            continue;
        }
        let c = object.closest(&p);
        let inside = object.signed(&p, c).inside;
        if inside {
            deepest = deepest.max(c.distance);
        }
        nearest = nearest.min(if inside { 0.0 } else { c.distance });
        if inside || c.distance <= CONTACT_THRESHOLD {
            within += 1;
        }
    }
    (nearest, within, deepest)
}

/// Every (frame, hand, object with a mesh) of the sequence where both poses are available.
pub fn touches(
    sequence: &Sequence,
    surfaces: &BTreeMap<String, SurfaceDistance>,
    left: &HandModel,
    right: &HandModel,
) -> Vec<Touch> {
    use rayon::prelude::*;
    let jobs: Vec<(usize, Side)> = (0..sequence.frames.len())
        .flat_map(|f| [Side::Left, Side::Right].map(|s| (f, s)))
        .filter(|&(f, s)| {
            let frame = &sequence.frames[f];
            frame.hands[side_index(s)].is_some() && frame.hand_pose_available && frame.object_pose_available
        })
        .collect();
    jobs.par_iter()
        .flat_map_iter(|&(f, side)| {
            let frame = &sequence.frames[f];
            let pose = frame.hands[side_index(side)].as_ref().expect("filtered");
            let vertices = posed_hand(left, right, side, pose);
            surfaces
                .iter()
                .filter_map(|(uid, surface)| {
                    let at = frame.objects.get(uid)?;
                    let (nearest, within, deepest) = touch(&vertices, surface, at);
                    Some(Touch { frame: f, side, uid: uid.clone(), nearest, within, deepest })
                })
                .collect::<Vec<_>>()
        })
        .collect()
}
