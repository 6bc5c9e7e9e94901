//! Forces: each point's pull (L_ITF) and push (L_PEN) on the anchor, as an arrow along the
//! negative gradient of its own term ([`crate::objective::PointForce`]), in world coordinates,
//! one colour per term, at one scale for the whole run.

use crate::objective::{PointForce, Term};
use crate::recorder::{paths, Message};

pub const ITF_COLOR: [u8; 3] = [40, 190, 255];
pub const PEN_COLOR: [u8; 3] = [235, 50, 60];

/// Arrow length per unit of gradient: the largest single point's gradient (`largest`, the
/// biggest per-point weight of any term) is drawn `0.15` of the anchor's size long.
pub fn scale(anchor_size: f64, largest: f64) -> f64 {
    0.15 * anchor_size / largest.max(1e-12)
}

/// The arrows of one step: `world/forces/itf` and `world/forces/pen` (an empty set clears the
/// step before's).
pub fn arrows(forces: &[PointForce], scale: f64, radius: f32) -> [Message; 2] {
    let pick = |itf: bool| {
        let (mut origins, mut vectors) = (Vec::new(), Vec::new());
        for f in forces.iter().filter(|f| (f.term == Term::Itf) == itf) {
            let v = -f.gradient * scale;
            origins.push([f.at.x as f32, f.at.y as f32, f.at.z as f32]);
            vectors.push([v.x as f32, v.y as f32, v.z as f32]);
        }
        (origins, vectors)
    };
    let (itf_o, itf_v) = pick(true);
    let (pen_o, pen_v) = pick(false);
    [
        Message::Arrows { entity: paths::FORCES_ITF.into(), origins: itf_o, vectors: itf_v, color: ITF_COLOR, radius },
        Message::Arrows { entity: paths::FORCES_PEN.into(), origins: pen_o, vectors: pen_v, color: PEN_COLOR, radius },
    ]
}
