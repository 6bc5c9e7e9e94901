//! Grasp authoring for demos (`dina grasp`): no captured grasp data can be had here, so a demo is
//! made by placing the hand (an approach) and closing its fingers until they touch the object.
//!
//! Approach: the palm (near the finger roots) faces the object's centroid from a direction, the
//! fingers point along a second one, and the hand slides in until its closest vertex is `palm_clearance` from the
//! object (bisection on the offset).
//!
//! Closing: each finger (and the thumb) curls along a fixed synergy of its flexion angles
//! (root 1, middle 1.2, tip 0.8 per step; the thumb also swings its root towards the palm).
//! A step that would push a vertex inside the object is halved, down to 0.05 degrees; a segment
//! that reaches within `contact` of the object stops its joint and the joints before it, while
//! the joints after it go on curling (the finger wraps). No vertex ends inside the object.

use crate::distance::SurfaceDistance;
use crate::geometry::{Point3, Vector3};
use crate::hand::{kinematics, skeleton::palm_frame, HandModel};
use crate::objective::articulated::Placement;
use nalgebra::{Matrix3, Rotation3};

#[derive(Clone, Debug, PartialEq)]
pub struct GraspSettings {
    /// A segment this close to the object (metres) is in contact.
    pub contact: f64,
    /// Gap left between the hand and the object when the hand slides in (metres).
    pub palm_clearance: f64,
    /// Largest closing step, degrees of the synergy's unit.
    pub step_deg: f64,
}

impl Default for GraspSettings {
    fn default() -> Self {
        Self { contact: 0.001, palm_clearance: 0.003, step_deg: 2.0 }
    }
}

