//! The pose space of a hand: which joint turns about which axis, and how far (limited joint
//! angles, one of the pose spaces of non-MANO hands).
//!
//! Axes come from the skeleton alone, so every hand with MANO's joints gets the same anatomy:
//! - the palm normal n points out of the palm: n = s (u x f) with u from the pinky's root to the
//!   index's, f from the wrist to the middle finger's root, s = +1 for a right hand, -1 for a left;
//! - a finger bone with long axis b flexes about b x n (positive flexion moves it towards the
//!   palm) and, at the finger's root, abducts about the normal of the plane of b and u (positive
//!   towards the thumb);
//! - the thumb flexes towards the roots of the index and middle fingers; its root (the
//!   carpometacarpal joint) also abducts out of that plane and turns a little about its own axis.
//!
//! Limits (degrees from the rest pose), after the hand-anatomy literature's active ranges, kept a
//! little tighter at the extremes; no finger joint can twist:
//!
//! | joint | flexion | abduction | twist |
//! |---|---|---|---|
//! | finger roots (MCP) | -20 to 90 | index -15 to 25, middle/ring -15 to 15, pinky -30 to 15 | none |
//! | middle finger joints (PIP) | -5 to 110 | none | none |
//! | finger tips (DIP) | -5 to 90 | none | none |
//! | thumb root (CMC) | -20 to 50 | -30 to 30 | -15 to 15 |
//! | thumb MCP | -15 to 60 | none | none |
//! | thumb IP | -15 to 90 | none | none |

use super::{Dof, Side, JOINT_NAMES};
use crate::geometry::{Point3, Vector3};

/// The palm normal (out of the palm) and the across-palm direction u (pinky to index).
pub fn palm_frame(joints: &[Point3<f64>; 16], side: Side) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let u = (joints[1] - joints[7]).try_normalize(1e-9)?;
    let f = (joints[4] - joints[0]).try_normalize(1e-9)?;
    let s = if side == Side::Right { 1.0 } else { -1.0 };
    Some((s * u.cross(&f).try_normalize(1e-9)?, u))
}

/// The component of `v` perpendicular to unit `b`, normalised.
fn perpendicular(v: &Vector3<f64>, b: &Vector3<f64>) -> Option<Vector3<f64>> {
    (v - b * v.dot(b)).try_normalize(1e-9)
}

fn dof(joint: usize, kind: &str, axis: Vector3<f64>, lower_deg: f64, upper_deg: f64) -> Dof {
    Dof {
        name: format!("{}_{kind}", JOINT_NAMES[joint]),
        joint,
        axis,
        lower: lower_deg.to_radians(),
        upper: upper_deg.to_radians(),
        angular: true,
        pivot: None,
    }
}

/// Why a skeleton has no pose space: its joint axes cannot be built from its bones.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SkeletonError {
    #[error("the wrist and the finger roots do not span a palm")]
    NoPalm,
    /// The joint's name.
    #[error("bone '{0}' has no length")]
    NoLength(&'static str),
    #[error("a bone is parallel to the palm normal")]
    AlongNormal,
    #[error("a finger lies along the palm's width")]
    AlongWidth,
}

/// The pose space of a skeleton. Errors when a bone has no length or the palm is degenerate.
pub fn dofs(joints: &[Point3<f64>; 16], tails: &[Point3<f64>; 16], side: Side) -> Result<Vec<Dof>, SkeletonError> {
    let (n, u) = palm_frame(joints, side).ok_or(SkeletonError::NoPalm)?;
    let bone = |j: usize| (tails[j] - joints[j]).try_normalize(1e-9).ok_or(SkeletonError::NoLength(JOINT_NAMES[j]));
    let flex_axis = |b: &Vector3<f64>, towards: &Vector3<f64>| {
        perpendicular(towards, b).map(|t| b.cross(&t)).ok_or(SkeletonError::AlongNormal)
    };
    let mut out = Vec::new();
    // Fingers in MANO order (index, middle, pinky, ring): root joint and abduction limits.
    for (root, abduction) in [(1, (-15.0, 25.0)), (4, (-15.0, 15.0)), (7, (-30.0, 15.0)), (10, (-15.0, 15.0))] {
        let b = bone(root)?;
        out.push(dof(root, "flex", flex_axis(&b, &n)?, -20.0, 90.0));
        let towards_thumb = perpendicular(&u, &b).ok_or(SkeletonError::AlongWidth)?;
        out.push(dof(root, "abduct", b.cross(&towards_thumb), abduction.0, abduction.1));
        out.push(dof(root + 1, "flex", flex_axis(&bone(root + 1)?, &n)?, -5.0, 110.0));
        out.push(dof(root + 2, "flex", flex_axis(&bone(root + 2)?, &n)?, -5.0, 90.0));
    }
    // The thumb curls towards the roots of the index and middle fingers.
    let target = Point3::from((joints[1].coords + joints[4].coords) * 0.5);
    let b1 = bone(13)?;
    let towards = target - joints[13];
    let flex1 = flex_axis(&b1, &towards)?;
    out.push(dof(13, "flex", flex1, -20.0, 50.0));
    out.push(dof(13, "abduct", flex1.cross(&b1), -30.0, 30.0));
    out.push(dof(13, "twist", b1, -15.0, 15.0));
    out.push(dof(14, "flex", flex_axis(&bone(14)?, &(target - joints[14]))?, -15.0, 60.0));
    out.push(dof(15, "flex", flex_axis(&bone(15)?, &(target - joints[15]))?, -15.0, 90.0));
    Ok(out)
}

/// The translation that centres the bones in their skin: the t minimising the mean squared
/// distance of each vertex to the (shifted) bone that dominates its weights, over the finger and
/// thumb bones (the wrist's region is not a tube). Found by fixed-point iteration: t moves by
/// the mean residual until it settles. A skeleton authored with the mesh gives t of a few
/// tenths of a millimetre; a skeleton exported in another frame shows up as a large t.
pub fn registration_offset(
    vertices: &[Point3<f64>],
    dominant: &[usize],
    joints: &[Point3<f64>; 16],
    tails: &[Point3<f64>; 16],
) -> Vector3<f64> {
    let mut t = Vector3::zeros();
    for _ in 0..50 {
        let (mut sum, mut count) = (Vector3::zeros(), 0.0);
        for (p, &j) in vertices.iter().zip(dominant) {
            if j == 0 {
                continue;
            }
            let (a, b) = (joints[j] + t, tails[j] + t);
            let ab = b - a;
            let s = ((p - a).dot(&ab) / ab.norm_squared().max(1e-18)).clamp(0.0, 1.0);
            sum += p - (a + ab * s);
            count += 1.0;
        }
        if count == 0.0 {
            break;
        }
        let step = sum / count;
        t += step;
        if step.norm() < 1e-7 {
            break;
        }
    }
    t
}
