//! Grasp authoring for demos (`dina grasp`): the hand takes a grasp type's pre-shape, comes to
//! the object, and closes its fingers and thumb until they touch it.
//!
//! The types follow the GRASP taxonomy of human grasps (Feix et al. 2016): `wrap` (a power
//! grasp, the thumb opposing the fingers around the object), `pinch` (thumb and index pads),
//! `tripod` (thumb, index and middle), `lateral` (the thumb pad on the side of the index) and
//! `hook` (the fingers alone, for handles).
//!
//! 1. Pre-shape ([`preshape`]): each type's starting joint angles, the point of the hand the
//!    object goes to and the direction the hand moves in to reach it.
//! 2. Approach ([`approach`]): the hand, turned so that its approach direction points from
//!    `from` towards the object, slides in until it is `palm_clearance` from the object.
//! 3. Closing ([`close`]): the type's fingers curl one after another along their synergies, the
//!    thumb last along its opposition; a joint stops at contact, a step that would go through
//!    the object (deeper than `squeeze`) or through another finger or the palm
//!    ([`crate::hand::collision`]) is refused.
//!
//! Without a fingers direction, the hand is tried at 12 rolls about the approach, each with the
//! grasp point where the pre-shape puts it and 0.2 and 0.4 of the palm's length either way along
//! the fingers, and the grasp that best does what its type asks (its fingers and thumb touching,
//! then the most contact) is kept; the candidates are independent and the first best wins, so
//! the choice does not depend on the thread count.

pub mod close;
pub mod preshape;

use crate::distance::SurfaceDistance;
use crate::geometry::pose::Placement;
use crate::geometry::{Point3, Vector3};
use crate::hand::collision::{Collision, SelfCollision};
use crate::hand::{kinematics, HandModel};
use nalgebra::{Matrix3, Rotation3, Unit};

pub use close::close_hand;

/// A grasp type of the GRASP taxonomy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GraspType {
    /// Power grasp: the fingers wrap the object, the thumb opposes them.
    Wrap,
    /// Thumb and index pads.
    Pinch,
    /// Thumb, index and middle.
    Tripod,
    /// The thumb pad on the side of the index.
    Lateral,
    /// The fingers alone (handles); the thumb stays out.
    Hook,
}

/// A digit of the hand, in the order reports list them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Finger {
    Thumb,
    Index,
    Middle,
    Ring,
    Pinky,
}

impl Finger {
    pub const ALL: [Finger; 5] = [Finger::Thumb, Finger::Index, Finger::Middle, Finger::Ring, Finger::Pinky];

    pub fn name(self) -> &'static str {
        match self {
            Finger::Thumb => "thumb",
            Finger::Index => "index",
            Finger::Middle => "middle",
            Finger::Ring => "ring",
            Finger::Pinky => "pinky",
        }
    }

    /// Its three joints (MANO order), root first.
    pub fn joints(self) -> [usize; 3] {
        match self {
            Finger::Index => [1, 2, 3],
            Finger::Middle => [4, 5, 6],
            Finger::Pinky => [7, 8, 9],
            Finger::Ring => [10, 11, 12],
            Finger::Thumb => [13, 14, 15],
        }
    }
}

