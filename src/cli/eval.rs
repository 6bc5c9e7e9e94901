//! `dina eval MANIFEST`: the paper's evaluation (section 4.1, Table 2) over demo x target pairs
//! and variants of the pipeline. Every pair's inputs are checked before any job runs. Jobs
//! (pair x seed x variant) run in parallel; each result is appended to `results.jsonl` as it
//! finishes, under a key of the job's content ([`content`]), and a rerun skips the jobs already
//! there, so an interrupted evaluation loses nothing and a changed input runs again. One
//! evaluation at a time writes an output folder ([`lock`]). `--shard K/N` runs every N-th job
//! (cluster arrays); `dina eval merge` joins the parts. The table (markdown and CSV) averages
//! every variant over the manifest's jobs alone.

mod content;
mod lock;

use super::interrupted;
use anyhow::{anyhow, bail, Context};
use clap::{Args, Subcommand};
use content::Digest;
use dina::demo::{Demo, MeshSource, Object};
use dina::evaluate::Scores;
use dina::geometry::Matrix4;
use dina::interface::cache::InterfaceCache;
use dina::mesh::load::DEFAULT_WELD_TOLERANCE;
use dina::pipeline::{variant, Analogy, Options, VARIANTS};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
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

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct LibraryEntry {
    /// Folders of demo files, or demo files.
    demos: Vec<String>,
    target: String,
    #[serde(default)]
    scale: Option<f64>,
    /// Leave out the demos whose source is the target's file: their analogy would be a
    /// self-analogy (default true).
    #[serde(default = "yes")]
    leave_out_own: bool,
    /// Names the library in the table (`library:NAME`); libraries of the same name average
    /// together (default: `library`).
    #[serde(default)]
    name: Option<String>,
}

impl LibraryEntry {
    fn variant(&self) -> String {
        self.name.as_ref().map_or("library".into(), |n| format!("library:{n}"))
    }
}

fn yes() -> bool {
    true
}

/// One demo's place in a library job's ranking.
#[derive(Serialize, Deserialize, Clone)]
struct Ranked {
    demo: String,
    score_mm: Option<f64>,
    /// The L_ITF part of the score alone, mm, and the IBS difference of the result (other
    /// candidate rankings, kept to compare them).
    #[serde(default)]
    itf_mm: Option<f64>,
    #[serde(default)]
    ibs_difference: Option<f64>,
    f1: Option<f64>,
}

