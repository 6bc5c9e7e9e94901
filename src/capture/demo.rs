//! One captured frame as a demo: which frame, hand and object (by default the grasp the
//! capture holds most firmly), and the demo file that anchors the captured hand, posed as
//! captured, on the object at its captured pose.

use super::contact::Touch;
use super::hot3d::{ManoPose, UmetrackPose};
use crate::geometry::Matrix4;
use crate::hand::Side;

/// The frame, hand and object a demo is made of.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    pub frame: usize,
    pub side: Side,
    pub uid: String,
}

/// The touch with the most hand vertices in contact among those that match what the user fixed
/// (ties: the nearer, then the earlier frame, the left hand, the smaller uid). `None` when
/// nothing matches, or when nothing touches and the user left something to choose.
pub fn choose(touches: &[Touch], frame: Option<usize>, side: Option<Side>, uid: Option<&str>) -> Option<Choice> {
    let all_fixed = frame.is_some() && side.is_some() && uid.is_some();
    let best = touches
        .iter()
        .filter(|t| frame.is_none_or(|f| t.frame == f))
        .filter(|t| side.is_none_or(|s| t.side == s))
        .filter(|t| uid.is_none_or(|u| t.uid == u))
        .min_by(|a, b| {
            b.within
                .cmp(&a.within)
                .then(a.nearest.total_cmp(&b.nearest))
                .then(a.frame.cmp(&b.frame))
                .then((a.side == Side::Right).cmp(&(b.side == Side::Right)))
                .then(a.uid.cmp(&b.uid))
        })?;
    (all_fixed || best.within > 0).then(|| Choice { frame: best.frame, side: best.side, uid: best.uid.clone() })
}

/// How the demo's hand is given.
pub enum CapturedHand<'a> {
    /// The UmeTrack profile (as written in the demo file) and the frame's pose.
    Umetrack { profile: &'a str, pose: &'a UmetrackPose, dof_names: &'a [String] },
    /// A MANO model file (as written in the demo file) and the frame's MANO parameters.
    Mano { model: &'a str, pose: &'a ManoPose },
}

/// The demo file's text; `include_pose`: the hand's limits widened to take in the captured pose
/// (`[anchor] joint_limits = "include_pose"`).
pub fn demo_toml(
    comment: &str,
    hand: &CapturedHand,
    side: Side,
    object: &str,
    object_pose: &Matrix4<f64>,
    include_pose: bool,
) -> String {
    let limits = if include_pose { "joint_limits = \"include_pose\"\n" } else { "" };
    let list = |v: &[f64]| format!("[{}]", v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "));
    match hand {
        CapturedHand::Umetrack { profile, pose, dof_names } => {
            let degrees: Vec<(String, f64)> =
                dof_names.iter().zip(&pose.joint_angles).map(|(n, a)| (n.clone(), a.to_degrees())).collect();
            crate::demo::hand_demo_toml(comment, profile, limits, side, &pose.wrist, &degrees, "", object, object_pose)
        }
        CapturedHand::Mano { model, pose } => {
            // HOT3D: smplx with the wrist's rotation as global_orient and no translation, then
            // the wrist's translation added: v = R (v_local - J_0) + J_0 + t.
            let r = nalgebra::Rotation3::from_matrix_unchecked(pose.wrist.fixed_view::<3, 3>(0, 0).into_owned());
            let orient = r.scaled_axis();
            let t = [pose.wrist[(0, 3)], pose.wrist[(1, 3)], pose.wrist[(2, 3)]];
            let tables = format!(
                "[anchor.mano]\npca = {}\nglobal_orient = {}\ntransl = {}\nbetas = {}\nflat_hand_mean = false\n",
                list(&pose.pca),
                list(&[orient.x, orient.y, orient.z]),
                list(&t),
                list(&pose.betas)
            );
            let lines = format!("pose_space = \"pca\"\npca_components = {}\n{limits}", pose.pca.len());
            crate::demo::hand_demo_toml(
                comment,
                model,
                &lines,
                side,
                &Matrix4::identity(),
                &[],
                &tables,
                object,
                object_pose,
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(frame: usize, side: Side, uid: &str, within: usize, nearest: f64) -> Touch {
        Touch { frame, side, uid: uid.into(), nearest, within, deepest: 0.0 }
    }

    #[test]
    fn the_firmest_grasp_is_chosen_within_what_is_fixed() {
        let t = vec![
            touch(0, Side::Right, "mouse", 40, 0.0),
            touch(1, Side::Right, "mouse", 90, 0.0),
            touch(1, Side::Left, "keyboard", 0, 0.03),
            touch(2, Side::Left, "keyboard", 12, 0.0),
        ];
        let c = choose(&t, None, None, None).unwrap();
        assert_eq!((c.frame, c.side, c.uid.as_str()), (1, Side::Right, "mouse"));
        let c = choose(&t, None, Some(Side::Left), None).unwrap();
        assert_eq!((c.frame, c.uid.as_str()), (2, "keyboard"));
        let c = choose(&t, Some(0), None, None).unwrap();
        assert_eq!((c.side, c.uid.as_str()), (Side::Right, "mouse"));
        // Nothing touches in frame 1 on the left: no default, unless all is fixed.
        assert_eq!(choose(&t, Some(1), Some(Side::Left), None), None);
        assert!(choose(&t, Some(1), Some(Side::Left), Some("keyboard")).is_some());
        assert_eq!(choose(&t, Some(7), None, None), None);
    }
}
