//! DINA's settings (paper section 3.2, the deformable step): a demo file's `[dina]`.

/// DINA's settings and their defaults (the paper gives none).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DinaSettings {
    /// Adam iterations.
    pub iterations: usize,
    /// Initial learning rates: radians per step (global rotation, joint angles), metres.
    pub lr_rotation: f64,
    pub lr_translation: f64,
    pub lr_articulation: f64,
    /// The rates decay (cosine) to this fraction at the last iteration.
    pub lr_final_fraction: f64,
    /// Stop when the best objective has not improved by `min_improvement` (relative) for
    /// `patience` iterations.
    pub patience: usize,
    pub min_improvement: f64,
    /// Weight of sum (theta - theta_demo)^2 (radians squared) added to the objective. 0, as the
    /// paper, which argues the two-step optimisation replaces such a regulariser (Figure 4).
    pub regulariser: f64,
    /// Beyond the paper: DINA runs from this many distinct RINA results (the best first; fewer
    /// when RINA found fewer) and keeps the lowest final objective. 1 is the paper's method.
    pub starts: usize,
}

impl Default for DinaSettings {
    fn default() -> Self {
        Self {
            iterations: 400,
            lr_rotation: 0.01,
            lr_translation: 0.001,
            lr_articulation: 0.04,
            lr_final_fraction: 0.05,
            patience: 40,
            min_improvement: 1e-3,
            regulariser: 0.0,
            starts: 1,
        }
    }
}
