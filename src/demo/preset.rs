//! Presets of the method's settings. `ours` is dina's defaults. `paper` is the method as the
//! paper ran it (section 3.2):
//! - L_ITF sums over every ITF point (Eq. 2), not an even stride of 200;
//! - ten independent restarts, each rotation uniform on SO(3) and each translation component
//!   N(0, 0.01) about the centroid alignment;
//! - no screening of rotations, no pruning and no merging of restarts;
//! - every ITF point weighs the same in DINA's L_ITF (Eq. 2; no `dina_itf_falloff`), and DINA's
//!   L_PEN weighs as RINA's (Eq. 4).
//!
//! Where the paper is silent (the optimiser, its rates and iterations, DINA's schedule), both
//! presets use dina's defaults (the README's table of method choices).

use super::Demo;
use crate::optimise::rina::RotationInit;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    #[default]
    Ours,
    Paper,
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "ours" => Ok(Self::Ours),
            "paper" => Ok(Self::Paper),
            _ => Err(format!("'{s}': the presets are ours and paper")),
        }
    }
}

/// The settings a preset decides, as `table.key` (a demo file or a variant spec may not set them
/// beside it).
pub const PAPER_KEYS: [&str; 11] = [
    "objective.max_itf_points",
    "objective.dina_max_itf_points",
    "objective.dina_itf_falloff",
    "objective.dina_pen_scale",
    "rina.restarts",
    "rina.init",
    "rina.translation_std",
    "rina.screen",
    "rina.prune_ratio",
    "rina.merge_translation",
    "rina.merge_itf_rms",
];

/// Refuses a setting that `preset` decides, given beside it (`given` says whether `table.key`
/// is set there): one of the two would override the other unseen. `beside` names where the
/// preset came from.
pub fn check_clash(preset: Preset, given: impl Fn(&str) -> bool, beside: &str) -> Result<(), String> {
    match PAPER_KEYS.iter().find(|k| preset == Preset::Paper && given(k)) {
        Some(key) => Err(format!("{key}: the paper preset sets it ({beside}); remove one of them")),
        None => Ok(()),
    }
}

/// Sets what `preset` decides in `demo` (and records the preset there).
pub fn apply(preset: Preset, demo: &mut Demo) {
    demo.preset = preset;
    if preset == Preset::Paper {
        // Every point (u32::MAX rather than usize::MAX, which TOML cannot hold).
        demo.objective.max_itf_points = u32::MAX as usize;
        demo.objective.dina_max_itf_points = u32::MAX as usize;
        demo.objective.dina_itf_falloff = 0.0;
        demo.objective.dina_pen_scale = 1.0;
        let r = &mut demo.rina;
        r.restarts = 10;
        r.init = RotationInit::Independent;
        r.translation_std = 0.01;
        r.screen = 0;
        r.prune_ratio = 0.0;
        r.merge_translation = 0.0;
        r.merge_itf_rms = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_preset_is_the_papers_restarts_over_every_itf_point() {
        let mut d = Demo::parse(super::super::BUILTIN_RIGID_DEMO, "builtin.toml".as_ref()).unwrap();
        apply(Preset::Paper, &mut d);
        assert_eq!(d.preset, Preset::Paper);
        assert_eq!(
            (d.objective.max_itf_points, d.objective.dina_max_itf_points),
            (u32::MAX as usize, u32::MAX as usize)
        );
        assert_eq!((d.objective.dina_itf_falloff, d.objective.dina_pen_scale), (0.0, 1.0));
        assert_eq!((d.rina.restarts, d.rina.screen, d.rina.init), (10, 0, RotationInit::Independent));
        assert_eq!((d.rina.prune_ratio, d.rina.merge_translation, d.rina.merge_itf_rms), (0.0, 0.0, 0.0));
        let text = format!("{}\n[method]\npreset = \"paper\"\n", super::super::BUILTIN_RIGID_DEMO);
        assert_eq!(Demo::parse(&text, "x.toml".as_ref()).unwrap(), Demo { path: "x.toml".into(), ..d.clone() });
        let clash = text.replace("[method]", "[rina]\nscreen = 50\n[method]");
        let e = Demo::parse(&clash, "x.toml".as_ref()).unwrap_err().to_string();
        assert!(e.contains("rina.screen") && e.contains("paper"), "{e}");
    }
}
