//! A library of demos against one target (beyond the paper, whose discussion names choosing the
//! best of several demonstrations as future work): the analogy from every demo, side by side,
//! ranked by a score that compares across demos.
//!
//! The score is the *mean ITF error*: the final objective divided by the number of ITF points
//! L_ITF summed over (RINA's count, to which DINA's denser sum is scaled). The raw objective
//! grows with the ITF's size, so a demo with a large interface would always lose; per point,
//! L_ITF is the mean distance error of the interface in metres, the same unit for every demo,
//! and L_PEN (a sum over a fixed number of test points per object, the same for every demo)
//! comes in at the weight the optimiser gave it against that many ITF points. It never uses a
//! measure of the evaluation (contact F1, penetration volume), which would make the ranking
//! the score it is judged by.

use super::{Analogy, Options, Outcome, PipelineError};
use crate::demo::{Demo, Object};
use crate::interface::cache::InterfaceCache;
use crate::mesh::Mesh;
use crate::optimise::Observer;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// One demo of a library: its file read, or why it could not be (a failed demo, like one
/// whose mesh is missing).
pub type Listed = Result<Demo, (PathBuf, String)>;

/// Why a demo of a library made no analogy.
#[derive(Debug, thiserror::Error)]
pub enum EntryError {
    /// Its file could not be read (the lister's words, [`Listed`]).
    #[error("{0}")]
    Unread(String),
    #[error(transparent)]
    Analogy(#[from] PipelineError),
}

/// One demo's analogy on the library's target.
pub struct Entry {
    /// The demo's file.
    pub path: PathBuf,
    pub result: Result<(Analogy, Outcome), EntryError>,
    /// The mean ITF error (metres; lower is better), `None` for a demo that failed.
    pub score: Option<f64>,
}

/// Every demo's analogy on one target, and their ranking.
pub struct Library {
    pub entries: Vec<Entry>,
    /// Indices into `entries`, best first (demos that failed last, in their order).
    pub ranking: Vec<usize>,
}

impl Library {
    /// The best demo's entry (`None` when every demo failed).
    pub fn winner(&self) -> Option<&Entry> {
        self.ranking.first().map(|&k| &self.entries[k]).filter(|e| e.score.is_some())
    }
}

/// The final objective per ITF point of L_ITF (see the module's documentation): over RINA's
/// count, or DINA's when DINA's L_ITF is not scaled to RINA's (`objective.dina_itf_rescale =
/// false`).
pub fn library_score(analogy: &Analogy, outcome: &Outcome) -> f64 {
    let setup = &analogy.setup;
    let (total, points) = match &outcome.dina {
        Some(d) if !setup.objective.dina_itf_rescale => (d.terms.total, setup.dina_itf_points().0.len()),
        Some(d) => (d.terms.total, setup.itf_points().0.len()),
        None => (outcome.rina.best().terms.total, setup.itf_points().0.len()),
    };
    total / points.max(1) as f64
}

/// Why a library's list of demo files could not be made. The I/O error's text is in the
/// message, so it is not also its `source()` (the command line prints sources after an error).
#[derive(Debug, thiserror::Error)]
pub enum DemoFilesError {
    #[error("--demos {spec}: cannot read the folder: {error}")]
    Folder { spec: String, error: std::io::Error },
    #[error("--demos {0}: the folder holds no demo files (.toml)")]
    EmptyFolder(String),
    #[error("--demos: give a folder of demo files or a comma-separated list of them")]
    NoDemos,
    #[error("--demos: {}: no such demo file (give a folder, or a comma-separated list of .toml files)", .0.display())]
    NoSuchFile(PathBuf),
}

/// The demo files of a library: a folder's `.toml` files (sorted by name), or a
/// comma-separated list of files. The messages name `--demos`, the flag that gives the list to
/// `dina run` (an evaluation's `[[library]]` passes each of its `demos` here).
pub fn demo_files(spec: &str) -> Result<Vec<PathBuf>, DemoFilesError> {
    let path = Path::new(spec);
    if path.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(path)
            .map_err(|error| DemoFilesError::Folder { spec: spec.into(), error })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(DemoFilesError::EmptyFolder(spec.into()));
        }
        return Ok(files);
    }
    let files: Vec<PathBuf> = spec.split(',').filter(|s| !s.trim().is_empty()).map(|s| s.trim().into()).collect();
    if files.is_empty() {
        return Err(DemoFilesError::NoDemos);
    }
    if let Some(f) = files.iter().find(|f| !f.is_file()) {
        return Err(DemoFilesError::NoSuchFile(f.clone()));
    }
    Ok(files)
}

/// [`run_library_listed`] of demos all read.
pub fn run_library(
    demos: &[Demo],
    target: &Mesh,
    options: &Options,
    cache: &InterfaceCache,
    observer: &dyn Observer,
    on_done: &(dyn Fn(&Entry) + Sync),
) -> Library {
    let listed: Vec<Listed> = demos.iter().cloned().map(Ok).collect();
    run_library_listed(&listed, target, options, cache, observer, on_done)
}

/// Runs the analogy of every demo on `target` (world coordinates, loaded once for all), in
/// parallel, and ranks them by [`library_score`] (ties to the earlier demo). A demo that fails
/// (its file, its meshes, its interface) is kept with its error and ranked last. The result does
/// not depend on the thread count: each analogy is deterministic and the ranking uses only their
/// results.
pub fn run_library_listed(
    demos: &[Listed],
    target: &Mesh,
    options: &Options,
    cache: &InterfaceCache,
    observer: &dyn Observer,
    on_done: &(dyn Fn(&Entry) + Sync),
) -> Library {
    let entries: Vec<Entry> = demos
        .par_iter()
        .map(|listed| {
            let entry = match listed {
                Ok(demo) => {
                    let result = Analogy::prepare_on(demo, target.clone(), options, cache).map(|analogy| {
                        let outcome = analogy.run(observer);
                        (analogy, outcome)
                    });
                    let score = result.as_ref().ok().map(|(a, o)| library_score(a, o)).filter(|s| s.is_finite());
                    Entry { path: demo.path.clone(), result: result.map_err(EntryError::from), score }
                }
                Err((path, error)) => {
                    Entry { path: path.clone(), result: Err(EntryError::Unread(error.clone())), score: None }
                }
            };
            on_done(&entry);
            entry
        })
        .collect();
    let mut ranking: Vec<usize> = (0..entries.len()).collect();
    ranking.sort_by(|&a, &b| {
        let key = |k: usize| entries[k].score.unwrap_or(f64::INFINITY);
        key(a).total_cmp(&key(b)).then(a.cmp(&b))
    });
    Library { entries, ranking }
}

/// The target mesh of a library run, world coordinates, with its warnings.
pub fn target_mesh(target: &Object, weld: f64) -> Result<(Mesh, Vec<String>), PipelineError> {
    super::object_mesh("target", target, weld)
}

/// The mean ITF distance error alone (metres): the L_ITF part of [`library_score`], another
/// candidate ranking that `dina eval` keeps to compare them.
pub fn itf_error(analogy: &Analogy, outcome: &Outcome) -> f64 {
    let weighted = match &outcome.dina {
        Some(d) => d.terms.itf * analogy.setup.dina_point_ratio(),
        None => outcome.rina.best().terms.itf,
    };
    weighted / analogy.setup.itf_points().0.len().max(1) as f64
}
