//! RINA's settings (paper section 3.2, the rigid step): a demo file's `[rina]`.

/// RINA's settings, with their defaults (the paper gives the restart count and the
/// initialisation; the rest is ours).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RinaSettings {
    /// Random initialisations (paper: 10).
    pub restarts: usize,
    /// Adam iterations per restart.
    pub iterations: usize,
    /// Initial learning rates: radians per step for the rotation, metres for the translation.
    pub lr_rotation: f64,
    pub lr_translation: f64,
    /// The learning rates decay (cosine) to this fraction at the last iteration.
    pub lr_final_fraction: f64,
    /// Standard deviation (metres) of each initial translation component. The paper writes
    /// N(0, 0.01); we read 0.01 as the standard deviation (1 cm), see docs/method.md.
    pub translation_std: f64,
    /// Stop a restart when its best objective has not improved by `min_improvement`
    /// (relative) for `patience` iterations.
    pub patience: usize,
    pub min_improvement: f64,
    /// How the restarts' rotations are drawn: `spread` (default: evenly spread over SO(3), one
    /// random offset for all, each still uniform on SO(3)) or `independent` (i.i.d. uniform).
    pub init: RotationInit,
    /// Beyond the paper: score this many rotations (spread over SO(3)) by L_ITF at the
    /// centroid-aligned position, and start the restarts from the best ones. 0 follows the paper
    /// exactly (every restart from its own uniform rotation).
    pub screen: usize,
    /// ITF points used for screening (an even stride over the ITF).
    pub screen_points: usize,
    /// The best 3 x `restarts` screened rotations are refined by this many iterations (L_ITF on
    /// the screening points) and ranked again.
    pub screen_iterations: usize,
    /// Restarts advance together in rounds of this many iterations.
    pub round: usize,
    /// After `prune_after` iterations, a restart whose best objective is above `prune_ratio`
    /// times the best restart's stops (0 disables pruning: every restart runs to the end).
    pub prune_ratio: f64,
    pub prune_after: usize,
    /// After `prune_after` iterations, a restart within this distance (metres) and angle
    /// (degrees) of a better running restart stops: they have converged to the same pose
    /// (0 disables merging).
    pub merge_translation: f64,
    pub merge_rotation_deg: f64,
    /// After `prune_after` iterations, a restart whose ITF distances d(T p, O_t) are within this
    /// RMS (metres) of a better running restart's stops too: the two describe the same
    /// interaction, even where their poses differ by a symmetry of the target (a can turned
    /// about its axis). 0 disables it.
    pub merge_itf_rms: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RotationInit {
    Spread,
    Independent,
}

impl Default for RinaSettings {
    fn default() -> Self {
        Self {
            restarts: 10,
            iterations: 80,
            lr_rotation: 0.08,
            lr_translation: 0.008,
            lr_final_fraction: 0.01,
            translation_std: 0.01,
            patience: 20,
            min_improvement: 1e-5,
            init: RotationInit::Spread,
            screen: 192,
            screen_points: 64,
            screen_iterations: 15,
            round: 10,
            prune_ratio: 2.0,
            prune_after: 20,
            merge_translation: 0.001,
            merge_rotation_deg: 1.0,
            merge_itf_rms: 0.0005,
        }
    }
}
