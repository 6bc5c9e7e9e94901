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
//! presets use dina's defaults (the table of method choices in docs/method.md).

use super::Demo;
use crate::settings::RotationInit;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    #[default]
    Ours,
    Paper,
}

/// A preset name that is neither ours nor paper.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("'{0}': the presets are ours and paper")]
pub struct UnknownPreset(pub String);

impl std::str::FromStr for Preset {
    type Err = UnknownPreset;
    fn from_str(s: &str) -> Result<Self, UnknownPreset> {
        match s {
            "ours" => Ok(Self::Ours),
            "paper" => Ok(Self::Paper),
            _ => Err(UnknownPreset(s.into())),
        }
    }
}

/// The settings a preset decides, as `table.key` (a demo file or a variant spec may not set them
/// beside it).
pub const PAPER_KEYS: [&str; 12] = [
    "objective.pen_anchor_points",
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

/// A setting the paper preset decides, given beside it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{key}: the paper preset sets it ({beside}); remove one of them")]
pub struct PresetClash {
    /// The setting, `table.key`.
    pub key: &'static str,
    /// Where the preset came from.
    pub beside: String,
}

/// Refuses a setting that `preset` decides, given beside it (`given` says whether `table.key`
/// is set there): one of the two would override the other unseen. `beside` names where the
/// preset came from.
pub fn check_clash(preset: Preset, given: impl Fn(&str) -> bool, beside: &str) -> Result<(), PresetClash> {
    match PAPER_KEYS.iter().copied().find(|k| preset == Preset::Paper && given(k)) {
        Some(key) => Err(PresetClash { key, beside: beside.into() }),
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
        // Eq. 3 sums over every point of the anchor: each vertex is tested, not a stride.
        demo.objective.pen_anchor_points = u32::MAX as usize;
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

    /// The settings tables of a demo as `table.key` -> value.
    fn settings(d: &Demo) -> std::collections::BTreeMap<String, serde_json::Value> {
        let mut out = std::collections::BTreeMap::new();
        for (table, value) in [
            ("objective", serde_json::to_value(&d.objective).unwrap()),
            ("rina", serde_json::to_value(&d.rina).unwrap()),
            ("dina", serde_json::to_value(&d.dina).unwrap()),
        ] {
            for (k, v) in value.as_object().unwrap() {
                out.insert(format!("{table}.{k}"), v.clone());
            }
        }
        out
    }

    /// `x` with every number of its table moved off its value.
    fn odd_numbers<T: serde::Serialize + serde::de::DeserializeOwned>(x: &T) -> T {
        let mut v = serde_json::to_value(x).unwrap();
        for (_, x) in v.as_object_mut().unwrap() {
            if x.is_u64() {
                *x = serde_json::json!(x.as_u64().unwrap() + 3);
            } else if x.is_f64() {
                *x = serde_json::json!(x.as_f64().unwrap() * 1.5 + 0.125);
            }
        }
        serde_json::from_value(v).unwrap()
    }

    #[test]
    fn the_clash_check_lists_every_setting_the_paper_preset_decides() {
        // What `apply` changes, from the defaults and from a demo whose every number is odd
        // (so that a paper value equal to a default still shows): the keys it changes are
        // PAPER_KEYS, neither more nor fewer.
        let base = Demo::parse(super::super::BUILTIN_RIGID_DEMO, "builtin.toml".as_ref()).unwrap();
        let mut odd = base.clone();
        odd.objective = odd_numbers(&odd.objective);
        odd.rina = odd_numbers(&odd.rina);
        odd.dina = odd_numbers(&odd.dina);
        let mut changed = std::collections::BTreeSet::new();
        for start in [base, odd] {
            let before = settings(&start);
            let mut after = start.clone();
            apply(Preset::Paper, &mut after);
            for (k, v) in settings(&after) {
                if before[&k] != v {
                    changed.insert(k);
                }
            }
        }
        let listed: std::collections::BTreeSet<String> = PAPER_KEYS.iter().map(|k| k.to_string()).collect();
        assert_eq!(changed, listed, "the paper preset sets these; PAPER_KEYS must list exactly them");
    }
}
