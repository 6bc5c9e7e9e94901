//! A run's result as a plain document (the JSON of `dina run --output`, the `result` document of
//! a recording): where the anchor went, every restart's loss terms, DINA's, the hand's final
//! parameters in its own terms, the scores and the timings.

use super::{Analogy, Outcome, Timings};
use crate::demo::{Anchor, HandSource};
use crate::evaluate::Scores;
use crate::geometry::transform::rows;
use crate::hand::parameters::{hand_parameters, HandParameters};
use crate::optimise::dina::ArticulatedResult;
use crate::optimise::RestartResult;
use serde::Serialize;

#[derive(Serialize)]
pub struct Report {
    pub dina_version: &'static str,
    pub demo: String,
    pub target: String,
    pub seed: u64,
    /// True when the run was interrupted: the results are the best reached until then.
    pub interrupted: bool,
    /// ITF points of the demo, and how many of them L_ITF uses.
    pub itf_size: usize,
    pub itf_used: usize,
    /// ITF points DINA's L_ITF uses (`objective.dina_max_itf_points`).
    pub dina_itf_used: usize,
    /// The anchor's final world transform after RINA (row-major 4x4): the demo anchor's
    /// transform composed with the rigid analogy T.
    pub anchor_transform: [[f64; 4]; 4],
    /// T itself: the rigid map applied to the anchor as placed in the demo.
    pub rigid_transform: [[f64; 4]; 4],
    pub chosen_restart: usize,
    pub restarts: Vec<RestartResult>,
    /// The hand at RINA's result (a hand anchor): the demo's articulation, RINA's placement.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rina_hand: Option<HandParameters>,
    /// The deformable step (hand anchors): its loss terms before and after, the final hand.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dina: Option<DinaReport>,
    /// The 21 hand keypoints (a hand anchor), world coordinates, metres, in both orders: of the
    /// demo's hand, RINA's and DINA's (see `dina::hand::keypoints`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub keypoints: Option<KeypointsReport>,
    /// The paper's metrics (section 4.1) of RINA's result and of DINA's, against the demo.
    pub scores: ScoresReport,
    pub timings_ms: TimingsReport,
}

#[derive(Serialize)]
pub struct DinaReport {
    #[serde(flatten)]
    pub result: ArticulatedResult,
    /// The hand model's final world placement (row-major 4x4): T composed with the demo's.
    pub hand_transform: [[f64; 4]; 4],
    /// Final joint angles, degrees, by dof name (a MANO hand's PCA coefficients as they are).
    pub pose_degrees: std::collections::BTreeMap<String, f64>,
    /// The final hand in its own terms (joint angles, or MANO's parameters).
    pub hand: HandParameters,
}

/// One hand's 21 keypoints in each order.
#[derive(Serialize)]
pub struct KeypointSet {
    pub mano: Vec<[f64; 3]>,
    pub openpose: Vec<[f64; 3]>,
}

#[derive(Serialize)]
pub struct KeypointsReport {
    pub demo: KeypointSet,
    pub rina: KeypointSet,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dina: Option<KeypointSet>,
}

/// The keypoints of `model` at `articulation` placed in the world by `world`.
fn keypoint_set(
    model: &crate::hand::HandModel,
    world: &crate::geometry::Matrix4<f64>,
    articulation: &[f64],
) -> KeypointSet {
    use crate::hand::keypoints::{in_order, keypoints, tip_vertices, KeypointOrder};
    let local = keypoints(model, articulation, &tip_vertices(model));
    let placed = local.map(|p| crate::geometry::transform::apply(world, &p));
    let list = |order| in_order(&placed, order).iter().map(|p| [p.x, p.y, p.z]).collect();
    KeypointSet { mano: list(KeypointOrder::Mano), openpose: list(KeypointOrder::Openpose) }
}

#[derive(Serialize)]
pub struct ScoresReport {
    pub rina: Option<Scores>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dina: Option<Scores>,
}

#[derive(Serialize)]
pub struct TimingsReport {
    #[serde(flatten)]
    pub phases: Timings,
    pub total: f64,
}

impl Report {
    /// `target` names the target; `total_ms` the whole run's wall-clock time.
    pub fn new(analogy: &Analogy, outcome: &Outcome, target: &str, interrupted: bool, total_ms: f64) -> Self {
        let demo = &analogy.demo;
        let best = outcome.rina.best();
        let t = best.pose.matrix();
        let betas: Vec<f64> = match &demo.anchor {
            Anchor::Hand(h) => match &h.hand {
                HandSource::Mano { betas, .. } => betas.clone(),
                _ => Vec::new(),
            },
            Anchor::Rigid(_) => Vec::new(),
        };
        let placement = *demo.anchor.transform();
        let rina_hand =
            analogy.hand.as_ref().map(|h| hand_parameters(&h.model, &betas, &(t * placement), &h.demo_articulation));
        let dina = match (&analogy.hand, &outcome.dina) {
            (Some(h), Some(d)) => {
                let world = d.pose.rigid.matrix() * placement;
                let hand = hand_parameters(&h.model, &betas, &world, &d.pose.articulation);
                let pose_degrees = h
                    .model
                    .dofs
                    .iter()
                    .zip(&d.pose.articulation)
                    .map(|(dof, a)| (dof.name.clone(), if dof.angular { a.to_degrees() } else { *a }))
                    .collect();
                Some(DinaReport { result: d.clone(), hand_transform: rows::of(&world), pose_degrees, hand })
            }
            _ => None,
        };
        let keypoints = analogy.hand.as_ref().map(|h| KeypointsReport {
            demo: keypoint_set(&h.model, &placement, &h.demo_articulation),
            rina: keypoint_set(&h.model, &(t * placement), &h.demo_articulation),
            dina: outcome
                .dina
                .as_ref()
                .map(|d| keypoint_set(&h.model, &(d.pose.rigid.matrix() * placement), &d.pose.articulation)),
        });
        Self {
            dina_version: env!("CARGO_PKG_VERSION"),
            demo: demo.path.display().to_string(),
            target: target.to_string(),
            seed: demo.interface.seed,
            interrupted,
            itf_size: analogy.setup.demo.itf.len(),
            itf_used: analogy.setup.itf_points().0.len(),
            dina_itf_used: analogy.setup.dina_itf_points().0.len(),
            anchor_transform: rows::of(&(t * placement)),
            rigid_transform: rows::of(&t),
            chosen_restart: outcome.rina.best,
            restarts: outcome.rina.restarts.clone(),
            rina_hand,
            dina,
            keypoints,
            scores: ScoresReport { rina: outcome.rina_scores, dina: outcome.dina_scores },
            timings_ms: TimingsReport { phases: outcome.timings, total: total_ms },
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}
