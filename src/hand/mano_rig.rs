//! MANO's pose space (Romero et al. 2017) at fixed shape: the PCA map from coefficients to the 15
//! finger joints' axis-angles, the kinematic chain about the shaped joints, the pose blend shapes,
//! and the exact gradient back through all three. Kinematics calls it for a MANO hand instead of
//! the joint-angle chain.

use super::frames::{Frames, ManoFrames};
use super::{HandModel, PARENTS};
use crate::geometry::{Point3, Vector3};
use nalgebra::{Matrix3, Rotation3};

/// What kinematics needs of a MANO hand at fixed betas: the shaped template and joints, the
/// blend shapes, and the PCA basis of the pose space.
#[derive(Clone, Debug)]
pub struct ManoRig {
    pub shaped: Vec<[f64; 3]>,
    pub joints: [[f64; 3]; 16],
    pub posedirs: Vec<f64>,
    pub components: Vec<Vec<f64>>,
    pub mean: Vec<f64>,
    /// x -> -x for a mirrored rig.
    pub mirrored: bool,
}

/// Limits of the PCA coefficients (the components carry the pose variance).
pub const PCA_LIMIT: f64 = 4.0;

/// Default number of PCA components in the pose space (the paper and ContactOpt use 6 to 45).
pub const DEFAULT_COMPONENTS: usize = 15;

impl ManoRig {
    pub fn mirrored(&self) -> Self {
        Self { mirrored: !self.mirrored, ..self.clone() }
    }

    /// MANO's frames: finger axis-angles from the PCA coefficients, rotations, the kinematic chain
    /// about the shaped joints, and the pose blend shapes.
    /// The 15 finger joints' axis-angles (45 numbers): hands_mean + sum_k c_k components[k].
    pub fn axis_angles(&self, coefficients: &[f64]) -> Vec<f64> {
        let mut pose = self.mean.clone();
        for (c, comp) in coefficients.iter().zip(&self.components) {
            for (p, x) in pose.iter_mut().zip(comp) {
                *p += c * x;
            }
        }
        pose
    }

    /// MANO's frames at PCA `coefficients`.
    pub fn frames(&self, coefficients: &[f64]) -> Frames {
        let rig = self;
        let pose = self.axis_angles(coefficients);
        let mut aa = [Vector3::zeros(); 16];
        let mut local = [Matrix3::identity(); 16];
        for j in 1..16 {
            aa[j] = Vector3::new(pose[3 * (j - 1)], pose[3 * (j - 1) + 1], pose[3 * (j - 1) + 2]);
            local[j] = Rotation3::from_scaled_axis(aa[j]).into_inner();
        }
        let joint = |j: usize| Vector3::from(rig.joints[j]);
        let mut rotation = [Matrix3::identity(); 16];
        let mut origin = [Vector3::zeros(); 16];
        for j in 0..16 {
            match PARENTS[j] {
                None => origin[j] = joint(0),
                Some(p) => {
                    rotation[j] = rotation[p] * local[j];
                    origin[j] = rotation[p] * (joint(j) - joint(p)) + origin[p];
                }
            }
        }
        let deltas: Vec<Matrix3<f64>> = (0..16).map(|j| local[j] - Matrix3::identity()).collect();
        let base = rig
            .shaped
            .iter()
            .enumerate()
            .map(|(v, x)| {
                let mut p = Vector3::from(*x);
                for c in 0..3 {
                    let row = &rig.posedirs[(v * 3 + c) * 135..][..135];
                    let mut sum = 0.0;
                    for j in 1..16 {
                        for m in 0..9 {
                            sum += row[9 * (j - 1) + m] * deltas[j][(m / 3, m % 3)];
                        }
                    }
                    p[c] += sum;
                }
                Point3::from(p)
            })
            .collect();
        Frames {
            rotation,
            translation: std::array::from_fn(|j| origin[j] - rotation[j] * joint(j)),
            pivot: origin.map(Point3::from),
            axis: Vec::new(),
            dof_pivot: Vec::new(),
            mano: Some(ManoFrames { aa, local, base }),
        }
    }

    /// dL/d(PCA coefficients) for a MANO hand: the skinning part as for joint angles (component i
    /// of joint j's axis-angle turns it about rot_parent J_l(aa_j) e_i), plus the pose blend
    /// shapes' part (posedirs . d vec(R_j - I)), then through the linear PCA map.
    pub fn gradient(&self, model: &HandModel, frames: &Frames, gradient: &[Vector3<f64>]) -> Vec<f64> {
        let rig = self;
        let Some(mf) = &frames.mano else { return vec![0.0; model.dofs.len()] };
        let mut a = [Vector3::zeros(); 16];
        let mut b = [Vector3::zeros(); 16];
        let mut blend = vec![0.0; 135];
        for (v, g) in gradient.iter().enumerate() {
            let mut g = *g;
            if rig.mirrored {
                g.x = -g.x;
            }
            if g == Vector3::zeros() {
                continue;
            }
            let x = &mf.base[v];
            let mut lin = Matrix3::zeros();
            for (i, w) in model.skin.influences(v) {
                let y = w * frames.apply(i, x).coords;
                lin += frames.rotation[i] * w;
                let (yg, wg) = (y.cross(&g), w * g);
                let mut j = Some(i);
                while let Some(k) = j {
                    a[k] += yg;
                    b[k] += wg;
                    j = PARENTS[k];
                }
            }
            // The blend offset o enters as v = sum_i w_i (rot_i (x0 + o) + t_i): dL/do = lin^T g.
            let go = lin.transpose() * g;
            for c in 0..3 {
                let row = &rig.posedirs[(v * 3 + c) * 135..][..135];
                for (acc, r) in blend.iter_mut().zip(row) {
                    *acc += r * go[c];
                }
            }
        }
        let mut daa = vec![0.0; 45];
        for j in 1..16 {
            let parent_rot = PARENTS[j].map_or(Matrix3::identity(), |p| frames.rotation[p]);
            let jl = left_jacobian(&mf.aa[j]);
            let torque = a[j] - frames.pivot[j].coords.cross(&b[j]);
            for i in 0..3 {
                let local_axis: Vector3<f64> = jl.column(i).into_owned();
                let mut g = (parent_rot * local_axis).dot(&torque);
                let dr = local_axis.cross_matrix() * mf.local[j];
                for m in 0..9 {
                    g += blend[9 * (j - 1) + m] * dr[(m / 3, m % 3)];
                }
                daa[3 * (j - 1) + i] = g;
            }
        }
        rig.components.iter().map(|comp| comp.iter().zip(&daa).map(|(c, d)| c * d).sum()).collect()
    }
}

/// The left Jacobian of SO(3) at phi: d exp(phi) = [J_l(phi) d phi]_x exp(phi).
fn left_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let t = phi.norm();
    let k = phi.cross_matrix();
    if t < 1e-8 {
        return Matrix3::identity() + k * 0.5;
    }
    Matrix3::identity() + k * ((1.0 - t.cos()) / (t * t)) + k * k * ((t - t.sin()) / (t * t * t))
}