fn default_seeds() -> Vec<u64> {
    vec![0]
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct PairEntry {
    demo: String,
    target: String,
    #[serde(default)]
    scale: Option<f64>,
}

#[derive(Serialize, Deserialize, Clone)]
struct Record {
    key: String,
    pair: usize,
    demo: String,
    target: String,
    seed: u64,
    variant: String,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    scores: Option<Scores>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    error: Option<String>,
    /// The result mesh (`--keep-meshes`), relative to the output folder.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    mesh: Option<String>,
    /// The target's size over the demo's source's (each the largest distance of a vertex from
    /// its centroid, which no pose changes).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    size_ratio: Option<f64>,
    /// A library job's ranking, best first (`demo` is the winner).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    ranking: Option<Vec<Ranked>>,
    seconds: f64,
}

/// The largest distance of a vertex from the vertices' centroid.
fn radius(mesh: &dina::mesh::Mesh) -> f64 {
    let n = mesh.vertices.len().max(1) as f64;
    let c = mesh.vertices.iter().map(|p| p.coords).sum::<nalgebra::Vector3<f64>>() / n;
    mesh.vertices.iter().map(|p| (p.coords - c).norm()).fold(0.0, f64::max)
}

/// The most of each count a manifest may ask for (the paper's evaluation is 5100 pairs of one
/// seed and a few variants): a larger one is a mistake, found before any work.
const MAX_PAIRS: usize = 100_000;
const MAX_LIBRARIES: usize = 10_000;
const MAX_SEEDS: usize = 10_000;
const MAX_VARIANTS: usize = 256;
const MAX_JOBS: usize = 1_000_000;

/// A pair's inputs, read and hashed before any job runs.
struct PairInputs {
    demo: Demo,
    demo_digest: Digest,
    target: MeshSource,
    target_digest: Digest,
}

/// The pair's demo and target exist and parse (the demo's settings; its files and the target
/// read whole, to hash them).
fn check_pair(base: &Path, e: &PairEntry) -> Result<PairInputs, String> {
    let demo = Demo::load(&base.join(&e.demo)).map_err(|e| e.to_string())?;
    let demo_digest = content::demo_digest(&demo)?;
    let target = MeshSource::parse(&e.target, base).map_err(|m| format!("target: {m}"))?;
    let target_digest = content::target_digest(&target).map_err(|m| format!("target: {m}"))?;
    Ok(PairInputs { demo, demo_digest, target, target_digest })
}

/// A library's demos (less the target's own, when asked) and target, read and hashed.
struct LibraryInputs {
    demos: Vec<Demo>,
    digests: Vec<Digest>,
    target: MeshSource,
    target_digest: Digest,
}

fn check_library(base: &Path, l: &LibraryEntry) -> Result<LibraryInputs, String> {
    let mut files = Vec::new();
    for d in &l.demos {
        let spec = base.join(d);
        files.extend(dina::pipeline::library::demo_files(&spec.display().to_string())?);
    }
    let target = MeshSource::parse(&l.target, base).map_err(|m| format!("target: {m}"))?;
    let target_digest = content::target_digest(&target).map_err(|m| format!("target: {m}"))?;
    let same_file = |a: &Path, b: &Path| a.canonicalize().ok().is_some_and(|a| b.canonicalize().ok() == Some(a));
    let (mut demos, mut digests) = (Vec::new(), Vec::new());
    for f in files {
        let demo = Demo::load(&f).map_err(|e| e.to_string())?;
        let own = match (&demo.source.mesh, &target) {
            (MeshSource::File(a), MeshSource::File(b)) => same_file(a, b),
            (a, b) => a == b,
        };
        if l.leave_out_own && own {
            continue;
        }
        digests.push(content::demo_digest(&demo)?);
        demos.push(demo);
    }
    if demos.is_empty() {
        return Err("no demo left (all were of the target itself?)".into());
    }
    Ok(LibraryInputs { demos, digests, target, target_digest })
}

/// A pair's meshes, read once for all its seeds and variants (the target in its own frame).
struct PairFiles {
    anchor: dina::demo::LoadedAnchor,
    source: dina::mesh::Mesh,
    target: dina::mesh::Mesh,
}

fn read_pair(p: &PairInputs) -> anyhow::Result<PairFiles> {
    let demo = &p.demo;
    let anchor =
        demo.anchor.load(DEFAULT_WELD_TOLERANCE).with_context(|| format!("{}: anchor", demo.path.display()))?;
    let source =
        demo.source.mesh(DEFAULT_WELD_TOLERANCE).with_context(|| format!("{}: source", demo.path.display()))?.0;
    let target = Object { mesh: p.target.clone(), transform: Matrix4::identity() }
        .mesh(DEFAULT_WELD_TOLERANCE)
        .context("target")?
        .0;
    Ok(PairFiles { anchor, source, target })
}

/// One job of a pair: its place in the manifest's job list (for the shards), pair, seed,
/// variant and content key.
struct PairJob {
    index: usize,
    pair: usize,
    seed: u64,
    variant: String,
    key: String,
}

/// One library job.
struct LibraryJob {
    index: usize,
    library: usize,
    seed: u64,
    key: String,
}

/// One library job: every demo of the library on the target in its random pose; the winner's
/// scores, the ranking and the winner's path.
fn library_job(
    l: &LibraryEntry,
    inputs: &LibraryInputs,
    seed: u64,
    cache: &InterfaceCache,
) -> anyhow::Result<(Option<Scores>, Vec<Ranked>, String)> {
    let demos: Vec<Demo> = inputs
        .demos
        .iter()
        .map(|d| {
            let mut demo = d.clone();
            demo.interface.seed = seed;
            demo
        })
        .collect();
    let transform = content::target_pose(&inputs.target_digest, l.scale, seed);
    let target = Object { mesh: inputs.target.clone(), transform }.mesh(DEFAULT_WELD_TOLERANCE)?.0;
    let library = dina::pipeline::library::run_library(
        &demos,
        &target,
        &Options::default(),
        cache,
        &dina::optimise::Silent,
        &|_| {},
    );
    let ranking = library
        .ranking
        .iter()
        .map(|&k| {
            let e = &library.entries[k];
            let result = e.result.as_ref().ok();
            let scores = result.and_then(|(_, o)| o.final_scores());
            Ranked {
                demo: e.path.display().to_string(),
                score_mm: e.score.map(|s| s * 1000.0),
                itf_mm: result.map(|(a, o)| dina::pipeline::library::itf_error(a, o) * 1000.0),
                ibs_difference: scores.and_then(|s| s.ibs_difference),
                f1: scores.and_then(|s| s.f1),
            }
        })
        .collect();
    let winner = library.winner().ok_or_else(|| anyhow!("every demo failed"))?;
    let scores = winner.result.as_ref().ok().and_then(|(_, o)| o.final_scores().copied());
    Ok((scores, ranking, winner.path.display().to_string()))
}

/// A results file that ends in a torn line (a crash while writing) is repaired before anything
/// is appended: the torn tail goes to `results.jsonl.torn`, and the file is cut back to its last
/// whole line. Returns what was done, for the user.
fn repair_tail(path: &Path) -> anyhow::Result<Option<String>> {
    let Ok(bytes) = std::fs::read(path) else { return Ok(None) };
    if bytes.is_empty() || bytes.ends_with(b"\n") {
        return Ok(None);
    }
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let torn_path = path.with_extension("jsonl.torn");
    let mut torn = std::fs::OpenOptions::new().create(true).append(true).open(&torn_path)?;
    torn.write_all(&bytes[keep..])?;
    torn.write_all(b"\n")?;
    std::fs::OpenOptions::new().write(true).open(path)?.set_len(keep as u64)?;
    Ok(Some(format!(
        "{}: its last line was torn (a crash while writing); moved it to {} ({} bytes) and kept the {} whole lines",
        path.display(),
        torn_path.display(),
        bytes.len() - keep,
        bytes[..keep].iter().filter(|&&b| b == b'\n').count()
    )))
}

/// The records of a results file by key, one per job (a job run again, as it had failed,
/// counts by its last record), and the numbers of the lines that are no record (from 1).
fn read_records(path: &Path) -> (BTreeMap<String, Record>, Vec<usize>) {
    let text = dina::text::read_text(path).unwrap_or_default();
    let mut last: BTreeMap<String, Record> = BTreeMap::new();
    let mut bad = Vec::new();
    for (n, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        match serde_json::from_str::<Record>(line) {
            Ok(r) if r.scores.as_ref().is_none_or(plausible) => {
                last.insert(r.key.clone(), r);
            }
            _ => bad.push(n + 1),
        }
    }
    (last, bad)
}

/// Scores within their ranges (a hand-edited or foreign line may hold anything).
fn plausible(s: &Scores) -> bool {
    let unit = |x: Option<f64>| x.is_none_or(|x| (0.0..=1.0).contains(&x));
    let non_negative = |x: Option<f64>| x.is_none_or(|x| x >= 0.0 && x.is_finite());
    unit(s.precision)
        && unit(s.recall)
        && unit(s.f1)
        && non_negative(Some(s.penetration_cm3))
        && s.dv_cm3.is_finite()
        && non_negative(s.ibs_difference)
        && non_negative(s.ibs_zhao)
}

/// A note on the lines of `path` that are no record, if any.
fn bad_lines_note(path: &Path, bad: &[usize]) -> Option<String> {
    let shown: Vec<String> = bad.iter().take(10).map(|n| n.to_string()).collect();
    (!bad.is_empty()).then(|| {
        format!(
            "{}: {} line(s) are not dina eval records (line {}{}: not JSON, another program's, or scores out of range); they are ignored and their jobs run again",
            path.display(),
            bad.len(),
            shown.join(", "),
            if bad.len() > shown.len() { ", ..." } else { "" }
        )
    })
}

/// `dina eval merge`: the records of every part, a job in several keeping its last record,
/// written whole to OUT/results.jsonl (a part may be that file itself), and the table.
fn merge(parts: &[PathBuf], out: &Path) -> anyhow::Result<()> {
    anyhow::ensure!(!parts.is_empty(), "dina eval merge: give the results.jsonl files to merge");
    let mut all: BTreeMap<String, Record> = BTreeMap::new();
    for p in parts {
        anyhow::ensure!(p.is_file(), "{}: no such results file", p.display());
        let (records, bad) = read_records(p);
        anyhow::ensure!(
            !records.is_empty(),
            "{}: holds no dina eval records (one JSON record per line); is it a results.jsonl?",
            p.display()
        );
        if let Some(note) = bad_lines_note(p, &bad) {
            eprintln!("warning: {note}");
        }
        all.extend(records);
    }
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let _lock = lock::lock(out)?;
    let results = out.join("results.jsonl");
    let tmp = out.join(format!("results.jsonl.tmp{}", std::process::id()));
    let mut text = String::new();
    for r in all.values() {
        text += &(serde_json::to_string(r)? + "\n");
    }
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, &results))
        .with_context(|| format!("{}: cannot write", results.display()))?;
    let records: Vec<Record> = all.into_values().collect();
    write_tables(out, &records, None, "merged")
}

