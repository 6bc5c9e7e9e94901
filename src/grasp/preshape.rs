//! Each grasp type's pre-shape: the joint angles the hand comes to the object in, the point of
//! the hand the object's centroid goes to, and the direction the hand moves in to get there.
//! Angles are in degrees, clamped into the hand's limits (so every hand gets the same shape as
//! far as its joints allow).

use super::{Finger, GraspType};
use crate::geometry::{Point3, Vector3};
use crate::hand::collision::SelfCollision;
use crate::hand::{kinematics, skeleton::palm_frame, HandModel};
use crate::mesh::Mesh;

/// Where a grasp starts: the pose, the grasp point and the approach (model coordinates).
#[derive(Clone, Debug)]
pub struct Preshape {
    pub articulation: Vec<f64>,
    /// The point of the hand (in the pre-shape) placed on the line through the object's centroid.
    pub point: Point3<f64>,
    /// The direction the hand moves in towards the object (unit).
    pub toward: Vector3<f64>,
    /// The fingers' direction, perpendicular to `toward` (unit).
    pub along: Vector3<f64>,
}

/// Sets dof `name` to `degrees` (clamped into its limits), if the hand has it.
fn set(model: &HandModel, theta: &mut [f64], name: &str, degrees: f64) {
    if let Some(k) = model.dof_index(name) {
        let d = &model.dofs[k];
        theta[k] = degrees.to_radians().clamp(d.lower, d.upper);
    }
}

/// Curls finger `f` to (root, middle, tip) flexion in degrees.
fn curl(model: &HandModel, theta: &mut [f64], f: Finger, [a, b, c]: [f64; 3]) {
    for (k, deg) in [a, b, c].into_iter().enumerate() {
        set(model, theta, &format!("{}{}_flex", f.name(), k + 1), deg);
    }
}

/// The sign of thumb root abduction that takes the thumb tip out of the palm, towards the side
/// the palm faces (opposition); +1 or -1.
pub fn opposition_sign(model: &HandModel) -> f64 {
    let (Some((normal, _)), Some(k)) = (palm_frame(&model.joints, model.side), model.dof_index("thumb1_abduct")) else {
        return 1.0;
    };
    let tip = |a: f64| {
        let mut t = model.rest_articulation();
        t[k] = a;
        kinematics::frames(model, &t).apply(15, &model.tails[15]).coords.dot(&normal)
    };
    if tip(0.1) >= tip(-0.1) {
        1.0
    } else {
        -1.0
    }
}

/// The thumb swung out of the palm's way (its root's flexion and abduction each at whichever
/// limit takes the tip furthest towards the back of the hand), so the palm can come close.
fn thumb_out(model: &HandModel, theta: &mut Vec<f64>) {
    let Some((normal, _)) = palm_frame(&model.joints, model.side) else { return };
    let tip = |t: &[f64]| kinematics::frames(model, t).apply(15, &model.tails[15]).coords.dot(&normal);
    for name in ["thumb1_flex", "thumb1_abduct"] {
        let Some(k) = model.dof_index(name) else { continue };
        let (mut lo, mut hi) = (theta.clone(), theta.clone());
        lo[k] = model.dofs[k].lower;
        hi[k] = model.dofs[k].upper;
        *theta = if tip(&lo) < tip(&hi) { lo } else { hi };
    }
}

/// The thumb in opposition, scaled by `s` (1: abducted out of the palm, a little flexed).
fn thumb_opposed(model: &HandModel, theta: &mut [f64], s: f64) {
    if let Some(k) = model.dof_index("thumb1_abduct") {
        let d = &model.dofs[k];
        theta[k] = s * if opposition_sign(model) > 0.0 { 0.7 * d.upper } else { 0.7 * d.lower };
    }
    set(model, theta, "thumb1_flex", 20.0 * s);
    set(model, theta, "thumb2_flex", 20.0 * s);
}

/// A pad grasp's closed shape at scale `s`: the thumb in opposition and the `pads` fingers
/// flexed together towards it.
fn pads_at(model: &HandModel, base: &[f64], pads: &[Finger], s: f64) -> Vec<f64> {
    let mut theta = base.to_vec();
    for &f in pads {
        curl(model, &mut theta, f, [40.0 * s, 40.0 * s, 20.0 * s]);
    }
    thumb_opposed(model, &mut theta, s);
    theta
}

/// Where the pads meet: along the pad grasp's closing (scale 0 to 1.5), the scale at which the
/// thumb tip comes nearest the pad fingers' tips, and the point between them there. Hands
/// differ in proportions, so the point is found, not assumed.
fn pads_meet(model: &HandModel, base: &[f64], pads: &[Finger], collision: &SelfCollision) -> (f64, Point3<f64>) {
    let tips = |theta: &[f64]| {
        let f = kinematics::frames(model, theta);
        let thumb = f.apply(15, &model.tails[15]);
        let fingers: Vec<Point3<f64>> =
            pads.iter().map(|p| f.apply(p.joints()[2], &model.tails[p.joints()[2]])).collect();
        let centre = fingers.iter().map(|p| p.coords).sum::<Vector3<f64>>() / fingers.len() as f64;
        (thumb, Point3::from(centre))
    };
    let mut best = (f64::INFINITY, 1.0, Point3::origin());
    for k in 0..=30 {
        let s = k as f64 * 0.05;
        let theta = pads_at(model, base, pads, s);
        if k > 0 && collision.collides(&kinematics::frames(model, &theta), &[13, 14, 15]) {
            break;
        }
        let (thumb, fingers) = tips(&theta);
        let d = (thumb - fingers).norm();
        if d < best.0 {
            best = (d, s, Point3::from((thumb.coords + fingers.coords) * 0.5));
        }
    }
    (best.1, best.2)
}

