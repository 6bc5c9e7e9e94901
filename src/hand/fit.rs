//! Fitting a hand to 21 captured keypoints: the global pose and the articulation (joint angles,
//! or MANO's PCA coefficients) that put the hand's keypoints ([`super::keypoints`]) on the
//! targets, by least squares with the joint limits held.
//!
//! minimise sum_i |R k_i(theta) + t - y_i|^2 + mu |theta|^2 over R, t and theta in its limits:
//! the palm's keypoints (wrist, finger roots, thumb root) do not depend on theta, so R and t
//! start from their Kabsch alignment; then Levenberg-Marquardt on all of it, with R updated
//! as exp(w) R, a Jacobian by central differences (26 columns, cheap), and theta projected into
//! its limits after every step. mu (1e-8) only settles the directions the keypoints do not see.
//!
//! When the capture's hand has other proportions than the model's, its bones are normalised
//! first ([`normalise_bones`]): each keypoint is moved, from the wrist outwards, to keep its
//! bone's direction from its parent at the model's length, so that the fit matches the pose
//! rather than stretching the hand.

use super::keypoints::{in_order, keypoints, parent, to_mano_order, KeypointOrder};
use super::HandModel;
use crate::geometry::pose::Placement;
use crate::geometry::{Point3, Vector3};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3};

/// The palm's keypoints, rigid with the wrist.
const PALM: [usize; 6] = [0, 1, 4, 7, 10, 13];

#[derive(Clone, Debug)]
pub struct Fit {
    pub placement: Placement,
    pub articulation: Vec<f64>,
    /// Distance of each fitted keypoint (`mano` order) to its target, metres.
    pub errors: [f64; 21],
}

impl Fit {
    pub fn mean_error(&self) -> f64 {
        self.errors.iter().sum::<f64>() / 21.0
    }
    pub fn max_error(&self) -> f64 {
        self.errors.iter().copied().fold(0.0, f64::max)
    }
}

/// Each bone's length in the targets over the model's (`mano` order, index of the child; the
/// wrist's entry is 1).
pub fn bone_ratios(model: &HandModel, tips: &[usize; 5], targets: &[Point3<f64>; 21]) -> [f64; 21] {
    let rest = keypoints(model, &model.rest_articulation(), tips);
    std::array::from_fn(|i| match parent(i) {
        None => 1.0,
        Some(p) => (targets[i] - targets[p]).norm() / (rest[i] - rest[p]).norm().max(1e-12),
    })
}

/// The targets with every bone at the model's length, directions kept (see the module doc).
pub fn normalise_bones(model: &HandModel, tips: &[usize; 5], targets: &[Point3<f64>; 21]) -> [Point3<f64>; 21] {
    let rest = keypoints(model, &model.rest_articulation(), tips);
    let mut out = *targets;
    // Parents come before children in the `mano` order (joints 0-15, then the tips).
    for i in 0..21 {
        if let Some(p) = parent(i) {
            let length = (rest[i] - rest[p]).norm();
            let dir = (targets[i] - targets[p]).try_normalize(1e-12).unwrap_or_else(|| rest[i] - rest[p]);
            out[i] = out[p] + dir.normalize() * length;
        }
    }
    out
}

/// The rotation and translation taking `from` onto `to` in the least-squares sense (Kabsch).
fn kabsch(from: &[Point3<f64>], to: &[Point3<f64>]) -> (Matrix3<f64>, Vector3<f64>) {
    let n = from.len() as f64;
    let cf = from.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    let ct = to.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    let mut h = Matrix3::zeros();
    for (a, b) in from.iter().zip(to) {
        h += (a.coords - cf) * (b.coords - ct).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap_or_else(Matrix3::identity), svd.v_t.unwrap_or_else(Matrix3::identity));
    let d = (vt.transpose() * u.transpose()).determinant().signum();
    let r = vt.transpose() * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    (r, ct - r * cf)
}