/// `--out`'s files (the results, the tables, the recorded pairs) against the manifest and the
/// demo files and targets it names, before the work.
fn check_files(
    manifest_path: &Path,
    manifest: &Manifest,
    base: &Path,
    out: &Path,
    record: &[usize],
) -> anyhow::Result<()> {
    let mut files = super::outputs::Files::default();
    files.input("the manifest", manifest_path);
    for (k, p) in manifest.pair.iter().enumerate() {
        files.input(format!("pair {k}'s demo"), &base.join(&p.demo));
        if let Ok(MeshSource::File(t)) = MeshSource::parse(&p.target, base) {
            files.input(format!("pair {k}'s target"), &t);
        }
    }
    for (j, l) in manifest.library.iter().enumerate() {
        if let Ok(MeshSource::File(t)) = MeshSource::parse(&l.target, base) {
            files.input(format!("library {j}'s target"), &t);
        }
    }
    let mut names: Vec<String> =
        ["results.jsonl", "results.jsonl.torn", "table.md", "table.csv"].map(String::from).to_vec();
    for k in record {
        names.extend(manifest.seeds.iter().map(|seed| format!("pair-{k}-seed-{seed}.rrd")));
    }
    files.folder_output("--out", out, names)?;
    files.check()
}

pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    if let Some(EvalCommand::Merge { parts, out }) = &args.command {
        return merge(parts, out);
    }
    let manifest_path = args.manifest.ok_or_else(|| anyhow!("give a manifest: dina eval MANIFEST.toml"))?;
    let text = dina::text::read_text(&manifest_path)
        .with_context(|| format!("{}: cannot read the manifest", manifest_path.display()))?;
    let manifest: Manifest =
        toml::from_str(&text).map_err(|e| anyhow!("{}: {}", manifest_path.display(), e.to_string().trim_end()))?;
    let m = manifest_path.display();
    for (what, n, max) in [
        ("[[pair]] entries", manifest.pair.len(), MAX_PAIRS),
        ("[[library]] entries", manifest.library.len(), MAX_LIBRARIES),
        ("seeds", manifest.seeds.len(), MAX_SEEDS),
        ("variants", manifest.variants.as_ref().map_or(0, |v| v.len()), MAX_VARIANTS),
    ] {
        anyhow::ensure!(n <= max, "{m}: {n} {what}; at most {max} (split the evaluation into several manifests)");
    }
    let names: Vec<String> =
        // By default the variants of the paper's Table 2 (the paper preset, one_step@W and
        // the ContactOpt rows are asked for by name).
        manifest.variants.clone().unwrap_or_else(|| {
            VARIANTS
                .iter()
                .filter(|v| v.preset == dina::demo::preset::Preset::Ours && !["one_step", "c_rina_c", "contactopt_rough"].contains(&v.name))
                .map(|v| v.name.to_string())
                .collect()
        });
    let jobs_asked = (manifest.pair.len().saturating_mul(names.len()).saturating_add(manifest.library.len()))
        .saturating_mul(manifest.seeds.len());
    anyhow::ensure!(
        jobs_asked <= MAX_JOBS,
        "{m}: {jobs_asked} jobs (pairs x seeds x variants, and libraries x seeds); at most {MAX_JOBS} (split the evaluation into several manifests)"
    );
    for n in &names {
        if let Err(e) = variant(n) {
            bail!("{}: {e}", manifest_path.display());
        }
    }
    anyhow::ensure!(
        !manifest.pair.is_empty() || !manifest.library.is_empty(),
        "{m}: no [[pair]] or [[library]] entries"
    );
    anyhow::ensure!(!manifest.seeds.is_empty(), "{m}: seeds = []: give at least one seed (or leave seeds out for [0])");
    anyhow::ensure!(
        !names.is_empty() || manifest.pair.is_empty(),
        "{m}: variants = []: give at least one variant (or leave variants out for all)"
    );
    let duplicate = |items: Vec<String>| {
        let mut seen = std::collections::BTreeSet::new();
        items.into_iter().find(|i| !seen.insert(i.clone()))
    };
    if let Some(s) = duplicate(manifest.seeds.iter().map(|s| s.to_string()).collect()) {
        bail!("{m}: seed {s} is listed twice; each seed runs once");
    }
    if let Some(v) = duplicate(names.clone()) {
        bail!("{m}: variant '{v}' is listed twice; each variant runs once");
    }
    for (k, p) in manifest.pair.iter().enumerate() {
        if let Some(s) = p.scale {
            anyhow::ensure!(s > 0.0 && s.is_finite(), "{m}: pair {k}: scale = {s}; it must be a positive number");
        }
        if let Some(j) =
            manifest.pair[..k].iter().position(|q| q.demo == p.demo && q.target == p.target && q.scale == p.scale)
        {
            bail!("{m}: pairs {j} and {k} are the same (demo, target and scale); each pair runs once");
        }
    }
    for (j, l) in manifest.library.iter().enumerate() {
        if let Some(s) = l.scale {
            anyhow::ensure!(s > 0.0 && s.is_finite(), "{m}: library {j}: scale = {s}; it must be a positive number");
        }
    }
    if let Some(&k) = args.record_pairs.iter().find(|&&k| k >= manifest.pair.len()) {
        bail!("--record-pairs: no pair {k}; the manifest has {} (from 0)", manifest.pair.len());
    }
    let env = |name: &str| std::env::var(name).ok();
    let sh = super::shard::shard(args.shard.as_deref(), &env).map_err(|e| anyhow!(e))?;
    let (shard, shards) = (sh.index, sh.count);
    // The tasks of an array job share one --out: each writes a folder of its own in it.
    let out = match sh.slurm_task {
        Some(task) => {
            let out = args.out.join(format!("shard-{shard}-of-{shards}"));
            eprintln!("SLURM array task {task}: shard {shard} of {shards}, results in {}", out.display());
            out
        }
        None => args.out.clone(),
    };
    let base = manifest_path.parent().unwrap_or(Path::new(".")).to_path_buf();
    check_files(&manifest_path, &manifest, &base, &out, &args.record_pairs)?;
    std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create the output folder", out.display()))?;
    let _lock = lock::lock(&out)?;
    let results = out.join("results.jsonl");
    if let Some(note) = repair_tail(&results)? {
        eprintln!("note: {note}");
    }
    let (previous, unreadable) = read_records(&results);
    if let Some(note) = bad_lines_note(&results, &unreadable) {
        eprintln!("warning: {note}");
    }
    // Every pair's and library's inputs, read and hashed before any job runs; all the bad ones
    // are listed at once.
    let progress = bar(manifest.pair.len() + manifest.library.len(), "inputs {bar:40} {pos}/{len} pairs, {eta} left");
    let checked: Vec<Result<PairInputs, String>> =
        manifest.pair.par_iter().map(|p| (check_pair(&base, p), progress.inc(1)).0).collect();
    let checked_libraries: Vec<Result<LibraryInputs, String>> =
        manifest.library.iter().map(|l| (check_library(&base, l), progress.inc(1)).0).collect();
    progress.finish_and_clear();
    // (the entry's place, what is wrong with it)
    let mut bad: Vec<(usize, String)> = Vec::new();
    for (k, (p, c)) in manifest.pair.iter().zip(&checked).enumerate() {
        if let Err(e) = c {
            bad.push((k, format!("pair {k} ({} on {}): {e}", p.demo, p.target)));
        }
    }
    for (j, (l, c)) in manifest.library.iter().zip(&checked_libraries).enumerate() {
        if let Err(e) = c {
            bad.push((manifest.pair.len() + j, format!("library {j} (target {}): {e}", l.target)));
        }
    }
    let refuse = |mut bad: Vec<(usize, String)>, entries: usize| -> anyhow::Error {
        bad.sort();
        anyhow!(
            "{m}: {} of {entries} entries cannot run (no job was run):\n{}",
            bad.len(),
            bad.iter().map(|(_, b)| format!("- {b}")).collect::<Vec<_>>().join("\n")
        )
    };
    let entries = manifest.pair.len() + manifest.library.len();
    // The jobs of the good entries (the bad ones are refused below, after their meshes are read).
    let pairs: Vec<Option<PairInputs>> = checked.into_iter().map(Result::ok).collect();
    let libraries: Vec<Option<LibraryInputs>> = checked_libraries.into_iter().map(Result::ok).collect();
    let mut pair_jobs = Vec::new();
    for (k, (e, p)) in manifest.pair.iter().zip(&pairs).enumerate() {
        let Some(p) = p else { continue };
        for &seed in &manifest.seeds {
            for n in &names {
                let key = content::pair_key(&p.demo_digest, &p.target_digest, e.scale, seed, n);
                pair_jobs.push(PairJob { index: pair_jobs.len(), pair: k, seed, variant: n.clone(), key });
            }
        }
    }
    // Library jobs are numbered after the pairs' (for the shards).
    let mut library_jobs = Vec::new();
    for (j, (l, inputs)) in manifest.library.iter().zip(&libraries).enumerate() {
        let Some(inputs) = inputs else { continue };
        for &seed in &manifest.seeds {
            let key = content::library_key(&inputs.digests, &inputs.target_digest, l.scale, seed, &l.variant());
            library_jobs.push(LibraryJob { index: pair_jobs.len() + library_jobs.len(), library: j, seed, key });
        }
    }
    pair_jobs.retain(|job| job.index % shards == shard);
    library_jobs.retain(|job| job.index % shards == shard);
    // The jobs of this shard, each with its place in the manifest now: the table's.
    let table_jobs: Vec<(String, usize)> = pair_jobs
        .iter()
        .map(|j| (j.key.clone(), j.pair))
        .chain(library_jobs.iter().map(|j| (j.key.clone(), manifest.pair.len() + j.library)))
        .collect();

    // Jobs that failed are run again (their input may have been fixed since).
    let done = |key: &str| previous.get(key).is_some_and(|r| r.scores.is_some());
    let shard_jobs = pair_jobs.len() + library_jobs.len();
    pair_jobs.retain(|job| !done(&job.key));
    library_jobs.retain(|job| !done(&job.key));
    eprintln!(
        "dina eval: {} pairs x {} seeds x {} variants; {} jobs to run in this shard ({} already done)",
        manifest.pair.len(),
        manifest.seeds.len(),
        names.len(),
        pair_jobs.len() + library_jobs.len(),
        shard_jobs - pair_jobs.len() - library_jobs.len()
    );
    // The meshes of the pairs with jobs to run, read side by side before any job.
    let mut needed: Vec<usize> = pair_jobs.iter().map(|j| j.pair).collect();
    needed.dedup();
    let progress = bar(needed.len(), "meshes {bar:40} {pos}/{len} pairs, {eta} left");
    let loaded: Vec<(usize, anyhow::Result<PairFiles>)> =
        needed.par_iter().filter_map(|&k| Some((k, (read_pair(pairs[k].as_ref()?), progress.inc(1)).0))).collect();
    progress.finish_and_clear();
    let mut files: BTreeMap<usize, PairFiles> = BTreeMap::new();
    for (k, f) in loaded {
        match f {
            Ok(f) => {
                files.insert(k, f);
            }
            Err(e) => {
                let p = &manifest.pair[k];
                bad.push((k, format!("pair {k} ({} on {}): {e:#}", p.demo, p.target)));
            }
        }
    }
    if !bad.is_empty() {
        return Err(refuse(bad, entries));
    }
    let pairs: Vec<PairInputs> = pairs.into_iter().flatten().collect();
    let libraries: Vec<LibraryInputs> = libraries.into_iter().flatten().collect();
    let file = Mutex::new(
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&results)
            .with_context(|| format!("{}: cannot write", results.display()))?,
    );
    let progress = bar(pair_jobs.len() + library_jobs.len(), "eval {bar:40} {pos}/{len} jobs, {eta} left");
    let write_error = Mutex::new(None::<String>);
    // The variants of a (pair, seed) share the demo's interface.
    let cache = match (args.no_cache, dina::interface::cache::default_folder()) {
        (false, Some(folder)) => InterfaceCache::new(64).with_folder(folder),
        _ => InterfaceCache::new(64),
    };
    if args.keep_meshes {
        std::fs::create_dir_all(out.join("meshes"))
            .with_context(|| format!("{}: cannot create", out.join("meshes").display()))?;
    }
    // One write of the whole line: a crash leaves at most one torn line, at the end.
    let append = |record: &Record| {
        let line = serde_json::to_string(record).unwrap_or_default() + "\n";
        let mut f = file.lock().unwrap_or_else(|e| e.into_inner());
        if let Err(e) = f.write_all(line.as_bytes()).and_then(|_| f.flush()) {
            write_error.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(e.to_string());
        }
        progress.inc(1);
    };
    pair_jobs.par_iter().for_each(|job| {
        if interrupted().is_cancelled() {
            return;
        }
        let t0 = std::time::Instant::now();
        let (k, seed, v) = (job.pair, job.seed, &job.variant);
        let (p, inputs, f) = (&manifest.pair[k], &pairs[k], &files[&k]);
        // Named by the key too: another manifest's job of the same index never overwrites it.
        let mesh_name = format!("meshes/pair-{k}-seed-{seed}-{v}-{}.obj", &job.key[..12]);
        let outcome = (|| -> anyhow::Result<Scores> {
            let mut demo = inputs.demo.clone();
            // The seed draws the target's pose, the demo's samples and RINA's restarts.
            demo.interface.seed = seed;
            let target = f.target.transformed(&content::target_pose(&inputs.target_digest, p.scale, seed));
            let options = Options { variant: variant(v).map_err(|e| anyhow!(e))?, ..Options::default() };
            let analogy = Analogy::from_loaded(&demo, f.anchor.clone(), f.source.clone(), target, &options, &cache)?;
            let outcome = analogy.run(&dina::optimise::Silent);
            if args.keep_meshes {
                let comment = format!("dina eval: pair {k} ({} on {}), seed {seed}, variant {v}", p.demo, p.target);
                dina::mesh::write::write_mesh(&out.join(&mesh_name), &analogy.final_mesh(&outcome), &comment)?;
            }
            outcome.final_scores().copied().ok_or_else(|| anyhow!("no scores"))
        })();
        let (scores, error) = match outcome {
            Ok(s) => (Some(s), None),
            Err(e) => (None, Some(format!("{e:#}"))),
        };
        let mesh = (args.keep_meshes && scores.is_some()).then_some(mesh_name);
        let size_ratio = {
            let (t, s) = (radius(&f.target) * p.scale.unwrap_or(1.0), radius(&f.source));
            (s > 0.0).then(|| t / s)
        };
        let record = Record {
            key: job.key.clone(),
            pair: k,
            demo: p.demo.clone(),
            target: p.target.clone(),
            seed,
            variant: v.clone(),
            scores,
            error,
            mesh,
            size_ratio,
            ranking: None,
            seconds: t0.elapsed().as_secs_f64(),
        };
        append(&record);
    });
    library_jobs.par_iter().for_each(|job| {
        if interrupted().is_cancelled() {
            return;
        }
        let t0 = std::time::Instant::now();
        let l = &manifest.library[job.library];
        let index = manifest.pair.len() + job.library;
        let result = library_job(l, &libraries[job.library], job.seed, &cache);
        let (scores, error, ranking, winner) = match result {
            Ok((s, ranking, winner)) => (s, None, Some(ranking), winner),
            Err(e) => (None, Some(format!("library {}: {e:#}", job.library)), None, String::new()),
        };
        let record = Record {
            key: job.key.clone(),
            pair: index,
            demo: winner,
            target: l.target.clone(),
            seed: job.seed,
            variant: l.variant(),
            scores,
            error,
            mesh: None,
            size_ratio: None,
            ranking,
            seconds: t0.elapsed().as_secs_f64(),
        };
        append(&record);
    });
    progress.finish_and_clear();
    let mut warnings = cache.warnings();
    warnings.dedup();
    for w in warnings {
        eprintln!("warning: {w}");
    }
    if let Some(e) = write_error.into_inner().unwrap_or(None) {
        bail!("{}: writing results failed ({e})", results.display());
    }
    // Each pair once, however often it is listed.
    let mut record_pairs = args.record_pairs.clone();
    record_pairs.sort_unstable();
    record_pairs.dedup();
    for &k in &record_pairs {
        let (p, inputs) = (&manifest.pair[k], &pairs[k]);
        for &seed in &manifest.seeds {
            if interrupted().is_cancelled() {
                break;
            }
            let path = out.join(format!("pair-{k}-seed-{seed}.rrd"));
            let mut demo = inputs.demo.clone();
            demo.interface.seed = seed;
            let transform = content::target_pose(&inputs.target_digest, p.scale, seed);
            let target = Object { mesh: inputs.target.clone(), transform };
            let settings = super::run::RunSettings::of(demo, target, p.target.clone(), Some(path.clone()));
            super::run::execute(&settings)?;
            say!("recording: {}", path.display());
        }
    }
    // The table of this manifest's jobs (of this shard) alone, each at its place in it now.
    let (mut stored, _) = read_records(&results);
    let mut records: Vec<Record> = Vec::new();
    for (key, place) in &table_jobs {
        if let Some(mut r) = stored.remove(key) {
            r.pair = *place;
            records.push(r);
        }
    }
    if !stored.is_empty() {
        eprintln!(
            "note: {} holds {} record(s) of jobs this manifest (or this shard) does not have: another manifest's, or of inputs changed since; they are kept there and left out of the table",
            results.display(),
            stored.len()
        );
    }
    write_tables(&out, &records, Some(&names), &manifest_path.display().to_string())?;
    if interrupted().is_cancelled() {
        return Err(super::run::Interrupted {
            step: None,
            what: format!("{} holds the jobs that finished; run the same command to go on", results.display()),
        }
        .into());
    }
    let failed: Vec<&Record> = records.iter().filter(|r| r.scores.is_none()).collect();
    if !failed.is_empty() {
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
            records.len(),
            results.display()
        );
    }
    Ok(())
}