/// The hand placement whose palm faces the object from `from` (a direction from the object's
/// centroid), fingers along `fingers` (made perpendicular to `from`), slid in until the hand is
/// `clearance` from the object. `None` when the directions are parallel or zero.
pub fn approach(
    model: &HandModel,
    articulation: &[f64],
    object: &SurfaceDistance,
    centroid: &Point3<f64>,
    from: &Vector3<f64>,
    fingers: &Vector3<f64>,
    clearance: f64,
) -> Option<Placement> {
    let from = from.try_normalize(1e-12)?;
    let up = (fingers - from * fingers.dot(&from)).try_normalize(1e-9)?;
    let (normal, _) = palm_frame(&model.joints, model.side)?;
    let along = model.joints[4] - model.joints[0];
    let along = (along - normal * along.dot(&normal)).try_normalize(1e-9)?;
    // Model axes (palm normal, fingers, their cross) onto world axes (-from, up, cross).
    let model_frame = Matrix3::from_columns(&[normal, along, normal.cross(&along)]);
    let world_frame = Matrix3::from_columns(&[-from, up, (-from).cross(&up)]);
    let rotation = Rotation3::from_matrix_unchecked(world_frame * model_frame.transpose()).into_inner();
    // Where the object sits on the palm: under the finger roots, as in a power grasp, so the
    // fingers wrap around it.
    let roots = [1, 4, 7, 10].iter().map(|&j| model.joints[j].coords).sum::<Vector3<f64>>() / 4.0;
    let palm = Point3::from(roots);
    let place =
        |offset: f64| Placement { rotation, translation: centroid.coords + from * offset - rotation * palm.coords };
    let posed = kinematics::skin(model, &kinematics::frames(model, articulation));
    let gap = |p: &Placement| {
        posed
            .iter()
            .map(|v| {
                let x = p.apply(v);
                let s = object.signed(&x, object.closest(&x));
                if s.inside {
                    -s.closest.distance
                } else {
                    s.closest.distance
                }
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (lo_b, hi_b) = *object.bounds();
    let mut far = (hi_b - lo_b).norm() + (model.rest.bounds()?.1 - model.rest.bounds()?.0).norm();
    let mut near = 0.0;
    if gap(&place(far)) < clearance {
        return None;
    }
    for _ in 0..40 {
        let mid = 0.5 * (near + far);
        if gap(&place(mid)) < clearance {
            near = mid;
        } else {
            far = mid;
        }
    }
    Some(place(far))
}

/// The pose a hand approaches in: the rest pose with the thumb swung out of the palm's way
/// (each of its root's flexion and abduction at whichever limit takes the thumb tip furthest
/// towards the back of the hand), so the palm can come close to the object.
pub fn open_pose(model: &HandModel) -> Vec<f64> {
    let mut theta = model.rest_articulation();
    let Some((normal, _)) = palm_frame(&model.joints, model.side) else { return theta };
    let tip = |t: &[f64]| kinematics::frames(model, t).apply(15, &model.tails[15]).coords.dot(&normal);
    for name in ["thumb1_flex", "thumb1_abduct"] {
        let Some(k) = model.dof_index(name) else { continue };
        let (mut lo, mut hi) = (theta.clone(), theta.clone());
        lo[k] = model.dofs[k].lower;
        hi[k] = model.dofs[k].upper;
        theta = if tip(&lo) < tip(&hi) { lo } else { hi };
    }
    theta
}

/// A finger's closing synergy: (dof, rate) in order from its root.
fn chains(model: &HandModel) -> Vec<Vec<(usize, f64)>> {
    let dof = |name: &str| model.dof_index(name);
    let mut out = Vec::new();
    for finger in ["index", "middle", "pinky", "ring"] {
        let c: Vec<(usize, f64)> = [("1_flex", 1.0), ("2_flex", 1.2), ("3_flex", 0.8)]
            .iter()
            .filter_map(|(s, r)| dof(&format!("{finger}{s}")).map(|k| (k, *r)))
            .collect();
        out.push(c);
    }
    let thumb: Vec<(usize, f64)> =
        [("thumb1_flex", 0.6), ("thumb1_abduct", 0.3), ("thumb2_flex", 0.8), ("thumb3_flex", 0.8)]
            .iter()
            .filter_map(|(s, r)| dof(s).map(|k| (k, *r)))
            .collect();
    out.push(thumb);
    out
}

/// Closes the hand on the object from `start` (the articulation the fingers curl from).
/// Returns the articulation and, per finger (index, middle, pinky, ring, thumb), whether it
/// touches the object.
pub fn close_hand(
    model: &HandModel,
    placement: &Placement,
    object: &SurfaceDistance,
    start: &[f64],
    settings: &GraspSettings,
) -> (Vec<f64>, Vec<bool>) {
    let mut theta = start.to_vec();
    model.clamp(&mut theta);
    let dominant: Vec<usize> = (0..model.rest.vertices.len()).map(|v| model.skin.dominant(v)).collect();
    let mut touching = Vec::new();
    for chain in chains(model) {
        // Vertices carried mostly by this chain's joints, and each one's position in the chain.
        let joints: Vec<usize> = chain.iter().map(|&(k, _)| model.dofs[k].joint).collect();
        let position = |j: usize| joints.iter().rposition(|&x| x == j);
        let verts: Vec<(usize, usize)> =
            (0..dominant.len()).filter_map(|v| position(dominant[v]).map(|p| (v, p))).collect();
        // min signed distance over the chain's vertices, and the furthest position in contact.
        let probe = |theta: &[f64]| -> (bool, Option<usize>) {
            let f = kinematics::frames(model, theta);
            let mut inside = false;
            let mut contact = None;
            for &(v, p) in &verts {
                let y = placement.apply(&kinematics::skin_vertex(model, &f, v));
                let c = object.closest(&y);
                if c.distance > 0.02 {
                    continue;
                }
                if object.signed(&y, c).inside {
                    inside = true;
                }
                if c.distance <= settings.contact || inside {
                    contact = Some(contact.map_or(p, |q: usize| q.max(p)));
                }
            }
            (inside, contact)
        };
        let mut active: Vec<bool> = vec![true; chain.len()];
        let mut step = settings.step_deg.to_radians();
        let mut touched = probe(&theta).1.is_some();
        if touched {
            active.iter_mut().for_each(|a| *a = false);
        }
        for _ in 0..2000 {
            if !active.iter().any(|&a| a) || step < 0.05f64.to_radians() {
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
            let (inside, contact) = probe(&next);
            if inside {
                step *= 0.5;
                continue;
            }
            theta = next;
            if let Some(p) = contact {
                touched = true;
                let reach = joints[p];
                for (c, &j) in joints.iter().enumerate() {
                    if c <= p || j == reach {
                        active[c] = false;
                    }
                }
            }
        }
        touching.push(touched);
    }
    (theta, touching)
}
