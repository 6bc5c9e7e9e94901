//! Rigid maps, T(p) = R (p - c) + t: a rotation R about a pivot c, then a translation t; one
//! type, [`Rigid`], for all of them. The anchor's poses ([`RigidPose`]) rotate about a fixed
//! pivot (the source centroid in the demo), so rotation and translation steps do not fight each
//! other.
//!
//! Rotations are updated on the left, R <- exp([delta]) R, with delta in world axes: no Euler
//! angles, no singularity, and an optimiser's state stays meaningful from one step to the next.

use nalgebra::{Matrix3, Matrix4, Point3, Rotation3, UnitQuaternion, Vector3};
use rand::Rng;

/// A rigid map T(p) = R (p - c) + t. `R` is how the rotation is held: a unit quaternion in the
/// optimisers' poses ([`RigidPose`]: it stays a rotation under their updates), a 3x3 matrix in
/// a placement read from a file ([`Placement`]: the file's rotation kept as written).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid<R> {
    pub rotation: R,
    pub translation: Vector3<f64>,
    pub pivot: Point3<f64>,
}

/// The anchor's pose as RINA and DINA optimise it.
pub type RigidPose = Rigid<UnitQuaternion<f64>>;

/// A rigid map x -> R x + t with R a matrix (the demo's placement of the hand model; pivot at
/// the origin).
pub type Placement = Rigid<Matrix3<f64>>;

impl<R: Copy + std::ops::Mul<Vector3<f64>, Output = Vector3<f64>>> Rigid<R> {
    /// T(p) = R (p - c) + t.
    pub fn apply(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rotation * (p - self.pivot) + self.translation)
    }
}

impl Placement {
    /// x -> `rotation` x + `translation`.
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self { rotation, translation, pivot: Point3::origin() }
    }
}

impl RigidPose {
    pub fn identity_about(pivot: Point3<f64>) -> Self {
        Self { rotation: UnitQuaternion::identity(), translation: pivot.coords, pivot }
    }

    /// T^-1(x) = R^T (x - t) + c.
    pub fn inverse_apply(&self, x: &Point3<f64>) -> Point3<f64> {
        self.pivot + self.rotation.inverse() * (x.coords - self.translation)
    }

    /// The same map as a 4x4 homogeneous matrix.
    pub fn matrix(&self) -> Matrix4<f64> {
        let r = self.rotation.to_rotation_matrix();
        let mut m = r.to_homogeneous();
        let t = self.translation - r * self.pivot.coords;
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&t);
        m
    }

    /// Applies a step: rotation `delta` (axis-angle, world axes) on the left, then `dt`.
    pub fn retract(&self, delta: &Vector3<f64>, dt: &Vector3<f64>) -> Self {
        Self {
            rotation: UnitQuaternion::from_scaled_axis(*delta) * self.rotation,
            translation: self.translation + dt,
            pivot: self.pivot,
        }
    }

    /// Angle (radians) of the rotation between two poses.
    pub fn rotation_error(&self, other: &RigidPose) -> f64 {
        self.rotation.angle_to(&other.rotation)
    }
}

/// A rotation uniform on SO(3) (Shoemake's method: a uniform unit quaternion).
pub fn uniform_rotation(rng: &mut impl Rng) -> UnitQuaternion<f64> {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let q = nalgebra::Quaternion::new(
        b * (tau * u3).cos(),
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
    );
    UnitQuaternion::from_quaternion(q)
}

/// `n` rotations spread evenly over SO(3) (a super-Fibonacci spiral of unit quaternions,
/// Alexa 2022), all turned by one random rotation `offset`. Each one alone is uniform on SO(3)
/// (a uniform rotation times a fixed one), but together they cover it far more evenly than
/// independent draws, so a few restarts rarely all miss the same basin.
pub fn spread_rotations(n: usize, offset: &UnitQuaternion<f64>) -> Vec<UnitQuaternion<f64>> {
    let phi = 2f64.sqrt();
    let psi = 1.533_751_168_755_204_3;
    (0..n)
        .map(|i| {
            let s = i as f64 + 0.5;
            let (r, big_r) = ((s / n as f64).sqrt(), (1.0 - s / n as f64).sqrt());
            let (alpha, beta) = (std::f64::consts::TAU * s / phi, std::f64::consts::TAU * s / psi);
            let q = nalgebra::Quaternion::new(big_r * beta.cos(), r * alpha.sin(), r * alpha.cos(), big_r * beta.sin());
            offset * UnitQuaternion::from_quaternion(q)
        })
        .collect()
}

/// A standard normal sample (Box-Muller).
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // in (0, 1], so the log is finite
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The rotation part of an affine matrix, when it is rigid (orthonormal, det +1, up to `tol`).
pub fn rigid_parts(m: &Matrix4<f64>, tol: f64) -> Option<(Rotation3<f64>, Vector3<f64>)> {
    let r = m.fixed_view::<3, 3>(0, 0).into_owned();
    if (r.transpose() * r - nalgebra::Matrix3::identity()).abs().max() > tol || r.determinant() < 0.0 {
        return None;
    }
    Some((Rotation3::from_matrix_unchecked(r), m.fixed_view::<3, 1>(0, 3).into_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn matrix_inverse_and_retract_agree() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let pose = RigidPose {
            rotation: uniform_rotation(&mut rng),
            translation: Vector3::new(0.1, -0.2, 0.3),
            pivot: Point3::new(1.0, 2.0, 3.0),
        };
        let p = Point3::new(0.3, 0.1, -0.4);
        assert!((pose.matrix().transform_point(&p) - pose.apply(&p)).norm() < 1e-12);
        assert!((pose.inverse_apply(&pose.apply(&p)) - p).norm() < 1e-12);
        let d = Vector3::new(1e-3, -2e-3, 5e-4);
        let moved = pose.retract(&d, &Vector3::zeros()).apply(&p);
        let predicted = pose.apply(&p) + d.cross(&(pose.rotation * (p - pose.pivot)));
        assert!((moved - predicted).norm() < 1e-5, "left perturbation moves q by delta x q");
    }

    #[test]
    fn spread_rotations_are_far_apart() {
        let rots = spread_rotations(10, &UnitQuaternion::identity());
        let min = (0..10)
            .flat_map(|i| (0..i).map(move |j| (i, j)))
            .map(|(i, j)| rots[i].angle_to(&rots[j]))
            .fold(f64::INFINITY, f64::min);
        // Ten independent uniform rotations are typically much closer (minimum around 30 deg).
        assert!(min.to_degrees() > 60.0, "closest pair {:.1} deg", min.to_degrees());
    }

    #[test]
    fn uniform_rotations_have_the_haar_mean_angle() {
        // For the Haar measure on SO(3), E[angle] = pi/2 + 2/pi.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let n = 20000;
        let mean: f64 = (0..n).map(|_| uniform_rotation(&mut rng).angle()).sum::<f64>() / n as f64;
        let expected = std::f64::consts::FRAC_PI_2 + 2.0 / std::f64::consts::PI;
        assert!((mean - expected).abs() < 0.02, "{mean} vs {expected}");
        let z: Vec<f64> = (0..n).map(|_| standard_normal(&mut rng)).collect();
        let var = z.iter().map(|x| x * x).sum::<f64>() / n as f64;
        assert!((var - 1.0).abs() < 0.03);
    }
}

/// Where RINA's restarts start from (paper section 3.2): the source's centroid in the demo (the
/// pivot the anchor turns about) is moved onto the target's centroid.
#[derive(Clone, Copy, Debug)]
pub struct CentroidFrame {
    pub source: Point3<f64>,
    pub target: Point3<f64>,
}