/// A progress bar of `len` steps.
fn bar(len: usize, template: &str) -> indicatif::ProgressBar {
    indicatif::ProgressBar::new(len as u64).with_style(
        indicatif::ProgressStyle::with_template(template).unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    )
}

/// The SVG plots beside the tables: the distribution of F1, V and the IBS difference per
/// variant, and F1 against the target's size over the source's.
fn write_plots(out: &Path, records: &[Record], names: &[String]) -> anyhow::Result<()> {
    use dina::plots::{ecdf, scatter, Series};
    // One series per variant, of what `f` finds in each of its records.
    fn per_variant<T>(records: &[Record], names: &[String], f: impl Fn(&Record) -> Option<T>) -> Vec<Series<T>> {
        names
            .iter()
            .map(|n| Series {
                name: n.clone(),
                data: records.iter().filter(|r| &r.variant == n).filter_map(&f).collect(),
            })
            .collect()
    }
    let series = |f: fn(&Scores) -> Option<f64>| per_variant(records, names, |r| r.scores.as_ref().and_then(f));
    let plots = [
        ("plot_f1.svg", ecdf("Contact F1 per variant", "contact F1 (2 mm)", &series(|s| s.f1))),
        (
            "plot_penetration.svg",
            ecdf("Penetration volume per variant", "V (cm^3, 5 mm voxels)", &series(|s| Some(s.penetration_cm3))),
        ),
        ("plot_ibs.svg", ecdf("IBS difference per variant", "IBS difference", &series(|s| s.ibs_difference))),
    ];
    for (name, svg) in plots {
        std::fs::write(out.join(name), svg).with_context(|| format!("{}: cannot write", out.join(name).display()))?;
    }
    let points = per_variant(records, names, |r| Some((r.size_ratio?, r.scores.as_ref()?.f1?)));
    let svg = scatter("F1 against the target's size", "target size / source size", "contact F1", &points);
    std::fs::write(out.join("plot_f1_vs_size.svg"), svg)?;
    Ok(())
}

