//! Closing the hand on the object: each digit curls along a fixed synergy of its joints (fingers:
//! root 1, middle 1.2, tip 0.8 per step; the thumb abducts out of the palm into opposition and
//! flexes towards the fingers). A step that would take a vertex deeper into the object than the
//! squeeze, or a capsule of the digit through another finger or the palm, is halved, down to
//! 0.05 degrees, and then the joints that can still move alone go on; a segment that reaches within `contact` of the squeezed surface stops its joint
//! and the joints before it, while the joints after it go on curling (the finger wraps).

use super::{preshape::opposition_sign, Finger, GraspSettings, GraspType};
use crate::distance::SurfaceDistance;
use crate::geometry::pose::Placement;
use crate::hand::collision::SelfCollision;
use crate::hand::{kinematics, HandModel};

/// A digit's closing synergy: (dof, rate) in order from its root.
fn synergy(model: &HandModel, finger: Finger, grasp: GraspType) -> Vec<(usize, f64)> {
    let rates: Vec<(String, f64)> = match finger {
        Finger::Thumb => {
            let s = opposition_sign(model);
            // Opposition leads with abduction, out of the palm, so that flexion then takes the
            // thumb across the front of the palm rather than into it. Lateral: the thumb swings
            // across onto the object beside the index.
            let (abduct, flex) = if grasp == GraspType::Lateral { (0.2, 1.0) } else { (1.0, 0.3) };
            vec![
                ("thumb1_abduct".into(), abduct * s),
                ("thumb1_flex".into(), flex),
                ("thumb2_flex".into(), 0.5),
                ("thumb3_flex".into(), 0.5),
            ]
        }
        // Lateral: the curled index turns its side towards the thumb (abduction).
        Finger::Index if grasp == GraspType::Lateral => {
            vec![("index1_abduct".into(), 1.0), ("index1_flex".into(), 0.2), ("index2_flex".into(), 0.2)]
        }
        f => [("1_flex", 1.0), ("2_flex", 1.2), ("3_flex", 0.8)]
            .iter()
            .map(|(s, r)| (format!("{}{s}", f.name()), *r))
            .collect(),
    };
    rates.into_iter().filter_map(|(name, r)| model.dof_index(&name).map(|k| (k, r))).collect()
}

/// Closes the hand on the object from `start` (the pre-shape), the grasp type's digits one after
/// another. Returns the articulation.
pub fn close_hand(
    model: &HandModel,
    placement: &Placement,
    object: &SurfaceDistance,
    start: &[f64],
    settings: &GraspSettings,
    collision: &SelfCollision,
) -> Vec<f64> {
    let mut theta = start.to_vec();
    model.clamp(&mut theta);
    let dominant: Vec<usize> = (0..model.rest.vertices.len()).map(|v| model.skin.dominant(v)).collect();
    for &finger in settings.grasp.closing() {
        let chain = synergy(model, finger, settings.grasp);
        let joints = finger.joints();
        // Vertices the digit moves at all (a palm vertex with some finger weight goes with
        // it), each with its dominant joint's place in the digit (0 when not in it).
        let verts: Vec<(usize, usize)> = (0..dominant.len())
            .filter(|&v| model.skin.influences(v).any(|(j, w)| w > 0.0 && joints.contains(&j)))
            .map(|v| (v, joints.iter().position(|&j| j == dominant[v]).unwrap_or(0)))
            .collect();
        let chain_joints: Vec<usize> = chain.iter().map(|&(k, _)| model.dofs[k].joint).collect();
        // Whether a vertex goes deeper than the squeeze (or the digit through the hand), and
        // the furthest joint of the digit in contact with the squeezed surface.
        let probe = |theta: &[f64]| -> (bool, Option<usize>) {
            let f = kinematics::frames(model, theta);
            let mut blocked = false;
            let mut contact = None;
            for &(v, p) in &verts {
                let y = placement.apply(&kinematics::skin_vertex(model, &f, v));
                if object.outside_lower_bound(&y) > settings.contact + settings.squeeze {
                    continue;
                }
                let c = object.closest(&y);
                let signed = if object.signed(&y, c).inside { -c.distance } else { c.distance };
                if signed + settings.squeeze < 0.0 {
                    blocked = true;
                }
                if signed + settings.squeeze <= settings.contact {
                    contact = Some(contact.map_or(p, |q: usize| q.max(p)));
                }
            }
            (blocked || collision.collides(&f, &joints), contact)
        };
        let mut active: Vec<bool> = vec![true; chain.len()];
        let mut step = settings.step_deg.to_radians();
        let min_step = 0.05f64.to_radians();
        if probe(&theta).1.is_some() {
            continue;
        }
        for _ in 0..2000 {
            if !active.iter().any(|&a| a) {
                break;
            }
            let mut next = theta.clone();
            for (c, &(k, rate)) in chain.iter().enumerate() {
                if active[c] {
                    next[k] += step * rate;
                }
            }
            model.clamp(&mut next);
            for (c, &(k, _)) in chain.iter().enumerate() {
                if next[k] == theta[k] {
                    active[c] = false; // at its limit
                }
            }
            let (blocked, contact) = probe(&next);
            if blocked {
                step *= 0.5;
                if step < min_step {
                    // Blocked at the smallest step: go on with the joints that can still move
                    // alone (a thumb against the palm can still abduct), at the full step.
                    let base = settings.step_deg.to_radians();
                    let free: Vec<bool> = (0..chain.len())
                        .map(|c| {
                            let mut alone = theta.clone();
                            alone[chain[c].0] += base * chain[c].1;
                            model.clamp(&mut alone);
                            active[c] && alone != theta && !probe(&alone).0
                        })
                        .collect();
                    active = free;
                    step = base;
                }
                continue;
            }
            theta = next;
            if let Some(p) = contact {
                // Stop the joints up to the one in contact; the ones after it go on.
                let reach = joints[p];
                for (c, &j) in chain_joints.iter().enumerate() {
                    if joints.iter().position(|&x| x == j).is_some_and(|q| q <= p) || j == reach {
                        active[c] = false;
                    }
                }
            }
        }
    }
    theta
}