const TUCKED: [f64; 3] = [75.0, 100.0, 60.0];

/// Each digit that goes through another or the palm is brought back towards the rest pose (its
/// angles scaled by the largest factor, found by bisection, that frees it): hands differ, and a
/// shape one hand takes may fold another's fingers into its palm.
fn relax(model: &HandModel, theta: &mut [f64], collision: &SelfCollision) {
    for f in Finger::ALL {
        let joints = f.joints();
        let dofs: Vec<usize> = (0..model.dofs.len()).filter(|&k| joints.contains(&model.dofs[k].joint)).collect();
        let at = |s: f64, theta: &[f64]| {
            let mut t = theta.to_vec();
            dofs.iter().for_each(|&k| t[k] *= s);
            t
        };
        if !collision.collides(&kinematics::frames(model, theta), &joints) {
            continue;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..20 {
            let mid = 0.5 * (lo + hi);
            if collision.collides(&kinematics::frames(model, &at(mid, theta)), &joints) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let freed = at(lo, theta);
        theta.copy_from_slice(&freed);
    }
}

/// The pre-shape of `grasp` on `model`, free of self-collision. `None` for a degenerate skeleton.
pub fn preshape(model: &HandModel, grasp: GraspType, collision: &SelfCollision) -> Option<Preshape> {
    let (normal, across) = palm_frame(&model.joints, model.side)?;
    let mut theta = model.rest_articulation();
    let pads: &[Finger] = match grasp {
        GraspType::Pinch => &[Finger::Index],
        GraspType::Tripod => &[Finger::Index, Finger::Middle],
        _ => &[],
    };
    let mut meet = None;
    match grasp {
        // The thumb stays in the palm's plane (behind it, it could only come back through the
        // palm): the palm reaches the object past it, and it then abducts into opposition.
        GraspType::Wrap => {}
        GraspType::Hook => thumb_out(model, &mut theta),
        // The other fingers tucked away, the pads opened to a third of where they meet: the
        // object goes where they meet and they close onto it.
        GraspType::Pinch | GraspType::Tripod => {
            for f in [Finger::Middle, Finger::Ring, Finger::Pinky].into_iter().filter(|f| !pads.contains(f)) {
                curl(model, &mut theta, f, TUCKED);
            }
            relax(model, &mut theta, collision);
            let (s, point) = pads_meet(model, &theta, pads, collision);
            theta = pads_at(model, &theta, pads, s / 3.0);
            meet = Some(point);
        }
        // The index curled, the thumb half out of the palm and swung away from the index: the
        // object comes in beside the index, the thumb then swings onto it.
        GraspType::Lateral => {
            curl(model, &mut theta, Finger::Index, [45.0, 70.0, 30.0]);
            for f in [Finger::Middle, Finger::Ring, Finger::Pinky] {
                curl(model, &mut theta, f, TUCKED);
            }
            thumb_opposed(model, &mut theta, 0.5);
            set(model, &mut theta, "thumb1_flex", -20.0);
            set(model, &mut theta, "thumb2_flex", 0.0);
        }
    }
    relax(model, &mut theta, collision);
    let f = kinematics::frames(model, &theta);
    let pivot = |j: usize| f.pivot[j];
    let mean = |ps: &[Point3<f64>]| Point3::from(ps.iter().map(|p| p.coords).sum::<Vector3<f64>>() / ps.len() as f64);
    let (point, toward) = match grasp {
        // The palm under the finger roots, a little towards the wrist so the thumb reaches.
        GraspType::Wrap => {
            let roots = mean(&[pivot(1), pivot(4), pivot(7), pivot(10)]);
            (Point3::from(roots.coords * 0.8 + pivot(0).coords * 0.2), normal)
        }
        // Under the middle phalanges.
        GraspType::Hook => (mean(&[pivot(2), pivot(5), pivot(8), pivot(11)]), normal),
        GraspType::Pinch | GraspType::Tripod => (meet.unwrap_or_else(|| pivot(3)), normal),
        // Beside the index's middle phalanx, on the thumb's side.
        GraspType::Lateral => {
            let side = (pivot(2) - pivot(1)).norm() * 0.4;
            (Point3::from(mean(&[pivot(2), pivot(3)]).coords + across * side), normal)
        }
    };
    let fingers = model.joints[4] - model.joints[0];
    let along = (fingers - toward * fingers.dot(&toward)).try_normalize(1e-9)?;
    Some(Preshape { articulation: theta, point, toward, along })
}

/// The fingers' direction when none is given: across the object's longest axis (so the fingers
/// wrap round it) and perpendicular to the approach `from`.
pub fn default_fingers(mesh: &Mesh, from: &Vector3<f64>) -> Vector3<f64> {
    let n = mesh.vertices.len().max(1) as f64;
    let c = mesh.vertices.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    let mut cov = nalgebra::Matrix3::zeros();
    for p in &mesh.vertices {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = nalgebra::SymmetricEigen::new(cov / n);
    let k = eig.eigenvalues.imax();
    let long = eig.eigenvectors.column(k).into_owned();
    let any = if from.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    from.cross(&long).try_normalize(1e-6).unwrap_or_else(|| from.cross(&any).normalize())
}