/// Fits `model` to `targets` (`mano` order, world coordinates, metres).
pub fn fit(model: &HandModel, tips: &[usize; 5], targets: &[Point3<f64>; 21]) -> Fit {
    let n = model.dofs.len();
    let rest = keypoints(model, &model.rest_articulation(), tips);
    let palm_model: Vec<Point3<f64>> = PALM.iter().map(|&i| rest[i]).collect();
    let palm_target: Vec<Point3<f64>> = PALM.iter().map(|&i| targets[i]).collect();
    let (mut r, mut t) = kabsch(&palm_model, &palm_target);
    let mut theta = model.rest_articulation();
    const MU: f64 = 1e-8;
    // Residuals at (exp(w) r, t + dt, theta + dtheta): 63 position terms and n prior terms.
    let residuals = |r: &Matrix3<f64>, t: &Vector3<f64>, theta: &[f64]| -> DVector<f64> {
        let k = keypoints(model, theta, tips);
        let mut out = DVector::zeros(63 + n);
        for i in 0..21 {
            let d = r * k[i].coords + t - targets[i].coords;
            out.fixed_rows_mut::<3>(3 * i).copy_from(&d);
        }
        for (j, a) in theta.iter().enumerate() {
            out[63 + j] = MU.sqrt() * a;
        }
        out
    };
    let apply = |r: &Matrix3<f64>, t: &Vector3<f64>, theta: &[f64], x: &DVector<f64>| {
        let w = Vector3::new(x[0], x[1], x[2]);
        let r2 = Rotation3::from_scaled_axis(w).into_inner() * r;
        let t2 = t + Vector3::new(x[3], x[4], x[5]);
        let mut th: Vec<f64> = theta.iter().enumerate().map(|(j, a)| a + x[6 + j]).collect();
        model.clamp(&mut th);
        (r2, t2, th)
    };
    let mut f = residuals(&r, &t, &theta);
    let mut cost = f.norm_squared();
    let mut lambda = 1e-3;
    for _ in 0..200 {
        // Jacobian by central differences.
        let h = 1e-6;
        let mut jac = DMatrix::zeros(63 + n, 6 + n);
        for c in 0..6 + n {
            let mut x = DVector::zeros(6 + n);
            x[c] = h;
            let (r1, t1, th1) = apply(&r, &t, &theta, &x);
            x[c] = -h;
            let (r0, t0, th0) = apply(&r, &t, &theta, &x);
            let col = (residuals(&r1, &t1, &th1) - residuals(&r0, &t0, &th0)) / (2.0 * h);
            jac.set_column(c, &col);
        }
        let jt = jac.transpose();
        let jtj = &jt * &jac;
        let g = &jt * &f;
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj.clone();
            for c in 0..6 + n {
                a[(c, c)] += lambda * (jtj[(c, c)] + 1e-12);
            }
            let Some(step) = a.lu().solve(&(-&g)) else { break };
            let (r2, t2, th2) = apply(&r, &t, &theta, &step);
            let f2 = residuals(&r2, &t2, &th2);
            let c2 = f2.norm_squared();
            if c2 < cost {
                let gain = cost - c2;
                (r, t, theta, f, cost) = (r2, t2, th2, f2, c2);
                lambda = (lambda * 0.3).max(1e-12);
                improved = gain > 1e-16 * (1.0 + cost);
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let k = keypoints(model, &theta, tips);
    let errors = std::array::from_fn(|i| (r * k[i].coords + t - targets[i].coords).norm());
    Fit { placement: Placement::new(r, t), articulation: theta, errors }
}

/// A mean fit error above this (metres) means the keypoints are not the hand's as read.
pub const SUSPECT_ERROR: f64 = 0.010;

/// A mistake a capture is often written with, which a fit that goes wrong is checked against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mistake {
    /// The keypoints are of the other hand (mirrored, they fit much better).
    OtherSide,
    /// The keypoints are in this order, not the one the file says.
    Order(KeypointOrder),
    /// Two digits' keypoints are exchanged (thumb, index, middle, ring, pinky numbering).
    Digits(usize, usize),
}

impl std::fmt::Display for Mistake {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Mistake::OtherSide => write!(f, "wrong side? mirrored, they fit much better: give the other \"side\" (or --side)"),
            Mistake::Order(o) => write!(f, "wrong joint order? read in the {} order, they fit much better: set \"order\": \"{}\"", o.name(), o.name()),
            Mistake::Digits(a, b) => write!(
                f,
                "digits swapped? with the {} and {} keypoints exchanged, they fit much better: check the file's digit order",
                DIGITS[*a], DIGITS[*b]
            ),
        }
    }
}

