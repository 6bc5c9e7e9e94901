//! The range of every method setting a user can give (demo files, `SECTION.FIELD=VALUE`
//! overrides and variant specs, `dina run`'s flags), checked in one place ([`check`], through
//! [`super::Demo::check`]), and the memory the settings need ([`memory_needed`]), which the
//! command line compares with what the machine has before any work.
//!
//! The bounds are far beyond any useful value (the defaults are 10 restarts of 80 iterations, 400
//! DINA iterations, 5000 samples): they exist so that a typo or a hostile value is an error
//! naming the setting instead of an allocation that aborts, a loop that outlives its user, or a
//! hand placed at 1e307 m.

use super::Demo;

/// Samples per object of an IBS (`interface.samples`, `dina itf --samples`, `--ibs-samples`):
/// an IBS of twice this takes about 3 minutes and 24 GB.
pub const MAX_SAMPLES: usize = 10_000_000;
/// RINA's restarts (`rina.restarts`, `--restarts`) and DINA's starts (`dina.starts`).
pub const MAX_RESTARTS: usize = 10_000;
/// Iterations of RINA's restarts and of DINA (`rina.iterations`, `--iterations`,
/// `dina.iterations`), and RINA's rounds (`rina.round`).
pub const MAX_ITERATIONS: usize = 1_000_000;
/// Rotations screened before the restarts (`rina.screen`).
pub const MAX_SCREEN: usize = 100_000;
/// Iterations of the screened rotations' refinement (`rina.screen_iterations`).
pub const MAX_SCREEN_ITERATIONS: usize = 10_000;
/// Target surface samples tested for penetration (`objective.pen_target_samples`).
pub const MAX_PEN_TARGET_SAMPLES: usize = 1_000_000;
/// Settings that only cap a count the inputs decide (ITF points used, anchor vertices tested,
/// screening points) or a threshold in iterations (patience, `prune_after`): the paper preset's
/// "every point" is this value.
pub const MAX_CAP: usize = u32::MAX as usize;
/// Lengths, metres (learning rates per step, the translation noise, merge distances, DINA's
/// ITF fall-off): far beyond any object a hand holds.
pub const MAX_LENGTH: f64 = 10.0;
/// Weights and ratios (`objective.itf`, `pen`, `lambda`, `dina_pen_scale`, `dina.regulariser`,
/// `rina.prune_ratio`, the one-step variant's L1 weight).
pub const MAX_WEIGHT: f64 = 1e6;
/// Learning rates of angles, radians per step: a half turn.
pub const MAX_ANGLE_RATE: f64 = std::f64::consts::PI;

