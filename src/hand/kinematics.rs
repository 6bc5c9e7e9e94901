//! Forward kinematics and linear-blend skinning (LBS) of a [`HandModel`], with exact gradients.
//!
//! Joint j's local rotation is the product of its dofs' rotations, R_j = Rot(a_1, t_1) Rot(a_2,
//! t_2) ..., about its rest pivot o_j; its frame is G_j(x) = G_parent(o_j) + rot_j (x - o_j) with
//! rot_j = rot_parent R_j. A vertex is v = sum_i w_i G_i(x) (LBS).
//!
//! Gradient: turning dof k (joint j) moves every point carried by j or its descendants by
//! omega_k x (y - c_j), with omega_k the dof's axis in the posed frame and c_j = G_parent(o_j) the
//! posed pivot. So for a loss with vertex gradients g_v,
//! dL/dt_k = omega_k . sum_v sum_{i below j} w_i (G_i(x_v) - c_j) x g_v, which one pass over the
//! vertices accumulates for all joints at once.

use super::mano::ManoRig;
use super::{HandModel, PARENTS};
use crate::geometry::{Point3, Vector3};
use nalgebra::{Matrix3, Rotation3, Unit};

/// The posed frames of all joints, and the posed axes of all dofs.
#[derive(Clone, Debug)]
pub struct Frames {
    pub rotation: [Matrix3<f64>; 16],
    pub translation: [Vector3<f64>; 16],
    /// Posed pivot of each joint, G_parent(o_j).
    pub pivot: [Point3<f64>; 16],
    /// Posed axis of each dof.
    pub axis: Vec<Vector3<f64>>,
    /// A MANO hand's per-joint rotations and its posed template (blend shapes applied).
    pub mano: Option<ManoFrames>,
}

/// MANO's part of [`Frames`].
#[derive(Clone, Debug)]
pub struct ManoFrames {
    /// Axis-angle and rotation of each joint relative to its parent.
    pub aa: [Vector3<f64>; 16],
    pub local: [Matrix3<f64>; 16],
    /// v_shaped + posedirs . pose feature, in MANO's own frame.
    pub base: Vec<Point3<f64>>,
}

impl Frames {
    /// G_j(x).
    pub fn apply(&self, j: usize, x: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rotation[j] * x.coords + self.translation[j])
    }
}

/// The frames at an articulation (one angle per dof, radians; for MANO, PCA coefficients).
pub fn frames(model: &HandModel, articulation: &[f64]) -> Frames {
    if let Some(rig) = &model.mano {
        return mano_frames(rig, articulation);
    }
    let mut f = Frames {
        rotation: [Matrix3::identity(); 16],
        translation: [Vector3::zeros(); 16],
        pivot: model.joints,
        axis: vec![Vector3::zeros(); model.dofs.len()],
        mano: None,
    };
    for (j, parent) in PARENTS.iter().enumerate() {
        let (parent_rot, pivot) = match *parent {
            Some(p) => (f.rotation[p], f.apply(p, &model.joints[j])),
            None => (Matrix3::identity(), model.joints[j]),
        };
        let mut rot = parent_rot;
        for (k, dof) in model.dofs.iter().enumerate().filter(|(_, d)| d.joint == j) {
            f.axis[k] = rot * dof.axis;
            let angle = articulation.get(k).copied().unwrap_or(0.0);
            rot *= Rotation3::from_axis_angle(&Unit::new_unchecked(dof.axis), angle).matrix();
        }
        f.rotation[j] = rot;
        f.translation[j] = pivot.coords - rot * model.joints[j].coords;
        f.pivot[j] = pivot;
    }
    f
}

/// The skinned vertices, v = sum_i w_i G_i(x).
pub fn skin(model: &HandModel, frames: &Frames) -> Vec<Point3<f64>> {
    let n = frames.mano.as_ref().map_or(model.rest.vertices.len(), |m| m.base.len());
    (0..n).map(|v| skin_vertex(model, frames, v)).collect()
}

