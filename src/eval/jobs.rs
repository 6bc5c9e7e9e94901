//! The jobs: pair x seed x variant, and library x seed, numbered in the manifest's order (the
//! shards split that numbering), each known by its content key; and one job's run, to the
//! record it appends.

use super::chain;
use super::content;
use super::inputs::{radius, LibraryInputs, PairFiles, PairInputs};
use super::manifest::{LibraryEntry, Plan};
use super::results::{Ranked, Record};
use super::shard::Shard;
use crate::demo::{Demo, Object};
use crate::evaluate::Scores;
use crate::interface::cache::InterfaceCache;
use crate::mesh::load::DEFAULT_WELD_TOLERANCE;
use crate::pipeline::{variant, Analogy, Options};
use std::path::Path;

/// One job of a pair: its place in the manifest's job list (for the shards), pair, seed,
/// variant and content key.
pub(super) struct PairJob {
    pub index: usize,
    pub pair: usize,
    pub seed: u64,
    pub variant: String,
    pub key: String,
}

/// One library job.
pub(super) struct LibraryJob {
    pub index: usize,
    pub library: usize,
    pub seed: u64,
    pub key: String,
}

/// The jobs of the entries whose inputs could be read, this shard's alone. Library jobs are
/// numbered after the pairs'.
pub(super) fn plan(
    plan: &Plan,
    pairs: &[Option<PairInputs>],
    libraries: &[Option<LibraryInputs>],
    shard: &Shard,
) -> (Vec<PairJob>, Vec<LibraryJob>) {
    let mut pair_jobs = Vec::new();
    for (k, (e, p)) in plan.pairs.iter().zip(pairs).enumerate() {
        let Some(p) = p else { continue };
        for &seed in &plan.seeds {
            for n in &plan.variants {
                let key = content::pair_key(&p.demo_digest, &p.target_digest, e.scale, seed, n);
                pair_jobs.push(PairJob { index: pair_jobs.len(), pair: k, seed, variant: n.clone(), key });
            }
        }
    }
    let mut library_jobs = Vec::new();
    for (j, (l, inputs)) in plan.libraries.iter().zip(libraries).enumerate() {
        let Some(inputs) = inputs else { continue };
        for &seed in &plan.seeds {
            let key = content::library_key(&inputs.digests, &inputs.target_digest, l.scale, seed, &l.variant());
            library_jobs.push(LibraryJob { index: pair_jobs.len() + library_jobs.len(), library: j, seed, key });
        }
    }
    pair_jobs.retain(|job| shard.has(job.index));
    library_jobs.retain(|job| shard.has(job.index));
    (pair_jobs, library_jobs)
}

/// What a pair job needs besides itself.
pub(super) struct PairContext<'a> {
    pub plan: &'a Plan,
    pub inputs: &'a PairInputs,
    pub files: &'a PairFiles,
    pub cache: &'a InterfaceCache,
    /// Where the result mesh goes (`keep_meshes`), or `None`.
    pub out: Option<&'a Path>,
}

/// Why a job gave no result; the text goes into its record.
#[derive(Debug, thiserror::Error)]
enum JobError {
    #[error(transparent)]
    Variant(#[from] crate::pipeline::variant::VariantError),
    /// An error and its sources, as the command line prints them.
    #[error("{0}")]
    Failed(String),
    #[error("no scores")]
    NoScores,
    #[error("every demo failed")]
    EveryDemoFailed,
}

/// Runs one pair job: the demo with the job's seed on the target in the seed's pose.
pub(super) fn run_pair(job: &PairJob, c: &PairContext) -> Record {
    let t0 = std::time::Instant::now();
    let (k, seed, v) = (job.pair, job.seed, &job.variant);
    let (p, inputs, f) = (&c.plan.pairs[k], c.inputs, c.files);
    // Named by the key too: another manifest's job of the same index never overwrites it.
    let mesh_name = format!("meshes/pair-{k}-seed-{seed}-{v}-{}.obj", &job.key[..12]);
    let outcome = (|| -> Result<Scores, JobError> {
        // The seed draws the target's pose, the demo's samples and RINA's restarts.
        let demo = inputs.demo.seeded(seed);
        let target = f.target.transformed(&content::target_pose(&inputs.target_digest, p.scale, seed));
        let options = Options { variant: variant(v)?, ..Options::default() };
        let analogy = Analogy::from_loaded(&demo, f.anchor.clone(), f.source.clone(), target, &options, c.cache)
            .map_err(|e| JobError::Failed(chain(&e)))?;
        let outcome = analogy.run(&crate::optimise::Silent);
        if let Some(out) = c.out {
            let comment = format!("dina eval: pair {k} ({} on {}), seed {seed}, variant {v}", p.demo, p.target);
            crate::mesh::write::write_mesh(&out.join(&mesh_name), &analogy.final_mesh(&outcome), &comment)
                .map_err(|e| JobError::Failed(chain(&e)))?;
        }
        outcome.final_scores().copied().ok_or(JobError::NoScores)
    })();
    let (scores, error) = match outcome {
        Ok(s) => (Some(s), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let mesh = (c.out.is_some() && scores.is_some()).then_some(mesh_name);
    let size_ratio = {
        let (t, s) = (radius(&f.target) * p.scale.unwrap_or(1.0), radius(&f.source));
        (s > 0.0).then(|| t / s)
    };
    Record {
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
    }
}

/// Runs one library job.
pub(super) fn run_library(job: &LibraryJob, plan: &Plan, inputs: &LibraryInputs, cache: &InterfaceCache) -> Record {
    let t0 = std::time::Instant::now();
    let l = &plan.libraries[job.library];
    let (scores, error, ranking, winner) = match library_job(l, inputs, job.seed, cache) {
        Ok((s, ranking, winner)) => (s, None, Some(ranking), winner),
        Err(e) => (None, Some(format!("library {}: {e}", job.library)), None, String::new()),
    };
    Record {
        key: job.key.clone(),
        pair: plan.pairs.len() + job.library,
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
    }
}

/// One library job: every demo of the library on the target in its random pose; the winner's
/// scores, the ranking and the winner's path.
fn library_job(
    l: &LibraryEntry,
    inputs: &LibraryInputs,
    seed: u64,
    cache: &InterfaceCache,
) -> Result<(Option<Scores>, Vec<Ranked>, String), JobError> {
    let demos: Vec<Demo> = inputs.demos.iter().map(|d| d.seeded(seed)).collect();
    let transform = content::target_pose(&inputs.target_digest, l.scale, seed);
    let target = Object { mesh: inputs.target.clone(), transform }
        .mesh(DEFAULT_WELD_TOLERANCE)
        .map_err(|e| JobError::Failed(chain(&e)))?
        .0;
    let library = crate::pipeline::library::run_library(
        &demos,
        &target,
        &Options::default(),
        cache,
        &crate::optimise::Silent,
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
                itf_mm: result.map(|(a, o)| crate::pipeline::library::itf_error(a, o) * 1000.0),
                ibs_difference: scores.and_then(|s| s.ibs_difference),
                f1: scores.and_then(|s| s.f1),
            }
        })
        .collect();
    let winner = library.winner().ok_or(JobError::EveryDemoFailed)?;
    let scores = winner.result.as_ref().ok().and_then(|(_, o)| o.final_scores().copied());
    Ok((scores, ranking, winner.path.display().to_string()))
}
