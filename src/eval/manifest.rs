//! The manifest (TOML): `seeds`, `variants`, `[[pair]]` and `[[library]]` entries, read and
//! checked whole before anything is written, so a mistake in it costs no work.

use super::EvalError;
use crate::demo::preset::Preset;
use crate::pipeline::{variant, VARIANTS};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    #[serde(default = "default_seeds")]
    seeds: Vec<u64>,
    #[serde(default)]
    variants: Option<Vec<String>>,
    #[serde(default)]
    pair: Vec<PairEntry>,
    /// Targets against a library of demos (`dina run --demos`): one job per seed, variant
    /// `library`.
    #[serde(default)]
    library: Vec<LibraryEntry>,
}

fn default_seeds() -> Vec<u64> {
    vec![0]
}

fn yes() -> bool {
    true
}

/// A `[[pair]]`: a demo file and a target (`builtin:NAME` or a mesh file), as the manifest
/// spells them (relative to its folder).
#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct PairEntry {
    pub demo: String,
    pub target: String,
    #[serde(default)]
    pub scale: Option<f64>,
}

/// A `[[library]]`: a target against a library of demos.
#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct LibraryEntry {
    /// Folders of demo files, or demo files.
    pub demos: Vec<String>,
    pub target: String,
    #[serde(default)]
    pub scale: Option<f64>,
    /// Leave out the demos whose source is the target's file: their analogy would be a
    /// self-analogy (default true).
    #[serde(default = "yes")]
    pub leave_out_own: bool,
    /// Names the library in the table (`library:NAME`); libraries of the same name average
    /// together (default: `library`).
    #[serde(default)]
    pub name: Option<String>,
}

impl LibraryEntry {
    /// The library's row in the table.
    pub fn variant(&self) -> String {
        self.name.as_ref().map_or("library".into(), |n| format!("library:{n}"))
    }
}

/// The most of each count a manifest may ask for (the paper's evaluation is 5100 pairs of one
/// seed and a few variants): a larger one is a mistake, found before any work.
const MAX_PAIRS: usize = 100_000;
const MAX_LIBRARIES: usize = 10_000;
const MAX_SEEDS: usize = 10_000;
const MAX_VARIANTS: usize = 256;
const MAX_JOBS: usize = 1_000_000;

/// The range of a target's `scale`: that of a transform's scale (entries within
/// [`MAX_ENTRY`](crate::geometry::transform::MAX_ENTRY), a determinant of at least 1e-12), so
/// that the scaled target keeps finite coordinates, squared distances and volumes.
const MIN_SCALE: f64 = 1e-4;
const MAX_SCALE: f64 = crate::geometry::transform::MAX_ENTRY;

/// A scale as a user would write it: `-1` as `-1`, `1e300` as `1e300` (not 301 digits).
fn shown(scale: f64) -> String {
    if scale == 0.0 || (1e-3..1e7).contains(&scale.abs()) {
        format!("{scale}")
    } else {
        format!("{scale:e}")
    }
}

/// Whether a target's `scale` is usable.
fn scale_ok(scale: f64) -> bool {
    (MIN_SCALE..=MAX_SCALE).contains(&scale)
}

/// A checked manifest: what an evaluation runs. Its files (demos, targets) are read when the
/// evaluation starts ([`super::Evaluation::prepare`]).
#[derive(Debug)]
pub struct Plan {
    /// The manifest file, as given (errors name it so).
    pub path: PathBuf,
    /// The folder the manifest's paths are relative to.
    pub base: PathBuf,
    pub seeds: Vec<u64>,
    /// The variants every pair runs, in the table's order.
    pub variants: Vec<String>,
    pub pairs: Vec<PairEntry>,
    pub libraries: Vec<LibraryEntry>,
}

impl Plan {
    /// Reads and checks the manifest at `path`: its counts, variants, seeds, scales and
    /// duplicates (the files it names are not read yet).
    pub fn load(path: &Path) -> Result<Plan, EvalError> {
        let problem = |problem: String| EvalError::Input { file: Some(path.to_path_buf()), problem };
        let text = crate::text::read_text(path)
            .map_err(|e| problem(format!("cannot read the manifest: {}", super::chain(&e))))?;
        let manifest: Manifest = toml::from_str(&text).map_err(|e| problem(e.to_string().trim_end().to_string()))?;
        let variants = manifest.variants.clone().unwrap_or_else(default_variants);
        check_counts(&manifest, &variants).map_err(|e| problem(e.to_string()))?;
        check_entries(&manifest, &variants).map_err(|e| problem(e.to_string()))?;
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let Manifest { seeds, pair, library, .. } = manifest;
        Ok(Plan { path: path.to_path_buf(), base, seeds, variants, pairs: pair, libraries: library })
    }
}

/// By default the variants of the paper's Table 2 (the paper preset, one_step@W and the
/// ContactOpt rows are asked for by name).
fn default_variants() -> Vec<String> {
    VARIANTS
        .iter()
        .filter(|v| v.preset == Preset::Ours && !["one_step", "c_rina_c", "contactopt_rough"].contains(&v.name))
        .map(|v| v.name.to_string())
        .collect()
}

