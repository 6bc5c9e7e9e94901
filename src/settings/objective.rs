//! The objective's settings (paper section 3.2, Eqs. 2-4): a demo file's `[objective]`.

#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectiveConfig {
    #[serde(flatten)]
    pub weights: Weights,
    /// At most this many anchor vertices are tested for penetration (an even stride over the
    /// vertex list when the anchor has more).
    pub pen_anchor_points: usize,
    /// Target surface samples tested for being inside the anchor.
    pub pen_target_samples: usize,
    /// At most this many ITF points enter L_ITF (an even stride over the ITF when it is
    /// larger): the cost of the optimisation is linear in it.
    pub max_itf_points: usize,
    /// The same for DINA, which runs once where RINA runs many restarts, and so can afford a
    /// denser ITF.
    pub dina_max_itf_points: usize,
    /// DINA's L_ITF (a sum over its points, Eq. 2) scaled by RINA's point count over DINA's, so
    /// that its balance against L_PEN is RINA's: a denser sample of the same sum, not a heavier
    /// term. `false`: unscaled, DINA's L_ITF weighs (DINA's points / RINA's) times as much. No
    /// change when both take the same points (the paper preset: every ITF point).
    pub dina_itf_rescale: bool,
    /// DINA's L_ITF weighs each ITF point by 1 / (d_demo + `dina_itf_falloff`), normalised to a
    /// mean of 1 (`objective::itf_weights`): a millimetre of error at a point that touched the source
    /// counts more than at a point 5 cm away. 0 (the paper's Eq. 2, and the paper preset):
    /// every point alike. In metres.
    pub dina_itf_falloff: f64,
    /// DINA's L_PEN weight relative to RINA's (`pen`). Weighing the ITF points near contact
    /// more (`dina_itf_falloff`) pulls the hand onto the object harder; a firmer L_PEN keeps it
    /// from sinking in. 1 in the paper preset (Eq. 4: w_pen = 1).
    pub dina_pen_scale: f64,
}

impl Default for ObjectiveConfig {
    fn default() -> Self {
        Self {
            weights: Weights::default(),
            pen_anchor_points: 2000,
            pen_target_samples: 2000,
            max_itf_points: 200,
            dina_max_itf_points: 800,
            dina_itf_rescale: true,
            dina_itf_falloff: 0.002,
            dina_pen_scale: 2.0,
        }
    }
}

/// Weights of the terms. The paper: w_itf = w_pen = 1, lambda = 2 ("the normal of points on the
/// anchor object is more reliable").
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Weights {
    pub itf: f64,
    pub pen: f64,
    pub lambda: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self { itf: 1.0, pen: 1.0, lambda: 2.0 }
    }
}
