//! The demo as a run uses it: the demo file's settings with the caller's preset, seed and RINA
//! counts on top, each checked as the file's own would be ([`super::limits`]). `dina run`, the
//! Python package and `dina eval` assemble it here; a variant's settings come after it
//! ([`crate::pipeline::Variant::apply`]).

use super::preset::{self, Preset};
use super::Demo;

/// What a caller sets on top of a demo file (`None`: the file's own).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AsRun {
    pub preset: Option<Preset>,
    /// Draws the demo's samples and RINA's restarts (and `dina eval`'s target pose).
    pub seed: Option<u64>,
    pub restarts: Option<usize>,
    pub iterations: Option<usize>,
}

/// A count that takes the demo out of its bounds.
#[derive(Debug, thiserror::Error)]
#[error("{key} = {value}: {reason}")]
pub struct AsRunError {
    /// The setting, as `table.key` (`rina.restarts`, `rina.iterations`).
    pub key: &'static str,
    pub value: usize,
    /// What the bounds check said of the demo with it.
    pub reason: String,
}

/// Sets one of RINA's counts in a demo.
type SetCount = fn(&mut Demo, usize);

impl AsRun {
    /// The demo with these settings: the preset first (a count set here overrides the preset's).
    pub fn apply(&self, demo: &Demo) -> Result<Demo, AsRunError> {
        let mut d = match self.seed {
            Some(seed) => demo.seeded(seed),
            None => demo.clone(),
        };
        if let Some(p) = self.preset {
            preset::apply(p, &mut d);
        }
        let counts: [(&'static str, Option<usize>, SetCount); 2] = [
            ("rina.restarts", self.restarts, |d, n| d.rina.restarts = n),
            ("rina.iterations", self.iterations, |d, n| d.rina.iterations = n),
        ];
        for (key, value, set) in counts {
            let Some(n) = value else { continue };
            set(&mut d, n);
            super::limits::check(&d).map_err(|e| AsRunError { key, value: n, reason: e.to_string() })?;
        }
        Ok(d)
    }
}

impl Demo {
    /// The demo drawn from `seed`.
    pub fn seeded(&self, seed: u64) -> Demo {
        let mut d = self.clone();
        d.interface.seed = seed;
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_apply_on_top_of_the_file_and_counts_are_checked() {
        let demo = Demo::parse(super::super::BUILTIN_DEMO, "builtin.toml".as_ref()).unwrap();
        assert_eq!(AsRun::default().apply(&demo).unwrap(), demo);
        let set = AsRun { preset: Some(Preset::Paper), seed: Some(7), restarts: Some(4), iterations: Some(30) };
        let d = set.apply(&demo).unwrap();
        assert_eq!((d.preset, d.interface.seed, d.rina.restarts, d.rina.iterations), (Preset::Paper, 7, 4, 30));
        let e = AsRun { restarts: Some(0), ..Default::default() }.apply(&demo).unwrap_err();
        assert_eq!((e.key, e.value), ("rina.restarts", 0));
        assert_eq!(demo.seeded(3).interface.seed, 3);
    }
}
