//! `dina eval MANIFEST`: the paper's evaluation (section 4.1, Table 2) over demo x target pairs
//! and variants of the pipeline. Jobs (pair x seed x variant) run in parallel; each result is
//! appended to `results.jsonl` as it finishes, and a rerun skips the jobs already there, so an
//! interrupted evaluation loses nothing. `--shard K/N` runs every N-th job (cluster arrays);
//! `dina eval merge` joins the parts. The table (markdown and CSV) averages every variant.

use super::INTERRUPTED;
use anyhow::{anyhow, bail, Context};
use clap::{Args, Subcommand};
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
use std::sync::atomic::Ordering;
use std::sync::Mutex;

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct EvalArgs {
    /// The manifest (TOML): `seeds`, `variants` and `[[pair]]` entries with `demo`, `target`
    /// and an optional `scale` (see the README).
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

/// The target's random pose for a pair and seed: uniform rotation, up to 20 cm away.
fn target_pose(pair: usize, seed: u64) -> Matrix4<f64> {
    let mut rng = dina::sampling::rng(seed, 5000 + pair as u64);
    let r = dina::geometry::pose::uniform_rotation(&mut rng);
    let t = nalgebra::Vector3::from_fn(|_, _| 0.2 * (rand::Rng::random::<f64>(&mut rng) - 0.5));
    nalgebra::Isometry3::from_parts(t.into(), r).to_homogeneous()
}

/// A pair's files, read once for all its seeds and variants (the target in its own frame).
struct PairFiles {
    demo: Demo,
    anchor: dina::demo::LoadedAnchor,
    source: dina::mesh::Mesh,
    target: dina::mesh::Mesh,
}

fn read_pair(base: &Path, k: usize, e: &PairEntry) -> anyhow::Result<PairFiles> {
    let demo = Demo::load(&base.join(&e.demo))?;
    let anchor =
        demo.anchor.load(DEFAULT_WELD_TOLERANCE).with_context(|| format!("{}: anchor", demo.path.display()))?;
    let source = demo.source.mesh(DEFAULT_WELD_TOLERANCE)?.0;
    let mesh = MeshSource::parse(&e.target, base).map_err(|m| anyhow!("pair {k}: target: {m}"))?;
    let target = Object { mesh, transform: Matrix4::identity() }.mesh(DEFAULT_WELD_TOLERANCE)?.0;
    Ok(PairFiles { demo, anchor, source, target })
}

/// The target's pose in pair (or library job) `k` for a seed: random, then scaled by `scale`.
fn target_transform(k: usize, scale: Option<f64>, seed: u64) -> anyhow::Result<Matrix4<f64>> {
    let mut transform = target_pose(k, seed);
    if let Some(s) = scale {
        anyhow::ensure!(s > 0.0 && s.is_finite(), "pair {k}: scale must be a positive number");
        transform *= Matrix4::new_scaling(s);
    }
    Ok(transform)
}

/// One library job: every demo of the library (less the target's own, when asked) on the
/// target in its random pose; the winner's scores, the ranking and the winner's path.
fn library_job(
    base: &Path,
    index: usize,
    l: &LibraryEntry,
    seed: u64,
    cache: &InterfaceCache,
) -> anyhow::Result<(Option<Scores>, Vec<Ranked>, String)> {
    let mut files = Vec::new();
    for d in &l.demos {
        let spec = base.join(d);
        files.extend(super::library::demo_files(&spec.display().to_string())?);
    }
    let target_path = MeshSource::parse(&l.target, base).map_err(|m| anyhow!("library {index}: target: {m}"))?;
    let same_file = |a: &Path, b: &Path| a.canonicalize().ok().is_some_and(|a| b.canonicalize().ok() == Some(a));
    let mut demos = Vec::new();
    for f in files {
        let mut demo = Demo::load(&f)?;
        let own = match (&demo.source.mesh, &target_path) {
            (MeshSource::File(a), MeshSource::File(b)) => same_file(a, b),
            (a, b) => a == b,
        };
        if l.leave_out_own && own {
            continue;
        }
        demo.interface.seed = seed;
        demos.push(demo);
    }
    anyhow::ensure!(!demos.is_empty(), "library {index}: no demo left (all were of the target itself?)");
    let transform = target_transform(index, l.scale, seed)?;
    let target = Object { mesh: target_path, transform }.mesh(DEFAULT_WELD_TOLERANCE)?.0;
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
    let winner = library.winner().ok_or_else(|| anyhow!("library {index}: every demo failed"))?;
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

/// The records of a results file, one per job: a job run again (it had failed) counts by its
/// last record.
fn read_records(path: &Path) -> Vec<Record> {
    let all: Vec<Record> = dina::text::read_text(path)
        .map(|t| t.lines().filter_map(|l| serde_json::from_str(l).ok()).collect())
        .unwrap_or_default();
    let mut last: BTreeMap<String, Record> = BTreeMap::new();
    for r in all {
        last.insert(r.key.clone(), r);
    }
    last.into_values().collect()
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
    if let Some(EvalCommand::Merge { parts, out }) = args.command {
        anyhow::ensure!(!parts.is_empty(), "dina eval merge: give the results.jsonl files to merge");
        let mut all: BTreeMap<String, Record> = BTreeMap::new();
        for p in &parts {
            anyhow::ensure!(p.is_file(), "{}: no such results file", p.display());
            let records = read_records(p);
            anyhow::ensure!(
                !records.is_empty(),
                "{}: holds no dina eval records (one JSON record per line); is it a results.jsonl?",
                p.display()
            );
            for r in records {
                all.insert(r.key.clone(), r);
            }
        }
        std::fs::create_dir_all(&out).with_context(|| format!("{}: cannot create", out.display()))?;
        let mut f = std::fs::File::create(out.join("results.jsonl"))?;
        for r in all.values() {
            writeln!(f, "{}", serde_json::to_string(r)?)?;
        }
        let records: Vec<Record> = all.into_values().collect();
        return write_tables(&out, &records, None, "merged");
    }
    let manifest_path = args.manifest.ok_or_else(|| anyhow!("give a manifest: dina eval MANIFEST.toml"))?;
    let text = dina::text::read_text(&manifest_path)
        .with_context(|| format!("{}: cannot read the manifest", manifest_path.display()))?;
    let manifest: Manifest =
        toml::from_str(&text).map_err(|e| anyhow!("{}: {}", manifest_path.display(), e.to_string().trim_end()))?;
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
    for n in &names {
        if let Err(e) = variant(n) {
            bail!("{}: {e}", manifest_path.display());
        }
    }
    let m = manifest_path.display();
    anyhow::ensure!(
        !manifest.pair.is_empty() || !manifest.library.is_empty(),
        "{m}: no [[pair]] or [[library]] entries"
    );
    anyhow::ensure!(!manifest.seeds.is_empty(), "{m}: seeds = []: give at least one seed (or leave seeds out for [0])");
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
    // Each job is a whole analogy: far more than this is years of work, and its list alone fills memory.
    const MAX_JOBS: usize = 1_000_000;
    let jobs = (manifest.pair.len().saturating_mul(names.len()).saturating_add(manifest.library.len()))
        .saturating_mul(manifest.seeds.len());
    anyhow::ensure!(
        jobs <= MAX_JOBS,
        "{m}: ({} pairs x {} variants + {} libraries) x {} seeds = {jobs} jobs; at most {MAX_JOBS} (split the manifest, or use fewer seeds)",
        manifest.pair.len(),
        names.len(),
        manifest.library.len(),
        manifest.seeds.len()
    );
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
    let results = out.join("results.jsonl");
    if let Some(note) = repair_tail(&results)? {
        eprintln!("note: {note}");
    }
    // Jobs that failed are run again (their input may have been fixed since).
    let done: std::collections::HashSet<String> =
        read_records(&results).into_iter().filter(|r| r.scores.is_some()).map(|r| r.key).collect();
    let mut jobs = Vec::new();
    for (k, p) in manifest.pair.iter().enumerate() {
        for &seed in &manifest.seeds {
            for n in &names {
                jobs.push((k, p.clone(), seed, n.clone()));
            }
        }
    }
    let key = |k: usize, p: &PairEntry, seed: u64, v: &str| {
        format!("{k}|{}|{}|{}|{seed}|{v}", p.demo, p.target, p.scale.unwrap_or(1.0))
    };
    let pair_jobs = jobs.len();
    let todo: Vec<_> = jobs
        .into_iter()
        .enumerate()
        .filter(|(i, _)| i % shards == shard)
        .map(|(_, j)| j)
        .filter(|(k, p, seed, v)| !done.contains(&key(*k, p, *seed, v)))
        .collect();
    // Library jobs are numbered after the pairs' (for the shards and the targets' poses).
    let library_key = |j: usize, l: &LibraryEntry, seed: u64| {
        format!("L{j}|{}|{}|{seed}|{}", l.target, l.scale.unwrap_or(1.0), l.variant())
    };
    let library_todo: Vec<(usize, LibraryEntry, u64)> = manifest
        .library
        .iter()
        .enumerate()
        .flat_map(|(j, l)| manifest.seeds.iter().map(move |&seed| (j, l.clone(), seed)))
        .enumerate()
        .filter(|(i, _)| (pair_jobs + i) % shards == shard)
        .map(|(_, job)| job)
        .filter(|(j, l, seed)| !done.contains(&library_key(*j, l, *seed)))
        .collect();
    eprintln!(
        "dina eval: {} pairs x {} seeds x {} variants; {} jobs to run in this shard ({} already done)",
        manifest.pair.len(),
        manifest.seeds.len(),
        names.len(),
        todo.len(),
        done.len()
    );
    let file = Mutex::new(
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&results)
            .with_context(|| format!("{}: cannot write", results.display()))?,
    );
    let progress = indicatif::ProgressBar::new((todo.len() + library_todo.len()) as u64).with_style(
        indicatif::ProgressStyle::with_template("eval {bar:40} {pos}/{len} jobs, {eta} left")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let write_error = Mutex::new(None::<String>);
    let files: Vec<std::sync::OnceLock<Result<PairFiles, String>>> =
        manifest.pair.iter().map(|_| std::sync::OnceLock::new()).collect();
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
    todo.par_iter().for_each(|(k, p, seed, v)| {
        if INTERRUPTED.load(Ordering::Relaxed) {
            return;
        }
        let t0 = std::time::Instant::now();
        // Isolated: a pair's meshes are read side by side, from rayon's workers.
        let files = files[*k]
            .get_or_init(|| dina::parallel::isolated(|| read_pair(&base, *k, p).map_err(|e| format!("{e:#}"))));
        let mesh_name = format!("meshes/pair-{k}-seed-{seed}-{v}.obj");
        let outcome = files.as_ref().map_err(|e| anyhow!("{e}")).and_then(|f| {
            let mut demo = f.demo.clone();
            // The seed draws the target's pose, the demo's samples and RINA's restarts.
            demo.interface.seed = *seed;
            let target = f.target.transformed(&target_transform(*k, p.scale, *seed)?);
            let options = Options { variant: variant(v).map_err(|e| anyhow!(e))?, ..Options::default() };
            let analogy = Analogy::from_loaded(&demo, f.anchor.clone(), f.source.clone(), target, &options, &cache)?;
            let outcome = analogy.run(&dina::optimise::Silent);
            if args.keep_meshes {
                let comment = format!("dina eval: pair {k} ({} on {}), seed {seed}, variant {v}", p.demo, p.target);
                dina::mesh::write::write_mesh(&out.join(&mesh_name), &analogy.final_mesh(&outcome), &comment)?;
            }
            outcome.final_scores().copied().ok_or_else(|| anyhow!("no scores"))
        });
        let (scores, error) = match outcome {
            Ok(s) => (Some(s), None),
            Err(e) => (None, Some(format!("{e:#}"))),
        };
        let mesh = (args.keep_meshes && scores.is_some()).then_some(mesh_name);
        let size_ratio = files.as_ref().ok().and_then(|f| {
            let scale = p.scale.unwrap_or(1.0);
            let (t, s) = (radius(&f.target) * scale, radius(&f.source));
            (s > 0.0).then(|| t / s)
        });
        let record = Record {
            key: key(*k, p, *seed, v),
            pair: *k,
            demo: p.demo.clone(),
            target: p.target.clone(),
            seed: *seed,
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
    library_todo.par_iter().for_each(|(j, l, seed)| {
        if INTERRUPTED.load(Ordering::Relaxed) {
            return;
        }
        let t0 = std::time::Instant::now();
        let index = manifest.pair.len() + j;
        let result = library_job(&base, index, l, *seed, &cache);
        let (scores, error, ranking, winner) = match result {
            Ok((s, ranking, winner)) => (s, None, Some(ranking), winner),
            Err(e) => (None, Some(format!("{e:#}")), None, String::new()),
        };
        let record = Record {
            key: library_key(*j, l, *seed),
            pair: index,
            demo: winner,
            target: l.target.clone(),
            seed: *seed,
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
    if let Some(e) = write_error.into_inner().unwrap_or(None) {
        bail!("{}: writing results failed ({e})", results.display());
    }
    for &k in &args.record_pairs {
        let Some(p) = manifest.pair.get(k) else {
            bail!("--record-pairs: no pair {k}; the manifest has {} (from 0)", manifest.pair.len())
        };
        for &seed in &manifest.seeds {
            if INTERRUPTED.load(Ordering::Relaxed) {
                break;
            }
            let path = out.join(format!("pair-{k}-seed-{seed}.rrd"));
            let mut demo = Demo::load(&base.join(&p.demo))?;
            demo.interface.seed = seed;
            let transform = target_transform(k, p.scale, seed)?;
            let mesh = MeshSource::parse(&p.target, &base).map_err(|m| anyhow!("pair {k}: target: {m}"))?;
            let settings =
                super::run::RunSettings::of(demo, Object { mesh, transform }, p.target.clone(), Some(path.clone()));
            super::run::execute(&settings)?;
            say!("recording: {}", path.display());
        }
    }
    let records: Vec<Record> = read_records(&results);
    write_tables(&out, &records, Some(&names), &manifest_path.display().to_string())?;
    if INTERRUPTED.load(Ordering::Relaxed) {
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
    std::fs::write(out.join("table.md"), &md)?;
    std::fs::write(out.join("table.csv"), &csv)?;
    write_plots(out, records, &names)?;
    say!("{md}");
    say!("results: {}, table: {}", out.join("results.jsonl").display(), out.join("table.md").display());
    Ok(())
}
