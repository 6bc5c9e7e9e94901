//! `dina eval MANIFEST`: the paper's evaluation ([`dina::eval`]) over demo x target pairs and
//! variants, with progress bars; `--record-pairs` also records `dina run` on chosen pairs, and
//! `dina eval merge` joins the results of several shards.

use super::interrupted;
use anyhow::{anyhow, bail};
use clap::{Args, Subcommand};
use dina::eval::{Counts, EvalError, EvalOutput, Evaluation, Plan, Progress, Settings, Stage, Table};
use dina::outputs::Files;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct EvalArgs {
    /// The manifest (TOML): `seeds`, `variants` and `[[pair]]` entries with `demo`, `target`
    /// and an optional `scale` (see docs/commands.md).
    manifest: Option<PathBuf>,
    /// Output folder: results.jsonl, table.md, table.csv.
    #[arg(long, default_value = "eval-out")]
    out: PathBuf,
    /// Run only the jobs with index = K mod N (K/N, from 0), or `slurm`: the shard of this
    /// SLURM array task (SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT), which is also the
    /// default inside an array job; each task then writes OUT/shard-K-of-N/ (see
    /// docs/cluster.md).
    #[arg(long)]
    shard: Option<String>,
    /// Also record these pairs (indices in the manifest, from 0, comma-separated): `dina run`
    /// on the pair with the demo's settings, per seed, to OUT/pair-K-seed-S.rrd.
    #[arg(long, value_delimiter = ',')]
    record_pairs: Vec<usize>,
    /// With --record-pairs: record this variant of the manifest's (its jobs' run, once per
    /// pair and seed) instead of the demo's own settings, to OUT/pair-K-seed-S-VARIANT.rrd
    /// (VARIANT with its characters other than letters, digits, `.`, `-` and `_` as `_`); give it
    /// once per variant.
    #[arg(long = "record-variant", value_name = "VARIANT", requires = "record_pairs")]
    record_variants: Vec<String>,
    /// Keep each job's result mesh (the final anchor, world coordinates) in OUT/meshes/, named
    /// in results.jsonl.
    #[arg(long)]
    keep_meshes: bool,
    /// Compute every demo interface, ignoring the interface cache folder ($DINA_CACHE_DIR,
    /// default ~/.cache/dina/interfaces).
    #[arg(long)]
    no_cache: bool,
    #[command(subcommand)]
    command: Option<EvalCommand>,
}

#[derive(Subcommand, Debug)]
enum EvalCommand {
    /// Join the results.jsonl of several shards and write the table.
    Merge {
        /// The parts (results.jsonl files).
        parts: Vec<PathBuf>,
        #[arg(long, default_value = "eval-out")]
        out: PathBuf,
    },
}

/// The evaluation's progress as the terminal shows it: a bar a stage, notes and warnings on
/// stderr.
#[derive(Default)]
struct Bars(Mutex<Option<indicatif::ProgressBar>>);

impl Progress for Bars {
    fn start(&self, stage: Stage, total: usize) {
        let template = match stage {
            Stage::Inputs => "inputs {bar:40} {pos}/{len} pairs, {eta} left",
            Stage::Meshes => "meshes {bar:40} {pos}/{len} pairs, {eta} left",
            Stage::Jobs => "eval {bar:40} {pos}/{len} jobs, {eta} left",
        };
        let style = indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) =
            Some(indicatif::ProgressBar::new(total as u64).with_style(style));
    }
    fn step(&self, _: Stage) {
        if let Some(bar) = &*self.0.lock().unwrap_or_else(|e| e.into_inner()) {
            bar.inc(1);
        }
    }
    fn end(&self, _: Stage) {
        if let Some(bar) = self.0.lock().unwrap_or_else(|e| e.into_inner()).take() {
            bar.finish_and_clear();
        }
    }
    fn planned(&self, c: &Counts) {
        eprintln!(
            "dina eval: {} pairs x {} seeds x {} variants; {} jobs to run in this shard ({} already done)",
            c.pairs, c.seeds, c.variants, c.to_run, c.done
        );
    }
    fn note(&self, text: &str) {
        eprintln!("note: {text}");
    }
    fn warning(&self, text: &str) {
        eprintln!("warning: {text}");
    }
}

/// An evaluation's error as the command's: an interruption exits with 130.
fn command_error(e: EvalError) -> anyhow::Error {
    match e {
        EvalError::Interrupted { results } => interrupted_error(&results),
        e => e.into(),
    }
}

fn interrupted_error(results: &Path) -> anyhow::Error {
    super::Interrupted {
        step: None,
        what: format!("{} holds the jobs that finished; run the same command to go on", results.display()),
    }
    .into()
}

/// The table as the command prints it.
fn print_table(table: &Table, out: &Path) {
    say!("{}", table.markdown);
    say!("results: {}, table: {}", out.join("results.jsonl").display(), out.join("table.md").display());
}

pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    if let Some(EvalCommand::Merge { parts, out }) = &args.command {
        // The folder's results.jsonl may be one of the parts (merged in place), not a part itself.
        Files::default().folder_output("--out", out, [])?;
        let table = dina::eval::merge(parts, out, &Bars::default())?;
        print_table(&table, out);
        return Ok(());
    }
    let manifest = args.manifest.as_deref().ok_or_else(|| anyhow!("give a manifest: dina eval MANIFEST.toml"))?;
    let plan = Plan::load(manifest)?;
    let env = |name: &str| std::env::var(name).ok();
    let shard = dina::eval::shard::shard(args.shard.as_deref(), &env).map_err(|e| anyhow!(e))?;
    let out = shard.folder(&args.out);
    if let Some(task) = shard.slurm_task {
        eprintln!("SLURM array task {task}: shard {} of {}, results in {}", shard.index, shard.count, out.display());
    }
    let recorded = Recorded::checked(&plan, &args.record_pairs, &args.record_variants)?;
    dina::eval::check_files(&plan, &out, "--out", recorded.names(&plan.seeds))?;
    let settings = Settings { shard, keep_meshes: args.keep_meshes, no_cache: args.no_cache };
    let bars = Bars::default();
    let evaluation = Evaluation::prepare(&plan, &out, &settings, &bars).map_err(command_error)?;
    evaluation.run_jobs(interrupted(), &bars).map_err(command_error)?;
    record_pairs(&plan, &evaluation, &out, &recorded)?;
    let finished = evaluation.finish(interrupted(), &bars).map_err(command_error)?;
    print_table(&finished.table, &finished.out);
    if finished.interrupted {
        return Err(interrupted_error(&finished.results));
    }
    report_failures(&finished)
}

/// What `--record-pairs` and `--record-variant` ask for, checked: the pairs (each once), the
/// variants (`None`: the demo's own settings) and the recordings' file names.
struct Recorded {
    pairs: Vec<usize>,
    variants: Vec<Option<String>>,
}

impl Recorded {
    fn checked(plan: &Plan, pairs: &[usize], variants: &[String]) -> anyhow::Result<Self> {
        if let Some(&k) = pairs.iter().find(|&&k| k >= plan.pairs.len()) {
            bail!("--record-pairs: no pair {k}; the manifest has {} (from 0)", plan.pairs.len());
        }
        let mut pairs = pairs.to_vec();
        pairs.sort_unstable();
        pairs.dedup();
        let mut chosen: Vec<Option<String>> = Vec::new();
        for v in variants {
            if !plan.variants.contains(v) {
                bail!(
                    "--record-variant {v}: not a variant of {} (its variants: {}); give one of them as the manifest spells it",
                    plan.path.display(),
                    plan.variants.join(", ")
                );
            }
            if !chosen.contains(&Some(v.clone())) {
                chosen.push(Some(v.clone()));
            }
        }
        if chosen.is_empty() {
            chosen.push(None);
        }
        let recorded = Self { pairs, variants: chosen };
        let mut names: Vec<(String, &Option<String>)> =
            recorded.variants.iter().map(|v| (recorded.file_name(0, 0, v), v)).collect();
        names.sort();
        if let Some(w) = names.windows(2).find(|w| w[0].0 == w[1].0) {
            bail!(
                "--record-variant: {} and {} would be recorded to the same file name ({}); record them in two runs",
                w[0].1.as_deref().unwrap_or_default(),
                w[1].1.as_deref().unwrap_or_default(),
                w[0].0
            );
        }
        Ok(recorded)
    }

    /// The recording of pair `k`, `seed`, `variant` in the output folder.
    fn file_name(&self, k: usize, seed: u64, variant: &Option<String>) -> String {
        match variant {
            None => format!("pair-{k}-seed-{seed}.rrd"),
            Some(v) => {
                let slug: String =
                    v.chars().map(|c| if c.is_ascii_alphanumeric() || "._-".contains(c) { c } else { '_' }).collect();
                format!("pair-{k}-seed-{seed}-{slug}.rrd")
            }
        }
    }

    /// Every recording's file name, for each of `seeds`.
    fn names(&self, seeds: &[u64]) -> Vec<String> {
        let mut names = Vec::new();
        for &k in &self.pairs {
            for &seed in seeds {
                names.extend(self.variants.iter().map(|v| self.file_name(k, seed, v)));
            }
        }
        names
    }
}

/// `--record-pairs`: `dina run` with a recording on each pair for each seed and each recorded
/// variant, as its jobs saw it (the same demo, target pose and variant).
fn record_pairs(plan: &Plan, evaluation: &Evaluation, out: &Path, recorded: &Recorded) -> anyhow::Result<()> {
    for &k in &recorded.pairs {
        for &seed in &plan.seeds {
            for v in &recorded.variants {
                if interrupted().is_cancelled() {
                    return Ok(());
                }
                let path = out.join(recorded.file_name(k, seed, v));
                let (demo, target) =
                    evaluation.pair_run(k, seed).ok_or_else(|| anyhow!("--record-pairs: no pair {k}"))?;
                let mut settings =
                    super::run::RunSettings::of(demo, target, plan.pairs[k].target.clone(), Some(path.clone()));
                if let Some(v) = v {
                    settings.options.variant =
                        dina::pipeline::variant(v).map_err(|e| anyhow!("--record-variant {v}: {e}"))?;
                }
                super::run::execute(&settings)?;
            }
        }
    }
    Ok(())
}

/// The jobs that failed, counted by error, and the command's error; `Ok` when none did.
fn report_failures(finished: &EvalOutput) -> anyhow::Result<()> {
    let failed = finished.failed();
    if failed.is_empty() {
        return Ok(());
    }
    let mut by_error: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &failed {
        *by_error.entry(r.error.as_deref().unwrap_or("unknown")).or_default() += 1;
    }
    for (error, n) in &by_error {
        eprintln!("- {n} job(s): {error}");
    }
    bail!(
        "{} of {} jobs failed (their errors above and in {}); a rerun tries them again",
        failed.len(),
        finished.records.len(),
        finished.results.display()
    )
}
