//! The 21 hand keypoints that capture datasets publish (ContactPose, DexYCB, HO-3D, OakInk,
//! FreiHAND): the wrist, three joints per digit and the five fingertips.
//!
//! Two orders are in use:
//! - `mano`: the common MANO layers' (manopth, and HO-3D's annotations): MANO's 16 joints in
//!   MANO's order (wrist, index 1-3, middle 1-3, pinky 1-3, ring 1-3, thumb 1-3), then the tips of
//!   the thumb, index, middle, ring and pinky (manopth takes them at MANO vertices 745, 317, 444,
//!   556 and 673);
//! - `openpose`: the wrist, then the thumb, index, middle, ring and pinky, each from its root joint
//!   to its tip (FreiHAND, OpenPose, MediaPipe, DexYCB, OakInk).
//!
//! A joint's keypoint is its posed pivot; a tip is the model's own fingertip landmark where it
//! has one (UmeTrack), else a skin vertex: MANO's own for a MANO hand, for our hands the vertex
//! furthest out along the digit's last bone at rest.

use super::{kinematics, HandModel};
use crate::geometry::{Point3, Vector3};

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum KeypointOrder {
    Mano,
    Openpose,
}

impl KeypointOrder {
    pub const ALL: [KeypointOrder; 2] = [KeypointOrder::Mano, KeypointOrder::Openpose];

    pub fn name(self) -> &'static str {
        match self {
            KeypointOrder::Mano => "mano",
            KeypointOrder::Openpose => "openpose",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.name() == text)
    }

    /// For each keypoint of this order, its index in the `mano` order.
    pub fn to_mano(self) -> [usize; 21] {
        match self {
            KeypointOrder::Mano => std::array::from_fn(|i| i),
            KeypointOrder::Openpose => [0, 13, 14, 15, 16, 1, 2, 3, 17, 4, 5, 6, 18, 10, 11, 12, 19, 7, 8, 9, 20],
        }
    }

    /// The keypoint names in this order.
    pub fn names(self) -> [String; 21] {
        let mano = mano_names();
        self.to_mano().map(|i| mano[i].clone())
    }
}

/// The `mano` order's names: MANO's joints, then the tips.
fn mano_names() -> [String; 21] {
    std::array::from_fn(|i| match i {
        0..=15 => super::JOINT_NAMES[i].to_string(),
        _ => format!("{}_tip", ["thumb", "index", "middle", "ring", "pinky"][i - 16]),
    })
}

/// manopth's fingertip vertices of MANO (thumb, index, middle, ring, pinky).
pub const MANO_TIP_VERTICES: [usize; 5] = [745, 317, 444, 556, 673];

/// The last joint of each digit, in tip order (thumb, index, middle, ring, pinky).
pub const TIP_JOINTS: [usize; 5] = [15, 3, 6, 12, 9];

/// The skin vertices a hand's tips are read at (thumb, index, middle, ring, pinky).
pub fn tip_vertices(model: &HandModel) -> [usize; 5] {
    if model.mano_rig().is_some() && model.rest.vertices.len() >= 778 {
        return MANO_TIP_VERTICES;
    }
    TIP_JOINTS.map(|j| {
        let axis = (model.tails[j] - model.joints[j]).try_normalize(1e-12).unwrap_or_else(Vector3::zeros);
        (0..model.rest.vertices.len())
            .filter(|&v| model.skin.dominant(v) == j)
            .max_by(|&a, &b| {
                let along = |v: usize| (model.rest.vertices[v] - model.joints[j]).dot(&axis);
                along(a).total_cmp(&along(b))
            })
            .unwrap_or(0)
    })
}

/// The 21 keypoints of `model` at `articulation`, in the `mano` order, model coordinates.
pub fn keypoints(model: &HandModel, articulation: &[f64], tips: &[usize; 5]) -> [Point3<f64>; 21] {
    let frames = kinematics::frames(model, articulation);
    let flip = model.mano_rig().is_some_and(|r| r.mirrored);
    std::array::from_fn(|i| {
        if i < 16 {
            let p = frames.pivot[i];
            if flip {
                Point3::new(-p.x, p.y, p.z)
            } else {
                p
            }
        } else if let Some(landmarks) = &model.tip_landmarks {
            frames.apply(TIP_JOINTS[i - 16], &landmarks[i - 16])
        } else {
            kinematics::skin_vertex(model, &frames, tips[i - 16])
        }
    })
}

/// Keypoints given in the `mano` order, rearranged into `order`.
pub fn in_order(mano: &[Point3<f64>; 21], order: KeypointOrder) -> [Point3<f64>; 21] {
    order.to_mano().map(|i| mano[i])
}

/// Keypoints given in `order`, rearranged into the `mano` order.
pub fn to_mano_order(points: &[Point3<f64>; 21], order: KeypointOrder) -> [Point3<f64>; 21] {
    let map = order.to_mano();
    let mut out = [Point3::origin(); 21];
    for (k, &i) in map.iter().enumerate() {
        out[i] = points[k];
    }
    out
}

/// Each keypoint's parent in the `mano` order (the wrist has none; a tip's parent is its
/// digit's last joint).
pub fn parent(i: usize) -> Option<usize> {
    match i {
        0..=15 => super::PARENTS[i],
        _ => Some(TIP_JOINTS[i - 16]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_are_permutations_and_round_trip() {
        for order in KeypointOrder::ALL {
            let mut seen = order.to_mano();
            seen.sort();
            assert_eq!(seen, std::array::from_fn(|i| i), "{order:?}");
            let pts: [Point3<f64>; 21] = std::array::from_fn(|i| Point3::new(i as f64, 0.0, 0.0));
            assert_eq!(to_mano_order(&in_order(&pts, order), order), pts);
        }
        // OpenPose: wrist, thumb root to tip, then the index from its root.
        let names = KeypointOrder::Openpose.names();
        assert_eq!(&names[..6], ["wrist", "thumb1", "thumb2", "thumb3", "thumb_tip", "index1"]);
        assert_eq!(names[20], "pinky_tip");
        assert_eq!(KeypointOrder::Mano.names()[16], "thumb_tip");
    }

    #[test]
    fn tips_are_at_the_fingertips() {
        let hand = crate::hand::builtin::builtin_hand();
        let tips = tip_vertices(&hand);
        let k = keypoints(&hand, &hand.rest_articulation(), &tips);
        for (t, &j) in TIP_JOINTS.iter().enumerate() {
            // Beyond the last joint, along its bone.
            let axis = hand.tails[j] - hand.joints[j];
            assert!((k[16 + t] - hand.joints[j]).dot(&axis) > 0.9 * axis.norm_squared(), "tip {t}");
        }
    }
}
