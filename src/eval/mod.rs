//! The paper's evaluation (section 4.1, Table 2) over demo x target pairs and variants of the
//! pipeline, as `dina eval` and `dina.eval` run it.
//!
//! The flow:
//! 1. *Plan*: [`Plan::load`] reads and checks the manifest ([`manifest`]) before anything is
//!    written.
//! 2. *Shard*: [`shard::shard`] picks this process's jobs (`K/N`, or the task of a SLURM array);
//!    [`Shard::folder`] is where it writes.
//! 3. *Prepare*: [`Evaluation::prepare`] locks the output folder ([`lock`]), repairs a torn
//!    `results.jsonl` ([`results`]), reads and hashes every pair's and library's inputs, all the
//!    bad ones listed at once ([`inputs`]), and gives each job (pair x seed x variant, library x
//!    seed) its key of content ([`content`]).
//! 4. *Resume*: the jobs whose key already has scores in `results.jsonl` are done; a failed
//!    job runs again, and a changed input changes the key, so its jobs run again.
//! 5. *Run*: [`Evaluation::run_jobs`] runs the rest in parallel, appending each record as it
//!    finishes, so an interrupted evaluation loses nothing.
//! 6. *Aggregate*: [`Evaluation::finish`] writes the tables (markdown, CSV) and plots of the
//!    manifest's jobs alone ([`table`]). [`merge`] joins the results of several shards.
//!
//! [`run`] does 3 to 6 in one call. Progress and notes go to a [`Progress`]; the work stops at
//! its next job when the [`Cancel`] token is set.

pub mod content;
mod inputs;
mod jobs;
mod lock;
pub mod manifest;
pub mod results;
pub mod shard;
pub mod table;

pub use manifest::{LibraryEntry, PairEntry, Plan};
pub use results::{merge, read_records, Ranked, Record};
pub use shard::Shard;
pub use table::{Row, Table};

use crate::cancel::Cancel;
use crate::demo::{Demo, MeshSource, Object};
use crate::interface::cache::InterfaceCache;
use inputs::{InputError, LibraryInputs, PairFiles, PairInputs};
use jobs::{LibraryJob, PairJob};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why an evaluation stopped. The messages are the ones `dina eval` prints.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The manifest, a file it names, a results file to merge or the shard cannot be used;
    /// `problem` says what to do. Nothing was run.
    #[error("{}{problem}", file.as_ref().map(|f| format!("{}: ", f.display())).unwrap_or_default())]
    Input { file: Option<PathBuf>, problem: String },
    /// The output folder, or a file in it, cannot be made or written.
    #[error("{}: {what}", path.display())]
    Output {
        path: PathBuf,
        what: String,
        #[source]
        source: Option<std::io::Error>,
    },
    /// Another evaluation (`holder`: its process) is writing to the folder.
    #[error(
        "{}: another dina eval ({holder}) is writing to this folder; wait for it to finish, or give this one another --out",
        folder.display()
    )]
    Locked { folder: PathBuf, holder: String },
    /// The cancel token stopped the work; `results` holds the jobs that finished, and the same
    /// evaluation run again goes on from there.
    #[error("interrupted; {} holds the jobs that finished; run the same command to go on", results.display())]
    Interrupted { results: PathBuf },
}

impl EvalError {
    fn output(path: &Path, what: &str, source: std::io::Error) -> Self {
        EvalError::Output { path: path.to_path_buf(), what: what.into(), source: Some(source) }
    }
}

/// An error and its sources, joined by ": " (as the command line prints an error).
fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text += &format!(": {s}");
        source = s.source();
    }
    text
}

/// The parts of an evaluation that take a while, for a progress display.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Reading and hashing every entry's inputs (a step an entry).
    Inputs,
    /// Reading the meshes of the pairs with jobs to run (a step a pair).
    Meshes,
    /// The jobs (a step a job).
    Jobs,
}

/// The jobs of this shard, counted once the inputs are read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Counts {
    pub pairs: usize,
    pub seeds: usize,
    pub variants: usize,
    /// Jobs that this run runs.
    pub to_run: usize,
    /// Jobs of this shard whose results are already in `results.jsonl`.
    pub done: usize,
}

/// Where an evaluation reports what it does. Every method does nothing by default, so an
/// implementation takes what it shows; steps come from several threads at once.
pub trait Progress: Sync {
    /// A stage of `total` steps starts.
    fn start(&self, _stage: Stage, _total: usize) {}
    /// One step of the stage is done.
    fn step(&self, _stage: Stage) {}
    /// The stage is over.
    fn end(&self, _stage: Stage) {}
    /// The jobs of this shard are known (before any runs).
    fn planned(&self, _counts: &Counts) {}
    /// Something the user should know (a repaired results file, records left out of the table).
    fn note(&self, _text: &str) {}
    /// Something likely wrong that did not stop the work (unreadable result lines, the
    /// interface cache's warnings).
    fn warning(&self, _text: &str) {}
}