/// A method setting outside its range. Every message starts with the setting it names
/// ([`LimitError::setting`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LimitError {
    #[error("{setting} = {value}: must be at least {lo}")]
    TooSmall { setting: &'static str, value: usize, lo: usize },
    #[error("{setting} = {value}: at most {hi} (dina's bound for it)")]
    TooLarge { setting: &'static str, value: usize, hi: usize },
    /// A real setting: not finite, or outside `lo..=hi` (`lo` excluded when `open`). The value
    /// is shown as Rust's `Debug` writes it: 1e308 as written, not its 309 digits.
    #[error("{setting} = {value:?}: must be a number {} {lo} to {hi}", if *.open { "above" } else { "from" })]
    OutOfRange { setting: &'static str, value: f64, lo: f64, open: bool, hi: f64 },
    #[error("interface.samples = {samples}: {problem}")]
    Samples { samples: usize, problem: String },
    #[error("objective.itf and objective.pen are both 0: there is nothing to optimise")]
    NothingToOptimise,
    /// `rina.patience` or `dina.patience`.
    #[error("{0} = 0: must be at least 1 (0 would stop after one iteration)")]
    NoPatience(&'static str),
    #[error("rina.prune_ratio = {0}: 0 (no pruning) or at least 1 (below 1 the best restart prunes itself)")]
    PruneRatio(f64),
    /// `largest` is the setting that needs the most of the memory.
    #[error("{largest}: these settings need about {:.0} GB of memory, over dina's bound of {:.0} GB; lower {largest}", *.needed as f64 / 1e9, MAX_MEMORY as f64 / 1e9)]
    Memory { largest: &'static str, needed: u64 },
}

impl LimitError {
    /// The setting the message starts with, `table.key` (the first of two for
    /// [`LimitError::NothingToOptimise`]).
    pub fn setting(&self) -> &str {
        match self {
            Self::TooSmall { setting, .. } | Self::TooLarge { setting, .. } | Self::OutOfRange { setting, .. } => {
                setting
            }
            Self::Samples { .. } => "interface.samples",
            Self::NothingToOptimise => "objective.itf",
            Self::NoPatience(setting) => setting,
            Self::PruneRatio(_) => "rina.prune_ratio",
            Self::Memory { largest, .. } => largest,
        }
    }
}

/// A whole-number setting: `name = value` within `lo..=hi`.
fn count(setting: &'static str, value: usize, lo: usize, hi: usize) -> Result<(), LimitError> {
    if value < lo {
        Err(LimitError::TooSmall { setting, value, lo })
    } else if value > hi {
        Err(LimitError::TooLarge { setting, value, hi })
    } else {
        Ok(())
    }
}

/// A real setting: finite and within `lo..=hi` (`lo` excluded when `open`).
fn real(setting: &'static str, value: f64, lo: f64, open: bool, hi: f64) -> Result<(), LimitError> {
    let above = if open { value > lo } else { value >= lo };
    if value.is_finite() && above && value <= hi {
        return Ok(());
    }
    Err(LimitError::OutOfRange { setting, value, lo, open, hi })
}

/// What is wrong with an IBS of `n` samples per object, if anything: fewer than
/// [`crate::sampling::MIN_SAMPLES`] or more than [`MAX_SAMPLES`].
pub fn samples_problem(n: usize) -> Option<String> {
    let min = crate::sampling::MIN_SAMPLES;
    if n < min {
        Some(format!("an IBS needs at least {min} samples per object"))
    } else if n > MAX_SAMPLES {
        Some(format!("at most {MAX_SAMPLES} samples per object (dina's bound: an IBS of twice that takes minutes and about 24 GB of memory)"))
    } else {
        None
    }
}

/// Every method setting of `demo` within its range; the error names the first one outside.
pub fn check(demo: &Demo) -> Result<(), LimitError> {
    let samples = demo.interface.samples;
    if let Some(problem) = samples_problem(samples) {
        return Err(LimitError::Samples { samples, problem });
    }
    let o = &demo.objective;
    count("objective.pen_anchor_points", o.pen_anchor_points, 0, MAX_CAP)?;
    count("objective.pen_target_samples", o.pen_target_samples, 0, MAX_PEN_TARGET_SAMPLES)?;
    count("objective.max_itf_points", o.max_itf_points, 1, MAX_CAP)?;
    count("objective.dina_max_itf_points", o.dina_max_itf_points, 1, MAX_CAP)?;
    real("objective.dina_itf_falloff", o.dina_itf_falloff, 0.0, false, MAX_LENGTH)?;
    real("objective.dina_pen_scale", o.dina_pen_scale, 0.0, false, MAX_WEIGHT)?;
    let w = &o.weights;
    real("objective.itf", w.itf, 0.0, false, MAX_WEIGHT)?;
    real("objective.pen", w.pen, 0.0, false, MAX_WEIGHT)?;
    real("objective.lambda", w.lambda, 0.0, false, MAX_WEIGHT)?;
    if w.itf == 0.0 && w.pen == 0.0 {
        return Err(LimitError::NothingToOptimise);
    }
    let r = &demo.rina;
    count("rina.restarts", r.restarts, 1, MAX_RESTARTS)?;
    count("rina.iterations", r.iterations, 1, MAX_ITERATIONS)?;
    if r.patience == 0 {
        return Err(LimitError::NoPatience("rina.patience"));
    }
    count("rina.patience", r.patience, 1, MAX_CAP)?;
    count("rina.screen", r.screen, 0, MAX_SCREEN)?;
    count("rina.screen_points", r.screen_points, 1, MAX_CAP)?;
    count("rina.screen_iterations", r.screen_iterations, 0, MAX_SCREEN_ITERATIONS)?;
    count("rina.round", r.round, 1, MAX_ITERATIONS)?;
    count("rina.prune_after", r.prune_after, 0, MAX_CAP)?;
    real("rina.lr_rotation", r.lr_rotation, 0.0, true, MAX_ANGLE_RATE)?;
    real("rina.lr_translation", r.lr_translation, 0.0, true, MAX_LENGTH)?;
    real("rina.lr_final_fraction", r.lr_final_fraction, 0.0, true, 1.0)?;
    real("rina.translation_std", r.translation_std, 0.0, false, MAX_LENGTH)?;
    real("rina.min_improvement", r.min_improvement, 0.0, false, 1.0)?;
    real("rina.prune_ratio", r.prune_ratio, 0.0, false, MAX_WEIGHT)?;
    if r.prune_ratio > 0.0 && r.prune_ratio < 1.0 {
        // Every restart, the best included, is above ratio x best: all would stop at once.
        return Err(LimitError::PruneRatio(r.prune_ratio));
    }
    real("rina.merge_translation", r.merge_translation, 0.0, false, MAX_LENGTH)?;
    real("rina.merge_rotation_deg", r.merge_rotation_deg, 0.0, false, 180.0)?;
    real("rina.merge_itf_rms", r.merge_itf_rms, 0.0, false, MAX_LENGTH)?;
    let d = &demo.dina;
    count("dina.iterations", d.iterations, 1, MAX_ITERATIONS)?;
    count("dina.starts", d.starts, 1, MAX_RESTARTS)?;
    if d.patience == 0 {
        return Err(LimitError::NoPatience("dina.patience"));
    }
    count("dina.patience", d.patience, 1, MAX_CAP)?;
    real("dina.lr_rotation", d.lr_rotation, 0.0, true, MAX_ANGLE_RATE)?;
    real("dina.lr_translation", d.lr_translation, 0.0, true, MAX_LENGTH)?;
    real("dina.lr_articulation", d.lr_articulation, 0.0, true, MAX_ANGLE_RATE)?;
    real("dina.lr_final_fraction", d.lr_final_fraction, 0.0, true, 1.0)?;
    real("dina.min_improvement", d.min_improvement, 0.0, false, 1.0)?;
    real("dina.regulariser", d.regulariser, 0.0, false, MAX_WEIGHT)?;
    if demo.score.samples != 0 {
        // 0 is "as the interface".
        count("score.samples", demo.score.samples, crate::sampling::MIN_SAMPLES, MAX_SAMPLES)?;
    }
    let (needed, largest) = memory_needed(demo);
    if needed > MAX_MEMORY {
        return Err(LimitError::Memory { largest, needed });
    }
    Ok(())
}

/// The one-step variant's L1 weight (`one_step@W`).
pub fn check_l1_weight(w: f64) -> Result<(), LimitError> {
    real("the L1 weight", w, 0.0, false, MAX_WEIGHT)
}

/// The most memory a run's settings may need ([`memory_needed`]), bytes, whatever the machine
/// has (the command line also refuses settings beyond the memory available).
pub const MAX_MEMORY: u64 = 64_000_000_000;

/// About how many bytes a run of `demo`'s settings holds at its peak, and the setting that needs
/// the most of it. By the setting that drives each part: the demo's IBS (`interface.samples`,
/// [`crate::interface::memory_estimate`]), the target's penetration samples
/// (`objective.pen_target_samples`, about 100 bytes each with their spatial order), the screened
/// rotations (`rina.screen`, 64 bytes each) and every restart's optimiser state
/// (`rina.restarts`: its nearest-triangle hints, 36 bytes per penetration point, 20 per ITF
/// point, and 2 kB besides; about 145 kB at the defaults). An upper bound, the anchor's
/// vertices counted up to 2^20: the meshes may have fewer vertices or ITF points than the
/// settings allow.
pub fn memory_needed(demo: &Demo) -> (u64, &'static str) {
    let (o, r) = (&demo.objective, &demo.rina);
    let samples = demo.interface.samples as u64;
    let itf = (o.max_itf_points as u64).min(samples);
    let pen = (o.pen_anchor_points as u64).min(1 << 20) + o.pen_target_samples as u64;
    let per_restart = 36 * pen + 20 * itf + 2048;
    let parts = [
        ("interface.samples", crate::interface::memory_estimate(demo.interface.samples.saturating_mul(2))),
        ("objective.pen_target_samples", 100 * o.pen_target_samples as u64),
        ("rina.screen", 64 * r.screen as u64),
        ("rina.restarts", (r.restarts as u64).saturating_mul(per_restart)),
    ];
    let total = parts.iter().map(|p| p.1).fold(0u64, u64::saturating_add);
    let largest = parts.iter().max_by_key(|p| p.1).map_or(parts[0].0, |p| p.0);
    (total, largest)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo() -> Demo {
        Demo::parse(super::super::BUILTIN_DEMO, "builtin:demo".as_ref()).unwrap()
    }

    #[test]
    fn the_defaults_are_within_every_bound_and_each_bound_is_refused_by_name() {
        let d = demo();
        check(&d).unwrap();
        let refused = |edit: &dyn Fn(&mut Demo), says: &[&str]| {
            let mut d = demo();
            edit(&mut d);
            let e = check(&d).unwrap_err().to_string();
            for s in says {
                assert!(e.contains(s), "{e} should say {s}");
            }
        };
        refused(&|d| d.rina.restarts = usize::MAX, &["rina.restarts", "at most 10000"]);
        refused(&|d| d.rina.restarts = MAX_RESTARTS + 1, &["rina.restarts"]);
        refused(&|d| d.rina.iterations = usize::MAX, &["rina.iterations", "at most 1000000"]);
        refused(&|d| d.rina.screen = 1_000_000_000, &["rina.screen", "at most 100000"]);
        refused(&|d| d.objective.pen_target_samples = 4_000_000_000, &["objective.pen_target_samples"]);
        refused(&|d| d.interface.samples = usize::MAX, &["interface.samples", "at most"]);
        refused(&|d| d.interface.samples = 10, &["interface.samples", "at least 50"]);
        refused(&|d| d.score.samples = 10, &["score.samples", "at least 50"]);
        refused(&|d| d.score.samples = usize::MAX, &["score.samples", "at most"]);
        refused(&|d| d.dina.iterations = 1_000_000_000, &["dina.iterations"]);
        refused(&|d| d.dina.starts = 0, &["dina.starts", "at least 1"]);
        refused(&|d| d.rina.translation_std = 1e308, &["rina.translation_std", "0 to 10"]);
        refused(&|d| d.rina.lr_rotation = f64::NAN, &["rina.lr_rotation", "NaN"]);
        refused(&|d| d.rina.lr_translation = 0.0, &["rina.lr_translation", "above 0"]);
        refused(&|d| d.dina.lr_articulation = f64::INFINITY, &["dina.lr_articulation"]);
        refused(&|d| d.objective.weights.lambda = -1.0, &["objective.lambda"]);
        refused(&|d| d.rina.merge_rotation_deg = 720.0, &["rina.merge_rotation_deg", "180"]);
        refused(&|d| d.rina.prune_ratio = 0.5, &["rina.prune_ratio", "prunes itself"]);
        refused(&|d| d.rina.min_improvement = 2.0, &["rina.min_improvement"]);
        refused(&|d| d.dina.patience = 0, &["dina.patience"]);
        // The bounds themselves, and the paper preset's "every point", are accepted.
        let mut d = demo();
        (d.rina.restarts, d.rina.iterations, d.dina.iterations) = (MAX_RESTARTS, MAX_ITERATIONS, MAX_ITERATIONS);
        (d.rina.translation_std, d.rina.prune_ratio, d.rina.screen) = (MAX_LENGTH, 1.0, MAX_SCREEN);
        crate::demo::preset::apply(crate::demo::preset::Preset::Paper, &mut d);
        check(&d).unwrap();
    }

    #[test]
    fn memory_grows_with_each_count_and_saturates() {
        let d = demo();
        let mut one = d.clone();
        one.rina.restarts = 1;
        let per_restart = memory_needed(&d).0 - memory_needed(&one).0;
        // About 150 kB a restart at the default settings (2000 + 2000 penetration points; 145 kB measured).
        assert!((9 * 140_000..9 * 155_000).contains(&per_restart), "{per_restart}");
        let mut big = d.clone();
        big.rina.restarts = MAX_RESTARTS;
        big.objective.pen_target_samples = MAX_PEN_TARGET_SAMPLES;
        let (needed, largest) = memory_needed(&big);
        assert!(needed > MAX_MEMORY && largest == "rina.restarts", "{needed} {largest}");
        let e = check(&big).unwrap_err().to_string();
        assert!(e.contains("rina.restarts") && e.contains("GB of memory") && e.contains("bound"), "{e}");
        big.interface.samples = usize::MAX;
        big.rina.restarts = usize::MAX;
        assert_eq!(memory_needed(&big).0, u64::MAX);
    }
}
