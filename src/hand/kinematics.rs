//! Forward kinematics and linear-blend skinning (LBS) of a [`HandModel`], with exact gradients.
//!
//! Joint j's local rotation is the product of its dofs' rotations, R_j = Rot(a_1, t_1) Rot(a_2,
//! t_2) ..., about its rest pivot o_j; its frame is G_j(x) = G_parent(o_j) + rot_j (x - o_j) with
//! rot_j = rot_parent R_j. A dof with its own rest pivot q turns about q instead: the frame so far
//! becomes G(q + Rot(a, t) (x - q)), and the dofs after it turn about their pivots as that frame
//! carries them. A vertex is v = sum_i w_i G_i(x) (LBS).
//!
//! Gradient: turning dof k (joint j) moves every point carried by j or its descendants by
//! omega_k x (y - c_k), with omega_k the dof's axis in the posed frame and c_k its posed pivot
//! (G_parent(o_j) unless it has its own). So for a loss with vertex gradients g_v,
//! dL/dt_k = omega_k . sum_v sum_{i below j} w_i (G_i(x_v) - c_k) x g_v, which one pass over the
//! vertices accumulates for all joints at once.

pub use super::frames::Frames;
use super::{HandModel, PARENTS};
use crate::geometry::{Point3, Vector3};
use nalgebra::{Matrix3, Rotation3, Unit};

/// The frames at an articulation (one angle per dof, radians; for MANO, PCA coefficients).
pub fn frames(model: &HandModel, articulation: &[f64]) -> Frames {
    if let super::PoseSpace::Mano(rig) = &model.pose_space {
        return rig.frames(articulation);
    }
    let mut f = Frames {
        rotation: [Matrix3::identity(); 16],
        translation: [Vector3::zeros(); 16],
        pivot: model.joints,
        axis: vec![Vector3::zeros(); model.dofs.len()],
        dof_pivot: vec![Point3::origin(); model.dofs.len()],
        mano: None,
    };
    for (j, parent) in PARENTS.iter().enumerate() {
        let (parent_rot, parent_t, mut pivot) = match *parent {
            Some(p) => (f.rotation[p], f.translation[p], f.apply(p, &model.joints[j])),
            None => (Matrix3::identity(), Vector3::zeros(), model.joints[j]),
        };
        let mut rot = parent_rot;
        // The frame so far, x -> rot x + t, kept only once a dof turns about its own pivot
        // (the common case, every dof about o_j, stays the plain product above).
        let mut own: Option<Vector3<f64>> = None;
        for (k, dof) in model.dofs.iter().enumerate().filter(|(_, d)| d.joint == j) {
            f.axis[k] = rot * dof.axis;
            let angle = articulation.get(k).copied().unwrap_or(0.0);
            let turn = Rotation3::from_axis_angle(&Unit::new_unchecked(dof.axis), angle).into_inner();
            let q = dof.pivot.unwrap_or(model.joints[j]);
            let c = match (own, dof.pivot) {
                (None, None) => pivot,
                (None, Some(_)) => Point3::from(parent_rot * q.coords + parent_t),
                (Some(t), _) => Point3::from(rot * q.coords + t),
            };
            f.dof_pivot[k] = c;
            rot *= turn;
            if own.is_some() || dof.pivot.is_some() {
                own = Some(c.coords - rot * q.coords);
            }
        }
        if let Some(t) = own {
            pivot = Point3::from(rot * model.joints[j].coords + t);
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
    if model.mano_rig().is_some_and(|m| m.mirrored) {
        p.x = -p.x;
    }
    Point3::from(p)
}
/// dL/d(articulation) from dL/d(vertex) (`gradient[v]`, model coordinates).
pub fn articulation_gradient(model: &HandModel, frames: &Frames, gradient: &[Vector3<f64>]) -> Vec<f64> {
    if let super::PoseSpace::Mano(rig) = &model.pose_space {
        return rig.gradient(model, frames, gradient);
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
        .map(|(k, d)| frames.axis[k].dot(&(a[d.joint] - frames.dof_pivot[k].coords.cross(&b[d.joint]))))
        .collect()
}

/// A hand's mesh at an articulation, placed in the world.
pub fn posed_mesh(
    model: &HandModel,
    placement: &crate::geometry::pose::Placement,
    articulation: &[f64],
) -> crate::mesh::Mesh {
    let v = skin(model, &frames(model, articulation));
    crate::mesh::Mesh::new(v.iter().map(|p| placement.apply(p)).collect(), model.rest.triangles.clone())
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