/// Reports nothing.
pub struct Silent;
impl Progress for Silent {}

/// How an evaluation runs, besides its manifest.
#[derive(Clone, Debug)]
pub struct Settings {
    /// The jobs this process runs.
    pub shard: Shard,
    /// Keep each job's result mesh in `OUT/meshes/`, named in its record.
    pub keep_meshes: bool,
    /// Compute every demo interface, ignoring the interface cache folder.
    pub no_cache: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings { shard: Shard::WHOLE, keep_meshes: false, no_cache: false }
    }
}

/// An evaluation under way: its folder locked, its inputs read and its jobs known.
pub struct Evaluation<'a> {
    plan: &'a Plan,
    out: PathBuf,
    results: PathBuf,
    settings: Settings,
    _lock: lock::FolderLock,
    pairs: Vec<PairInputs>,
    libraries: Vec<LibraryInputs>,
    files: BTreeMap<usize, PairFiles>,
    /// This run's jobs (those not done yet).
    pair_jobs: Vec<PairJob>,
    library_jobs: Vec<LibraryJob>,
    /// Every job of this shard (key, its entry's place in the manifest): the table's.
    table_jobs: Vec<(String, usize)>,
    counts: Counts,
}

/// A finished evaluation: the manifest's records (of this shard) and the table written.
#[derive(Debug)]
pub struct EvalOutput {
    pub out: PathBuf,
    pub results: PathBuf,
    pub records: Vec<Record>,
    pub table: Table,
    pub counts: Counts,
    /// The cancel token was set: some jobs did not run.
    pub interrupted: bool,
}

impl EvalOutput {
    /// The records of the jobs that failed (no scores).
    pub fn failed(&self) -> Vec<&Record> {
        self.records.iter().filter(|r| r.scores.is_none()).collect()
    }
}

/// The files an evaluation writes in `out` (the results, the tables, and the `recorded` pairs'
/// recordings, by name) checked against the manifest and the demo files and targets it names,
/// before the work: none is an input, and each can be written. `out_flag` names `out` in the
/// errors. [`run`] leaves this to its callers (the CLI, the Python package), which check all
/// their outputs at once.
pub fn check_files(
    plan: &Plan,
    out: &Path,
    out_flag: &str,
    recorded: impl IntoIterator<Item = String>,
) -> anyhow::Result<()> {
    let mut files = crate::outputs::Files::default();
    files.input("the manifest", &plan.path);
    for (k, p) in plan.pairs.iter().enumerate() {
        files.input(format!("pair {k}'s demo"), &plan.base.join(&p.demo));
        if let Ok(MeshSource::File(t)) = MeshSource::parse(&p.target, &plan.base) {
            files.input(format!("pair {k}'s target"), &t);
        }
    }
    for (j, l) in plan.libraries.iter().enumerate() {
        for d in l.demos.iter().map(|d| plan.base.join(d)).filter(|d| d.is_file()) {
            files.input(format!("library {j}'s demo"), &d);
        }
        if let Ok(MeshSource::File(t)) = MeshSource::parse(&l.target, &plan.base) {
            files.input(format!("library {j}'s target"), &t);
        }
    }
    let mut names: Vec<String> =
        ["results.jsonl", "results.jsonl.torn", "table.md", "table.csv"].map(String::from).to_vec();
    names.extend(recorded);
    files.folder_output(out_flag, out, names)?;
    files.check()
}

/// Runs the evaluation of `plan` in the folder `out` (made if absent): prepares it, runs the
/// jobs not done yet and writes the table. An interrupted evaluation writes its table too, then
/// is an [`EvalError::Interrupted`].
pub fn run(
    plan: &Plan,
    out: &Path,
    settings: &Settings,
    cancel: &Cancel,
    progress: &dyn Progress,
) -> Result<EvalOutput, EvalError> {
    let evaluation = Evaluation::prepare(plan, out, settings, progress)?;
    evaluation.run_jobs(cancel, progress)?;
    let finished = evaluation.finish(cancel, progress)?;
    if finished.interrupted {
        return Err(EvalError::Interrupted { results: finished.results });
    }
    Ok(finished)
}