/// What is wrong with a manifest's lists (the manifest is [`EvalError::Input`]'s file).
#[derive(Debug, thiserror::Error)]
pub enum ManifestProblem {
    /// `what` are the items counted.
    #[error("{n} {what}; at most {max} (split the evaluation into several manifests)")]
    TooMany { n: usize, what: &'static str, max: usize },
    #[error("{jobs} jobs (pairs x seeds x variants, and libraries x seeds); at most {} (split the evaluation into several manifests)", MAX_JOBS)]
    TooManyJobs { jobs: usize },
    #[error(transparent)]
    Variant(#[from] crate::pipeline::variant::VariantError),
    #[error("no [[pair]] or [[library]] entries")]
    NothingToRun,
    #[error("seeds = []: give at least one seed (or leave seeds out for [0])")]
    NoSeeds,
    #[error("variants = []: give at least one variant (or leave variants out for all)")]
    NoVariants,
    #[error("seed {0} is listed twice; each seed runs once")]
    SeedTwice(String),
    #[error("variant '{0}' is listed twice; each variant runs once")]
    VariantTwice(String),
    #[error("variants '{0}' and '{1}' are the same variant, written two ways; each variant runs once")]
    SameVariants(String, String),
    #[error("pair {pair}: scale = {}; it must be a number from {MIN_SCALE:e} to {MAX_SCALE:e} (a ten-thousandth to a millionfold, as a transform's scale)", shown(*.scale))]
    PairScale { pair: usize, scale: f64 },
    #[error("pairs {first} and {second} are the same (demo, target and scale); each pair runs once")]
    SamePairs { first: usize, second: usize },
    #[error("library {library}: scale = {}; it must be a number from {MIN_SCALE:e} to {MAX_SCALE:e} (a ten-thousandth to a millionfold, as a transform's scale)", shown(*.scale))]
    LibraryScale { library: usize, scale: f64 },
}

/// Each count within its bound, the variants known, and something to run.
fn check_counts(manifest: &Manifest, names: &[String]) -> Result<(), ManifestProblem> {
    for (what, n, max) in [
        ("[[pair]] entries", manifest.pair.len(), MAX_PAIRS),
        ("[[library]] entries", manifest.library.len(), MAX_LIBRARIES),
        ("seeds", manifest.seeds.len(), MAX_SEEDS),
        ("variants", manifest.variants.as_ref().map_or(0, |v| v.len()), MAX_VARIANTS),
    ] {
        if n > max {
            return Err(ManifestProblem::TooMany { n, what, max });
        }
    }
    let jobs_asked = (manifest.pair.len().saturating_mul(names.len()).saturating_add(manifest.library.len()))
        .saturating_mul(manifest.seeds.len());
    if jobs_asked > MAX_JOBS {
        return Err(ManifestProblem::TooManyJobs { jobs: jobs_asked });
    }
    for n in names {
        variant(n)?;
    }
    if manifest.pair.is_empty() && manifest.library.is_empty() {
        return Err(ManifestProblem::NothingToRun);
    }
    if manifest.seeds.is_empty() {
        return Err(ManifestProblem::NoSeeds);
    }
    if names.is_empty() && !manifest.pair.is_empty() {
        return Err(ManifestProblem::NoVariants);
    }
    Ok(())
}

/// No seed, variant or pair twice, and every scale within its range.
fn check_entries(manifest: &Manifest, names: &[String]) -> Result<(), ManifestProblem> {
    let duplicate = |items: Vec<String>| {
        let mut seen = std::collections::BTreeSet::new();
        items.into_iter().find(|i| !seen.insert(i.clone()))
    };
    if let Some(s) = duplicate(manifest.seeds.iter().map(|s| s.to_string()).collect()) {
        return Err(ManifestProblem::SeedTwice(s));
    }
    if let Some(v) = duplicate(names.to_vec()) {
        return Err(ManifestProblem::VariantTwice(v));
    }
    // The same settings written two ways (`=100`, `=+100`) would run the same jobs twice.
    let parsed = names.iter().map(|n| variant(n)).collect::<Result<Vec<_>, _>>()?;
    for (k, v) in parsed.iter().enumerate() {
        if let Some(j) = parsed[..k].iter().position(|w| w == v) {
            return Err(ManifestProblem::SameVariants(names[j].clone(), names[k].clone()));
        }
    }
    for (k, p) in manifest.pair.iter().enumerate() {
        if let Some(s) = p.scale {
            if !scale_ok(s) {
                return Err(ManifestProblem::PairScale { pair: k, scale: s });
            }
        }
        if let Some(j) =
            manifest.pair[..k].iter().position(|q| q.demo == p.demo && q.target == p.target && q.scale == p.scale)
        {
            return Err(ManifestProblem::SamePairs { first: j, second: k });
        }
    }
    for (j, l) in manifest.library.iter().enumerate() {
        if let Some(s) = l.scale {
            if !scale_ok(s) {
                return Err(ManifestProblem::LibraryScale { library: j, scale: s });
            }
        }
    }
    Ok(())
}