const DIGITS: [&str; 5] = ["thumb", "index", "middle", "ring", "pinky"];

/// Each digit's keypoints in the `mano` order (thumb, index, middle, ring, pinky): three joints, then the tip.
const DIGIT_KEYPOINTS: [[usize; 4]; 5] =
    [[13, 14, 15, 16], [1, 2, 3, 17], [4, 5, 6, 18], [10, 11, 12, 19], [7, 8, 9, 20]];

/// The keypoints (`mano` order, as read in `order`) with `mistake` undone.
pub fn undo(mistake: Mistake, targets: &[Point3<f64>; 21], order: KeypointOrder) -> [Point3<f64>; 21] {
    match mistake {
        Mistake::OtherSide => targets.map(|p| Point3::new(-p.x, p.y, p.z)),
        Mistake::Order(other) => to_mano_order(&in_order(targets, order), other),
        Mistake::Digits(a, b) => {
            let mut out = *targets;
            for (&i, &j) in DIGIT_KEYPOINTS[a].iter().zip(&DIGIT_KEYPOINTS[b]) {
                out.swap(i, j);
            }
            out
        }
    }
}

/// The mistakes tried on a capture that fits badly: the other side, the other joint orders,
/// and each pair of digits exchanged.
pub fn candidate_mistakes(order: KeypointOrder) -> Vec<Mistake> {
    let mut out = vec![Mistake::OtherSide];
    out.extend(KeypointOrder::ALL.into_iter().filter(|&o| o != order).map(Mistake::Order));
    for a in 0..5 {
        out.extend((a + 1..5).map(|b| Mistake::Digits(a, b)));
    }
    out
}

/// What is done to the keypoints before a fit (normalising bones to the model's, or nothing).
pub type Prepare<'a> = dyn Fn(&[Point3<f64>; 21]) -> [Point3<f64>; 21] + Sync + 'a;

/// The likeliest mistake behind a fit of mean error `error` (metres) to `targets` (`mano`
/// order, read in `order`): the one whose undoing fits best, if it fits at most half as far
/// off and under [`SUSPECT_ERROR`]; `prepare` turns keypoints into fit targets as the fit did
/// (its bone normalisation). The fits run in parallel; the answer does not depend on the thread
/// count (ties go to the earlier candidate).
pub fn likely_mistake(
    model: &HandModel,
    tips: &[usize; 5],
    targets: &[Point3<f64>; 21],
    order: KeypointOrder,
    error: f64,
    prepare: &Prepare<'_>,
) -> Option<(Mistake, f64)> {
    use rayon::prelude::*;
    let tried: Vec<(Mistake, f64)> = candidate_mistakes(order)
        .into_par_iter()
        .map(|m| (m, fit(model, tips, &prepare(&undo(m, targets, order))).mean_error()))
        .collect();
    tried
        .into_iter()
        .filter(|&(_, e)| e.is_finite())
        .reduce(|best, next| if next.1 < best.1 { next } else { best })
        .filter(|&(_, e)| e <= 0.5 * error && e < SUSPECT_ERROR)
}

/// The centre of the palm's keypoints (the wrist and the five digits' roots).
pub fn palm_centre(keypoints: &[Point3<f64>; 21]) -> Point3<f64> {
    Point3::from(PALM.iter().map(|&i| keypoints[i].coords).sum::<Vector3<f64>>() / PALM.len() as f64)
}