impl<'a> Evaluation<'a> {
    /// Makes and locks `out`, repairs and reads its results, reads and hashes every entry's
    /// inputs and the meshes of the pairs with jobs to run. An entry that cannot run refuses
    /// the whole evaluation, listing all of them, before any job.
    pub fn prepare(
        plan: &'a Plan,
        out: &Path,
        settings: &Settings,
        progress: &dyn Progress,
    ) -> Result<Self, EvalError> {
        std::fs::create_dir_all(out).map_err(|e| EvalError::output(out, "cannot create the output folder", e))?;
        let lock = lock::lock(out)?;
        let results = out.join("results.jsonl");
        if let Some(note) = results::repair_tail(&results)? {
            progress.note(&note);
        }
        let (previous, unreadable) = read_records(&results);
        if let Some(note) = results::bad_lines_note(&results, &unreadable) {
            progress.warning(&note);
        }
        let (pairs, libraries, mut bad) = check_inputs(plan, progress);
        let (mut pair_jobs, mut library_jobs) = jobs::plan(plan, &pairs, &libraries, &settings.shard);
        let table_jobs: Vec<(String, usize)> = pair_jobs
            .iter()
            .map(|j| (j.key.clone(), j.pair))
            .chain(library_jobs.iter().map(|j| (j.key.clone(), plan.pairs.len() + j.library)))
            .collect();
        // Jobs that failed are run again (their input may have been fixed since).
        let done = |key: &str| previous.get(key).is_some_and(|r| r.scores.is_some());
        let shard_jobs = pair_jobs.len() + library_jobs.len();
        pair_jobs.retain(|job| !done(&job.key));
        library_jobs.retain(|job| !done(&job.key));
        let to_run = pair_jobs.len() + library_jobs.len();
        let counts = Counts {
            pairs: plan.pairs.len(),
            seeds: plan.seeds.len(),
            variants: plan.variants.len(),
            to_run,
            done: shard_jobs - to_run,
        };
        progress.planned(&counts);
        let files = read_meshes(plan, &pairs, &pair_jobs, &mut bad, progress);
        if !bad.is_empty() {
            return Err(refuse(plan, bad));
        }
        Ok(Evaluation {
            plan,
            out: out.to_path_buf(),
            results,
            settings: settings.clone(),
            _lock: lock,
            pairs: pairs.into_iter().flatten().collect(),
            libraries: libraries.into_iter().flatten().collect(),
            files,
            pair_jobs,
            library_jobs,
            table_jobs,
            counts,
        })
    }

    /// The jobs of this shard, and how many are left to run.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// The demo (with the seed) and the target (in the seed's pose) of pair `k`'s jobs of
    /// `seed`, to run it again elsewhere (a recording); `None` for no such pair.
    pub fn pair_run(&self, k: usize, seed: u64) -> Option<(Demo, Object)> {
        let (p, inputs) = (self.plan.pairs.get(k)?, self.pairs.get(k)?);
        let demo = inputs.demo.seeded(seed);
        let transform = content::target_pose(&inputs.target_digest, p.scale, seed);
        Some((demo, Object { mesh: inputs.target.clone(), transform }))
    }

    /// Runs the jobs not done yet, in parallel, each record appended as it finishes; once
    /// `cancel` is set no new job starts.
    pub fn run_jobs(&self, cancel: &Cancel, progress: &dyn Progress) -> Result<(), EvalError> {
        let file = results::Appender::open(&self.results)?;
        // The variants of a (pair, seed) share the demo's interface.
        let folder = crate::interface::cache::default_folder().filter(|_| !self.settings.no_cache);
        let cache = InterfaceCache::new(64).with_folder_if(folder);
        let meshes = self.settings.keep_meshes.then(|| self.out.join("meshes"));
        if let Some(m) = &meshes {
            std::fs::create_dir_all(m).map_err(|e| EvalError::output(m, "cannot create", e))?;
        }
        progress.start(Stage::Jobs, self.pair_jobs.len() + self.library_jobs.len());
        let append = |record: &Record| {
            file.append(record);
            progress.step(Stage::Jobs);
        };
        self.pair_jobs.par_iter().for_each(|job| {
            if cancel.is_cancelled() {
                return;
            }
            let context = jobs::PairContext {
                plan: self.plan,
                inputs: &self.pairs[job.pair],
                files: &self.files[&job.pair],
                cache: &cache,
                out: meshes.as_ref().map(|_| self.out.as_path()),
            };
            append(&jobs::run_pair(job, &context));
        });
        self.library_jobs.par_iter().for_each(|job| {
            if cancel.is_cancelled() {
                return;
            }
            append(&jobs::run_library(job, self.plan, &self.libraries[job.library], &cache));
        });
        progress.end(Stage::Jobs);
        let mut warnings = cache.warnings();
        warnings.dedup();
        for w in warnings {
            progress.warning(&w);
        }
        match file.into_error() {
            Some(e) => Err(EvalError::Output {
                path: self.results.clone(),
                what: format!("writing results failed ({e})"),
                source: None,
            }),
            None => Ok(()),
        }
    }

