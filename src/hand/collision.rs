//! Self-collision of a hand: does a finger pass through another finger or through the palm?
//!
//! Each bone is a capsule (its segment from joint to tail, posed by the joint's frame, with the
//! median distance of the vertices it carries as its radius), the palm four capsules from the
//! wrist to the finger roots. Two capsules that are not neighbours in the skeleton overlap by
//! `r_a + r_b - d(segments)`. Neighbouring fingers already touch in the rest pose, so an overlap
//! counts as a collision only beyond the pair's overlap at rest plus a tolerance: the fingers
//! may touch as they do at rest (and the thumb may press on a finger's side), not go through.

use super::{kinematics::Frames, HandModel, JOINT_NAMES, PARENTS};
use crate::geometry::segment_segment::segment_segment;
use crate::geometry::Point3;

/// One capsule: a segment in a joint's rest coordinates, carried by that joint's frame.
#[derive(Clone, Debug)]
struct Capsule {
    name: String,
    joint: usize,
    a: Point3<f64>,
    b: Point3<f64>,
    radius: f64,
}

/// Two capsules that overlap by more than they do at rest.
#[derive(Clone, Debug, PartialEq)]
pub struct Collision {
    pub a: String,
    pub b: String,
    /// Overlap beyond the pair's rest overlap, metres.
    pub depth: f64,
}

/// The capsules of a hand and the pairs checked, each with the overlap it has at rest.
#[derive(Clone, Debug)]
pub struct SelfCollision {
    capsules: Vec<Capsule>,
    pairs: Vec<(usize, usize, f64)>,
}

/// Overlap allowed beyond the rest pose's, metres: the skin is soft.
pub const TOLERANCE: f64 = 0.001;

impl SelfCollision {
    pub fn new(model: &HandModel) -> Self {
        let mut capsules: Vec<Capsule> = (1..16)
            .map(|j| Capsule {
                name: JOINT_NAMES[j].to_string(),
                joint: j,
                a: model.joints[j],
                b: model.tails[j],
                radius: 0.0,
            })
            .collect();
        for root in [1, 4, 7, 10] {
            capsules.push(Capsule {
                name: format!("palm ({})", JOINT_NAMES[root].trim_end_matches('1')),
                joint: 0,
                a: model.joints[0],
                b: model.joints[root],
                radius: 0.0,
            });
        }
        // Radius: the median distance of the vertices a capsule's joint dominates (the palm's
        // to the nearest palm capsule).
        let mut distances: Vec<Vec<f64>> = vec![Vec::new(); capsules.len()];
        for (v, x) in model.rest.vertices.iter().enumerate() {
            let j = model.skin.dominant(v);
            let near = capsules
                .iter()
                .enumerate()
                .filter(|(_, c)| c.joint == j)
                .map(|(k, c)| (k, segment_segment(x, x, &c.a, &c.b).0))
                .min_by(|p, q| p.1.total_cmp(&q.1));
            if let Some((k, d)) = near {
                distances[k].push(d);
            }
        }
        for (c, d) in capsules.iter_mut().zip(&mut distances) {
            d.sort_by(f64::total_cmp);
            c.radius = d.get(d.len() / 2).copied().unwrap_or(0.005);
        }
        let neighbours = |p: &Capsule, q: &Capsule| {
            p.joint == q.joint
                || PARENTS[p.joint] == Some(q.joint)
                || PARENTS[q.joint] == Some(p.joint)
                // A palm capsule ends at its finger's root: the root bone and the thumb's
                // root (which sits on the palm) are its neighbours.
                || (p.joint == 0 && (p.b == q.a || q.joint == 13))
                || (q.joint == 0 && (q.b == p.a || p.joint == 13))
        };
        let rest = rest_frames(model);
        let posed = posed(&capsules, &rest);
        let mut pairs = Vec::new();
        for i in 0..capsules.len() {
            for k in i + 1..capsules.len() {
                if !neighbours(&capsules[i], &capsules[k]) {
                    pairs.push((i, k, overlap(&capsules, &posed, i, k).max(0.0)));
                }
            }
        }
        Self { capsules, pairs }
    }

    /// Every pair that overlaps more than at rest (plus [`TOLERANCE`]), deepest first.
    pub fn collisions(&self, frames: &Frames) -> Vec<Collision> {
        let posed = posed(&self.capsules, frames);
        let mut out: Vec<Collision> = self
            .pairs
            .iter()
            .filter_map(|&(i, k, rest)| {
                let depth = overlap(&self.capsules, &posed, i, k) - rest;
                (depth > TOLERANCE).then(|| Collision {
                    a: self.capsules[i].name.clone(),
                    b: self.capsules[k].name.clone(),
                    depth,
                })
            })
            .collect();
        out.sort_by(|p, q| q.depth.total_cmp(&p.depth));
        out
    }

    /// Whether any capsule carried by one of `joints` collides (the check of a closing finger).
    pub fn collides(&self, frames: &Frames, joints: &[usize]) -> bool {
        let posed = posed(&self.capsules, frames);
        self.pairs.iter().any(|&(i, k, rest)| {
            (joints.contains(&self.capsules[i].joint) || joints.contains(&self.capsules[k].joint))
                && overlap(&self.capsules, &posed, i, k) - rest > TOLERANCE
        })
    }
}

fn rest_frames(model: &HandModel) -> Frames {
    super::kinematics::frames(model, &model.rest_articulation())
}

fn posed(capsules: &[Capsule], frames: &Frames) -> Vec<(Point3<f64>, Point3<f64>)> {
    capsules.iter().map(|c| (frames.apply(c.joint, &c.a), frames.apply(c.joint, &c.b))).collect()
}

/// r_i + r_k - d(segment_i, segment_k).
fn overlap(capsules: &[Capsule], posed: &[(Point3<f64>, Point3<f64>)], i: usize, k: usize) -> f64 {
    let (d, _, _) = segment_segment(&posed[i].0, &posed[i].1, &posed[k].0, &posed[k].1);
    capsules[i].radius + capsules[k].radius - d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::builtin::builtin_hand;
    use crate::hand::kinematics::frames;

    #[test]
    fn rest_pose_and_a_fist_are_free_a_finger_through_another_is_not() {
        let hand = builtin_hand();
        let check = SelfCollision::new(&hand);
        assert!(check.collisions(&frames(&hand, &hand.rest_articulation())).is_empty());
        // All fingers curled together: they move side by side, no collision.
        let mut fist = hand.rest_articulation();
        for (k, d) in hand.dofs.iter().enumerate() {
            if d.name.ends_with("_flex") && !d.name.starts_with("thumb") {
                fist[k] = 0.8 * d.upper;
            }
        }
        assert!(check.collisions(&frames(&hand, &fist)).is_empty(), "{:?}", check.collisions(&frames(&hand, &fist)));
        // The index abducted fully towards the middle finger, the middle towards the index: they cross.
        let mut crossed = hand.rest_articulation();
        crossed[hand.dof_index("index1_abduct").unwrap()] = hand.dofs[hand.dof_index("index1_abduct").unwrap()].lower;
        crossed[hand.dof_index("middle1_abduct").unwrap()] = hand.dofs[hand.dof_index("middle1_abduct").unwrap()].upper;
        crossed[hand.dof_index("index1_flex").unwrap()] = 0.5;
        let found = check.collisions(&frames(&hand, &crossed));
        assert!(found.iter().any(|c| c.a.starts_with("index") && c.b.starts_with("middle")), "{found:?}");
    }
}