/// How far (0 to 1) the keypoints are from lying on a line: the second largest of their spreads
/// along the principal axes over the largest. A hand's are well above 0.1.
pub fn flatness_ratio(targets: &[Point3<f64>; 21]) -> f64 {
    let mean = targets.iter().map(|p| p.coords).sum::<Vector3<f64>>() / 21.0;
    let mut cov = Matrix3::zeros();
    for p in targets {
        let d = p.coords - mean;
        cov += d * d.transpose();
    }
    let mut values: Vec<f64> = cov.symmetric_eigenvalues().iter().map(|v| v.max(0.0).sqrt()).collect();
    values.sort_by(|a, b| b.total_cmp(a));
    if values[0] > 0.0 {
        values[1] / values[0]
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::keypoints::tip_vertices;

    #[test]
    fn recovers_a_known_pose_of_the_builtin_hand() {
        let hand = crate::hand::builtin::builtin_hand();
        let tips = tip_vertices(&hand);
        let mut theta = hand.rest_articulation();
        for (k, d) in hand.dofs.iter().enumerate() {
            theta[k] = d.lower + (d.upper - d.lower) * (0.3 + 0.4 * ((k as f64 * 0.7).sin() * 0.5 + 0.5));
        }
        let r = Rotation3::from_euler_angles(0.4, -1.1, 2.0).into_inner();
        let t = Vector3::new(0.3, -0.2, 0.5);
        let k = keypoints(&hand, &theta, &tips);
        let targets = k.map(|p| Point3::from(r * p.coords + t));
        let fit = fit(&hand, &tips, &targets);
        assert!(fit.mean_error() < 1e-4, "mean {} max {}", fit.mean_error(), fit.max_error());
        let ratios = bone_ratios(&hand, &tips, &targets);
        // Joints are rigid on their bones; a tip is a skinned vertex, which the pose moves a little.
        assert!(ratios[..16].iter().all(|x| (x - 1.0).abs() < 1e-9), "{ratios:?}");
        assert!(ratios[16..].iter().all(|x| (x - 1.0).abs() < 0.08), "{ratios:?}");
        // Scaled by 1.1, normalised back: the same fit.
        let big = targets.map(|p| Point3::from(p.coords * 1.1));
        let normalised = normalise_bones(&hand, &tips, &big);
        let refit = super::fit(&hand, &tips, &normalised);
        assert!(refit.mean_error() < 1e-3, "{}", refit.mean_error());
    }

    /// The builtin hand's keypoints in a bent pose, turned and moved (`mano` order).
    fn captured() -> (crate::hand::HandModel, [usize; 5], [Point3<f64>; 21]) {
        let hand = crate::hand::builtin::builtin_hand();
        let tips = tip_vertices(&hand);
        let mut theta = hand.rest_articulation();
        for (k, d) in hand.dofs.iter().enumerate() {
            theta[k] = d.lower + (d.upper - d.lower) * (0.3 + 0.2 * ((k as f64 * 1.3).cos() * 0.5 + 0.5));
        }
        let r = Rotation3::from_euler_angles(-0.3, 0.8, 1.4).into_inner();
        let k = keypoints(&hand, &theta, &tips);
        (hand, tips, k.map(|p| Point3::from(r * p.coords + Vector3::new(0.1, 0.05, -0.2))))
    }

    #[test]
    fn each_mistake_is_found_by_undoing_it() {
        let (hand, tips, good) = captured();
        let same = |t: &[Point3<f64>; 21]| *t;
        assert!(fit(&hand, &tips, &good).mean_error() < 1e-3);
        let order = KeypointOrder::Mano;
        for mistake in [Mistake::OtherSide, Mistake::Order(KeypointOrder::Openpose), Mistake::Digits(1, 3)] {
            // The mistake made: each is its own inverse but the order, undone the other way.
            let made = match mistake {
                Mistake::Order(o) => to_mano_order(&in_order(&good, o), order),
                m => undo(m, &good, order),
            };
            let error = fit(&hand, &tips, &made).mean_error();
            assert!(error > SUSPECT_ERROR, "{mistake:?}: {error}");
            let (found, e) = likely_mistake(&hand, &tips, &made, order, error, &same).expect("found");
            assert_eq!(found, mistake, "{mistake:?} fits at {e}, not {found:?}");
            assert!(e < 1e-3, "{e}");
        }
        // A good capture with noise has no likelier mistake than none.
        let noisy: [Point3<f64>; 21] =
            std::array::from_fn(|i| good[i] + Vector3::new(0.0, 0.004 * (i as f64).sin(), 0.0));
        let error = fit(&hand, &tips, &noisy).mean_error();
        assert_eq!(likely_mistake(&hand, &tips, &noisy, order, error, &same), None);
        assert!(flatness_ratio(&good) > 0.1, "{}", flatness_ratio(&good));
        let line: [Point3<f64>; 21] = std::array::from_fn(|i| Point3::new(0.01 * i as f64, 0.0, 0.0));
        assert!(flatness_ratio(&line) < 1e-9);
        assert_eq!(candidate_mistakes(order).len(), 12);
    }
}