    /// The table of this manifest's jobs (of this shard) alone, each at its place in the
    /// manifest now; the records of other jobs stay in `results.jsonl`, with a note.
    pub fn finish(self, cancel: &Cancel, progress: &dyn Progress) -> Result<EvalOutput, EvalError> {
        let (mut stored, _) = read_records(&self.results);
        let mut records: Vec<Record> = Vec::new();
        for (key, place) in &self.table_jobs {
            if let Some(mut r) = stored.remove(key) {
                r.pair = *place;
                records.push(r);
            }
        }
        if !stored.is_empty() {
            progress.note(&format!(
                "{} holds {} record(s) of jobs this manifest (or this shard) does not have: another manifest's, or of inputs changed since; they are kept there and left out of the table",
                self.results.display(),
                stored.len()
            ));
        }
        let source = self.plan.path.display().to_string();
        let table = table::write_tables(&self.out, &records, Some(&self.plan.variants), &source)?;
        Ok(EvalOutput {
            out: self.out,
            results: self.results,
            records,
            table,
            counts: self.counts,
            interrupted: cancel.is_cancelled(),
        })
    }
}

/// An entry that cannot run: its place (libraries after the pairs) and what is wrong.
type Bad = (usize, String);

/// Every pair's and library's inputs, read and hashed before any job runs (`None` for a bad
/// one, listed in the third part).
#[allow(clippy::type_complexity)]
fn check_inputs(
    plan: &Plan,
    progress: &dyn Progress,
) -> (Vec<Option<PairInputs>>, Vec<Option<LibraryInputs>>, Vec<Bad>) {
    progress.start(Stage::Inputs, plan.pairs.len() + plan.libraries.len());
    let step = || progress.step(Stage::Inputs);
    let checked: Vec<Result<PairInputs, InputError>> =
        plan.pairs.par_iter().map(|p| (inputs::check_pair(&plan.base, p), step()).0).collect();
    let checked_libraries: Vec<Result<LibraryInputs, InputError>> =
        plan.libraries.iter().map(|l| (inputs::check_library(&plan.base, l), step()).0).collect();
    progress.end(Stage::Inputs);
    let mut bad: Vec<Bad> = Vec::new();
    for (k, (p, c)) in plan.pairs.iter().zip(&checked).enumerate() {
        if let Err(e) = c {
            bad.push((k, format!("pair {k} ({} on {}): {e}", p.demo, p.target)));
        }
    }
    for (j, (l, c)) in plan.libraries.iter().zip(&checked_libraries).enumerate() {
        if let Err(e) = c {
            bad.push((plan.pairs.len() + j, format!("library {j} (target {}): {e}", l.target)));
        }
    }
    let pairs = checked.into_iter().map(Result::ok).collect();
    let libraries = checked_libraries.into_iter().map(Result::ok).collect();
    (pairs, libraries, bad)
}

/// The meshes of the pairs with jobs to run, read side by side before any job; a pair whose
/// meshes cannot be read joins `bad`.
fn read_meshes(
    plan: &Plan,
    pairs: &[Option<PairInputs>],
    pair_jobs: &[PairJob],
    bad: &mut Vec<Bad>,
    progress: &dyn Progress,
) -> BTreeMap<usize, PairFiles> {
    let mut needed: Vec<usize> = pair_jobs.iter().map(|j| j.pair).collect();
    needed.dedup();
    progress.start(Stage::Meshes, needed.len());
    let loaded: Vec<(usize, Result<PairFiles, InputError>)> = needed
        .par_iter()
        .filter_map(|&k| Some((k, (inputs::read_pair(pairs[k].as_ref()?), progress.step(Stage::Meshes)).0)))
        .collect();
    progress.end(Stage::Meshes);
    let mut files = BTreeMap::new();
    for (k, f) in loaded {
        match f {
            Ok(f) => {
                files.insert(k, f);
            }
            Err(e) => {
                let p = &plan.pairs[k];
                bad.push((k, format!("pair {k} ({} on {}): {e}", p.demo, p.target)));
            }
        }
    }
    files
}

/// The error that lists every entry that cannot run.
fn refuse(plan: &Plan, mut bad: Vec<Bad>) -> EvalError {
    bad.sort();
    let entries = plan.pairs.len() + plan.libraries.len();
    EvalError::Input {
        file: Some(plan.path.clone()),
        problem: format!(
            "{} of {entries} entries cannot run (no job was run):\n{}",
            bad.len(),
            bad.iter().map(|(_, b)| format!("- {b}")).collect::<Vec<_>>().join("\n")
        ),
    }
}
