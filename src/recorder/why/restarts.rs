//! Restarts side by side: at RINA's result, every restart's final pose of the anchor on its own
//! copy of the target, the copies in a grid in restart order, each anchor coloured by its final
//! loss on one scale (the chosen one opaque, the others see-through), each restart in its own
//! entity (`restarts/restart_K`) labelled with its number and final loss (the event log says
//! how each one stopped).

use crate::colormap::ColorScale;
use crate::geometry::bounding_box;
use crate::mesh::Mesh;
use crate::optimise::RestartResult;
use crate::recorder::scene::{mesh_message, SOURCE_COLOR};
use crate::recorder::{paths, Message};

/// The see-through anchors' alpha.
const SEE_THROUGH: u8 = 140;
const IDENTITY: [[f32; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Where restart `k` of `n` sits: a grid of ceil(sqrt(n)) columns, `spacing` apart, in the x-y
/// plane (row 0 at the top).
pub fn offset(k: usize, n: usize, spacing: f64) -> [f64; 3] {
    let columns = (n as f64).sqrt().ceil().max(1.0) as usize;
    [(k % columns) as f64 * spacing, -((k / columns) as f64) * spacing, 0.0]
}

/// The grid's spacing for a target of bounding-box diagonal `size`.
pub fn spacing(size: f64) -> f64 {
    2.2 * size.max(1e-3)
}

/// A camera above the grid of `n` restarts (targets within `bounds`), looking down -z with +y
/// up, far enough to see every copy.
pub fn eye(n: usize, bounds: (crate::geometry::Point3<f64>, crate::geometry::Point3<f64>)) -> crate::recorder::Eye {
    let (lo, hi) = bounds;
    let step = spacing((hi - lo).norm());
    let (first, last) = (offset(0, n, step), offset(n.saturating_sub(1), n, step));
    let columns = (n as f64).sqrt().ceil().max(1.0);
    let centre = [
        0.5 * (lo.x + hi.x) + 0.5 * (columns - 1.0) * step,
        0.5 * (lo.y + hi.y) + 0.5 * (first[1] + last[1]),
        0.5 * (lo.z + hi.z),
    ];
    let extent = columns * step;
    crate::recorder::Eye {
        position: [centre[0], centre[1] - 0.3 * extent, centre[2] + 1.3 * extent].map(|v| v as f32),
        target: centre.map(|v| v as f32),
        up: [0.0, 1.0, 0.0],
    }
}

/// The scene, for the caller's clock: per restart that ran, its copy of the target, the anchor
/// under its pose, and a label above.
pub fn scene(anchor: &Mesh, target: &Mesh, restarts: &[RestartResult], chosen: usize, radius: f32) -> Vec<Message> {
    let ran: Vec<&RestartResult> = restarts.iter().filter(|r| !r.never_ran() && r.terms.total.is_finite()).collect();
    let (lo, hi) =
        ran.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), r| (l.min(r.terms.total), h.max(r.terms.total)));
    let scale = ColorScale::new("final loss", "", lo, hi);
    let (tlo, thi) = bounding_box(&target.vertices).unwrap_or_default();
    let size = (thi - tlo).norm().max(1e-3);
    let mut out = Vec::new();
    for r in ran {
        let entity = paths::restart_pose(r.restart);
        let at = offset(r.restart, restarts.len(), spacing(size));
        out.push(Message::Transform { entity: entity.clone(), rotation: IDENTITY, translation: at.map(|v| v as f32) });
        out.push(mesh_message(&format!("{entity}/target"), target, SOURCE_COLOR));
        let [cr, cg, cb] = scale.color(r.terms.total);
        let alpha = if r.restart == chosen { 255 } else { SEE_THROUGH };
        let m = r.pose.matrix();
        let rotation = [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)] as f32));
        let translation = [m[(0, 3)] as f32, m[(1, 3)] as f32, m[(2, 3)] as f32];
        out.push(Message::Transform { entity: format!("{entity}/pose"), rotation, translation });
        out.push(mesh_message(&format!("{entity}/pose/anchor"), anchor, [cr, cg, cb, alpha]));
        let mark = if r.restart == chosen { " chosen" } else { "" };
        let top = [0.5 * (tlo.x + thi.x), thi.y + 0.15 * size, thi.z];
        out.push(Message::Labels {
            entity: format!("{entity}/loss"),
            positions: vec![top.map(|v| v as f32)],
            labels: vec![format!("{}: {:.4}{mark}", r.restart, r.terms.total)],
            color: [cr, cg, cb],
            radius,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn restarts_sit_on_a_grid_without_sharing_a_place() {
        let n = 10;
        let places: Vec<[f64; 3]> = (0..n).map(|k| super::offset(k, n, 2.0)).collect();
        for i in 0..n {
            for j in 0..i {
                let d = (0..3).map(|a| (places[i][a] - places[j][a]).powi(2)).sum::<f64>().sqrt();
                assert!(d >= 2.0 - 1e-12, "restarts {i} and {j} are {d} apart");
            }
        }
        assert_eq!(places[4], [0.0, -2.0, 0.0], "four columns for ten restarts");
    }
}