impl GraspType {
    pub fn name(self) -> &'static str {
        match self {
            GraspType::Wrap => "wrap",
            GraspType::Pinch => "pinch",
            GraspType::Tripod => "tripod",
            GraspType::Lateral => "lateral",
            GraspType::Hook => "hook",
        }
    }

    /// The digits that close, in order (the thumb last, against the fingers already in place).
    pub fn closing(self) -> &'static [Finger] {
        use Finger::*;
        match self {
            GraspType::Wrap => &[Index, Middle, Ring, Pinky, Thumb],
            GraspType::Pinch => &[Index, Thumb],
            GraspType::Tripod => &[Index, Middle, Thumb],
            GraspType::Lateral => &[Index, Thumb],
            GraspType::Hook => &[Index, Middle, Ring, Pinky],
        }
    }

    /// The digits a grasp of this type must touch the object with.
    pub fn required(self) -> &'static [Finger] {
        use Finger::*;
        match self {
            GraspType::Wrap => &[Thumb, Index, Middle],
            GraspType::Pinch => &[Thumb, Index],
            GraspType::Tripod => &[Thumb, Index, Middle],
            GraspType::Lateral => &[Thumb, Index],
            GraspType::Hook => &[Index, Middle],
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct GraspSettings {
    pub grasp: GraspType,
    /// A segment this close to the object (metres) is in contact.
    pub contact: f64,
    /// Gap left between the hand and the object when the hand slides in (metres).
    pub palm_clearance: f64,
    /// Largest closing step, degrees of the synergy's unit.
    pub step_deg: f64,
    /// How far the fingers press into the object once in contact (metres; captured grasps
    /// penetrate their objects by a few millimetres).
    pub squeeze: f64,
}

impl Default for GraspSettings {
    fn default() -> Self {
        Self { grasp: GraspType::Wrap, contact: 0.00025, palm_clearance: 0.003, step_deg: 2.0, squeeze: 0.0 }
    }
}

/// A grasp: where the hand is, its joint angles, and what touches.
#[derive(Clone, Debug)]
pub struct Grasp {
    pub placement: Placement,
    pub articulation: Vec<f64>,
    /// The digits that touch the object, in [`Finger::ALL`] order.
    pub touching: Vec<Finger>,
    /// Hand vertices within the paper's contact threshold (2 mm) of the object, or inside it.
    pub contact_vertices: usize,
    /// The deepest hand vertex inside the object, metres (0 when none is).
    pub max_depth: f64,
    /// Where the hand goes through itself (empty for a valid grasp).
    pub self_collisions: Vec<Collision>,
    /// The roll about the approach (degrees from the first tried) and the grasp point's shift
    /// along the fingers (metres) of this grasp, for the report.
    pub roll_deg: f64,
    pub shift: f64,
}

impl Grasp {
    /// Whether it does what its type asks: every required digit touches, nothing collides.
    pub fn is_complete(&self, grasp: GraspType) -> bool {
        grasp.required().iter().all(|f| self.touching.contains(f)) && self.self_collisions.is_empty()
    }
}

/// Rolls tried about the approach when no fingers direction is given.
pub const ROLLS: usize = 12;

/// Grasps `object` (centroid `centroid`) with the palm coming from `from`; `fingers` fixes the
/// roll (the fingers' direction), or `None` tries [`ROLLS`] rolls and keeps the best. `None`
/// when the hand cannot reach the object at any roll tried.
pub fn grasp(
    model: &HandModel,
    object: &SurfaceDistance,
    centroid: &Point3<f64>,
    from: &Vector3<f64>,
    fingers: Option<&Vector3<f64>>,
    settings: &GraspSettings,
) -> Option<Grasp> {
    use rayon::prelude::*;
    let from = from.try_normalize(1e-12)?;
    let first = match fingers {
        Some(f) => *f,
        None => preshape::default_fingers(object.mesh(), &from),
    };
    let first = (first - from * first.dot(&from)).try_normalize(1e-9)?;
    let rolls: Vec<f64> = match fingers {
        Some(_) => vec![0.0],
        None => (0..ROLLS).map(|k| k as f64 * 360.0 / ROLLS as f64).collect(),
    };
    let collision = SelfCollision::new(model);
    let shape = preshape::preshape(model, settings.grasp, &collision)?;
    // The grasp point also slides along the fingers, by up to 0.4 of the palm's length either way.
    let palm = (model.joints[4] - model.joints[0]).norm();
    let candidates: Vec<(f64, f64)> =
        [0.0, -0.2, 0.2, -0.4, 0.4].iter().flat_map(|&s| rolls.iter().map(move |&r| (r, s * palm))).collect();
    let tried: Vec<Option<Grasp>> = candidates
        .par_iter()
        .map(|&(roll, shift)| {
            let up = Rotation3::from_axis_angle(&Unit::new_unchecked(from), roll.to_radians()) * first;
            let shape = preshape::Preshape { point: shape.point + shape.along * shift, ..shape.clone() };
            grasp_at(model, object, centroid, &from, &up, &shape, settings, &collision).map(|g| Grasp {
                roll_deg: roll,
                shift,
                ..g
            })
        })
        .collect();
    // The best: most required digits touching and no collision, then most digits, then contact.
    let score = |g: &Grasp| {
        let required = settings.grasp.required().iter().filter(|f| g.touching.contains(f)).count();
        (g.self_collisions.is_empty(), required, g.touching.len(), g.contact_vertices)
    };
    let mut best: Option<Grasp> = None;
    for g in tried.into_iter().flatten() {
        if best.as_ref().is_none_or(|b| score(&g) > score(b)) {
            best = Some(g);
        }
    }
    best
}

/// One grasp from one pre-shape at one roll: approach, close, and measure.
#[allow(clippy::too_many_arguments)]
fn grasp_at(
    model: &HandModel,
    object: &SurfaceDistance,
    centroid: &Point3<f64>,
    from: &Vector3<f64>,
    fingers: &Vector3<f64>,
    shape: &preshape::Preshape,
    settings: &GraspSettings,
    collision: &SelfCollision,
) -> Option<Grasp> {
    let placement = approach(model, shape, object, centroid, from, fingers, settings.palm_clearance)?;
    let articulation = close_hand(model, &placement, object, &shape.articulation, settings, collision);
    Some(measure(model, &placement, object, articulation, collision))
}

/// What a hand at `articulation` touches, how deep it goes, and where it collides with itself.
pub fn measure(
    model: &HandModel,
    placement: &Placement,
    object: &SurfaceDistance,
    articulation: Vec<f64>,
    collision: &SelfCollision,
) -> Grasp {
    let frames = kinematics::frames(model, &articulation);
    let local = kinematics::skin(model, &frames);
    let mut touching = Vec::new();
    let mut contact_vertices = 0;
    let mut max_depth: f64 = 0.0;
    let mut touched = [false; 16];
    for (v, x) in local.iter().enumerate() {
        let y = placement.apply(x);
        if object.outside_lower_bound(&y) > crate::metrics::CONTACT_THRESHOLD {
            continue;
        }
        let c = object.closest(&y);
        let inside = object.signed(&y, c).inside;
        if inside {
            max_depth = max_depth.max(c.distance);
        }
        if inside || c.distance <= crate::metrics::CONTACT_THRESHOLD {
            contact_vertices += 1;
            touched[model.skin.dominant(v)] = true;
        }
    }
    for f in Finger::ALL {
        if f.joints().iter().any(|&j| touched[j]) {
            touching.push(f);
        }
    }
    let self_collisions = collision.collisions(&frames);
    Grasp {
        placement: *placement,
        articulation,
        touching,
        contact_vertices,
        max_depth,
        self_collisions,
        roll_deg: 0.0,
        shift: 0.0,
    }
}

/// The hand placement whose approach direction (the pre-shape's, model coordinates) points from
/// `from` (a direction from the object's centroid) towards the object, fingers along `fingers`
/// (made perpendicular to `from`), the pre-shape's grasp point on the line through the centroid,
/// slid in until the hand is `clearance` from the object. `None` when the directions are
/// parallel or zero, or the hand cannot get clear of the object.
pub fn approach(
    model: &HandModel,
    shape: &preshape::Preshape,
    object: &SurfaceDistance,
    centroid: &Point3<f64>,
    from: &Vector3<f64>,
    fingers: &Vector3<f64>,
    clearance: f64,
) -> Option<Placement> {
    let from = from.try_normalize(1e-12)?;
    let up = (fingers - from * fingers.dot(&from)).try_normalize(1e-9)?;
    let (toward, along) = (shape.toward, shape.along);
    // Model axes (towards the object, fingers, their cross) onto world axes (-from, up, cross).
    let model_frame = Matrix3::from_columns(&[toward, along, toward.cross(&along)]);
    let world_frame = Matrix3::from_columns(&[-from, up, (-from).cross(&up)]);
    let rotation = Rotation3::from_matrix_unchecked(world_frame * model_frame.transpose()).into_inner();
    let point = shape.point;
    let place = |offset: f64| Placement::new(rotation, centroid.coords + from * offset - rotation * point.coords);
    let posed = kinematics::skin(model, &kinematics::frames(model, &shape.articulation));
    // Whether some vertex is nearer than `clearance` (or inside); provably far ones are skipped.
    let touches = |p: &Placement| {
        posed.iter().any(|v| {
            let x = p.apply(v);
            if object.outside_lower_bound(&x) >= clearance {
                return false;
            }
            let c = object.closest(&x);
            c.distance < clearance || object.signed(&x, c).inside
        })
    };
    let (lo_b, hi_b) = *object.bounds();
    let mut far = (hi_b - lo_b).norm() + (model.rest.bounds()?.1 - model.rest.bounds()?.0).norm();
    let mut near = 0.0;
    if touches(&place(far)) {
        return None;
    }
    // To a micrometre: 2^-30 of the start.
    for _ in 0..30 {
        let mid = 0.5 * (near + far);
        if touches(&place(mid)) {
            near = mid;
        } else {
            far = mid;
        }
    }
    Some(place(far))
}