/// Means per variant, in the paper's layout (markdown and CSV).
fn write_tables(out: &Path, records: &[Record], order: Option<&[String]>, source: &str) -> anyhow::Result<()> {
    let mut by: BTreeMap<String, Vec<&Scores>> = BTreeMap::new();
    let mut failed: BTreeMap<String, usize> = BTreeMap::new();
    for r in records {
        match &r.scores {
            Some(s) => by.entry(r.variant.clone()).or_default().push(s),
            None => *failed.entry(r.variant.clone()).or_default() += 1,
        }
    }
    let pairs = records.iter().map(|r| r.pair).collect::<std::collections::BTreeSet<_>>().len();
    let seeds = records.iter().map(|r| r.seed).collect::<std::collections::BTreeSet<_>>().len();
    let names: Vec<String> = match order {
        // The manifest's variants, then its library jobs' row.
        Some(o) => {
            let mut names = o.to_vec();
            let libraries: std::collections::BTreeSet<&String> =
                records.iter().map(|r| &r.variant).filter(|v| v.starts_with("library")).collect();
            names.extend(libraries.into_iter().cloned());
            names
        }
        // The known variants in their order, then those with settings (`dina@starts=3`).
        None => {
            let mut names: Vec<String> =
                VARIANTS.iter().map(|v| v.name.to_string()).filter(|n| by.contains_key(n)).collect();
            names.extend(by.keys().filter(|n| !names.contains(n)).cloned().collect::<Vec<_>>());
            names
        }
    };
    // Means over the runs where the measure is defined (an F1 with no demo contact is not).
    let mean = |v: &[&Scores], f: fn(&Scores) -> Option<f64>| {
        let xs: Vec<f64> = v.iter().filter_map(|s| f(s)).filter(|x| x.is_finite()).collect();
        if xs.is_empty() {
            f64::NAN
        } else {
            xs.iter().sum::<f64>() / xs.len() as f64
        }
    };
    let mut md = format!(
        "Evaluation of {source}: {pairs} pairs, {seeds} seed(s); means over the runs of each variant.\n\n\
         | variant | runs | failed | F1 undefined | precision | recall | F1 | V (cm^3) | abs dV (cm^3) | IBS difference | IBS difference [15] |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    let mut csv = String::from(
        "variant,pairs,seeds,runs,failed,f1_undefined,precision,recall,f1,penetration_cm3,dv_cm3,ibs_difference,ibs_zhao\n",
    );
    for n in &names {
        let v = by.get(n).cloned().unwrap_or_default();
        let f = failed.get(n).copied().unwrap_or(0);
        let undefined = v.iter().filter(|s| s.f1.is_none()).count();
        let cols = [
            mean(&v, |s| s.precision),
            mean(&v, |s| s.recall),
            mean(&v, |s| s.f1),
            mean(&v, |s| Some(s.penetration_cm3)),
            mean(&v, |s| Some(s.dv_cm3)),
            mean(&v, |s| s.ibs_difference),
            mean(&v, |s| s.ibs_zhao),
        ];
        md += &format!(
            "| {n} | {} | {f} | {undefined} | {} |\n",
            v.len(),
            // A mean over no defined run is "n/a", not NaN.
            cols.iter()
                .zip([3, 3, 3, 2, 2, 4, 4])
                .map(|(c, p)| if c.is_finite() { format!("{c:.p$}") } else { "n/a".into() })
                .collect::<Vec<_>>()
                .join(" | ")
        );
        csv += &format!(
            "{n},{pairs},{seeds},{},{f},{undefined},{}\n",
            v.len(),
            cols.iter()
                .map(|c| if c.is_finite() { format!("{c:.6}") } else { String::new() })
                .collect::<Vec<_>>()
                .join(",")
        );
    }
    md += "\nVariants: ";
    if names.iter().any(|n| n.starts_with("library")) {
        md += "`library` (and `library:NAME`) a target against a library of demos (dina's defaults from every demo, the winner by the lowest final objective per ITF point, scored against its own demo); ";
    }
    md += &VARIANTS.iter().map(|v| format!("`{}` {}", v.name, v.about)).collect::<Vec<_>>().join("; ");
    md += ".\n";
    for (name, text) in [("table.md", &md), ("table.csv", &csv)] {
        std::fs::write(out.join(name), text).with_context(|| format!("{}: cannot write", out.join(name).display()))?;
    }
    write_plots(out, records, &names)?;
    say!("{md}");
    say!("results: {}, table: {}", out.join("results.jsonl").display(), out.join("table.md").display());
    Ok(())
}