/// Skinned vertex `v` alone.
pub fn skin_vertex(model: &HandModel, frames: &Frames, v: usize) -> Point3<f64> {
    let x = match &frames.mano {
        Some(m) => &m.base[v],
        None => &model.rest.vertices[v],
    };
    let mut p = Vector3::zeros();
    for (i, w) in model.skin.influences(v) {
        p += w * frames.apply(i, x).coords;
    }
    if model.mano.as_ref().is_some_and(|m| m.mirrored) {
        p.x = -p.x;
    }
    Point3::from(p)
}
/// MANO's frames: finger axis-angles from the PCA coefficients, rotations, the kinematic chain
/// about the shaped joints, and the pose blend shapes.
fn mano_frames(rig: &ManoRig, coefficients: &[f64]) -> Frames {
    let mut pose = rig.mean.clone();
    for (c, comp) in coefficients.iter().zip(&rig.components) {
        for (p, x) in pose.iter_mut().zip(comp) {
            *p += c * x;
        }
    }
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
        mano: Some(ManoFrames { aa, local, base }),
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

/// dL/d(PCA coefficients) for a MANO hand: the skinning part as for joint angles (component i
/// of joint j's axis-angle turns it about rot_parent J_l(aa_j) e_i), plus the pose blend
/// shapes' part (posedirs . d vec(R_j - I)), then through the linear PCA map.
fn mano_gradient(model: &HandModel, rig: &ManoRig, frames: &Frames, gradient: &[Vector3<f64>]) -> Vec<f64> {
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

/// dL/d(articulation) from dL/d(vertex) (`gradient[v]`, model coordinates).
pub fn articulation_gradient(model: &HandModel, frames: &Frames, gradient: &[Vector3<f64>]) -> Vec<f64> {
    if let Some(rig) = &model.mano {
        return mano_gradient(model, rig, frames, gradient);
    }
    // Per joint j: A_j = sum of y x g and B_j = sum of w g over the points y carried by j.
    let mut a = [Vector3::zeros(); 16];
    let mut b = [Vector3::zeros(); 16];
    for (v, g) in gradient.iter().enumerate() {
        if *g == Vector3::zeros() {
            continue;
        }
        let x = &model.rest.vertices[v];
        for (i, w) in model.skin.influences(v) {
            let y = w * frames.apply(i, x).coords;
            let (yg, wg) = (y.cross(g), w * g);
            let mut j = Some(i);
            while let Some(k) = j {
                a[k] += yg;
                b[k] += wg;
                j = PARENTS[k];
            }
        }
    }
    model
        .dofs
        .iter()
        .enumerate()
        .map(|(k, d)| frames.axis[k].dot(&(a[d.joint] - frames.pivot[d.joint].coords.cross(&b[d.joint]))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hand::builtin::builtin_hand;

    #[test]
    fn rest_articulation_is_the_rest_mesh() {
        let hand = builtin_hand();
        let v = skin(&hand, &frames(&hand, &hand.rest_articulation()));
        let err = v.iter().zip(&hand.rest.vertices).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(err < 1e-12, "{err}");
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let hand = builtin_hand();
        let theta: Vec<f64> =
            hand.dofs.iter().enumerate().map(|(k, d)| 0.5 * (d.lower + d.upper) + 0.01 * k as f64).collect();
        // A loss that weighs every vertex differently: L = sum_v c_v . v.
        let c: Vec<Vector3<f64>> = (0..hand.rest.vertices.len())
            .map(|v| Vector3::new((v as f64 * 0.37).sin(), (v as f64 * 0.11).cos(), 0.3))
            .collect();
        let loss =
            |t: &[f64]| -> f64 { skin(&hand, &frames(&hand, t)).iter().zip(&c).map(|(p, c)| p.coords.dot(c)).sum() };
        let g = articulation_gradient(&hand, &frames(&hand, &theta), &c);
        let h = 1e-6;
        for k in 0..theta.len() {
            let (mut up, mut down) = (theta.clone(), theta.clone());
            up[k] += h;
            down[k] -= h;
            let fd = (loss(&up) - loss(&down)) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-6 * (1.0 + fd.abs()), "dof {}: fd {fd} vs {}", hand.dofs[k].name, g[k]);
        }
    }
}
