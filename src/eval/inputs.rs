//! The files a manifest names: every pair's and library's demos and target, read and hashed
//! before any job runs (so all the bad ones are listed at once), then the meshes of the pairs
//! with jobs to run, read once for all their seeds and variants.

use super::chain;
use super::content::{self, Digest, DigestError};
use super::manifest::{LibraryEntry, PairEntry};
use crate::demo::{Demo, LoadedAnchor, MeshSource, Object};
use crate::geometry::Matrix4;
use crate::mesh::load::DEFAULT_WELD_TOLERANCE;
use crate::mesh::Mesh;
use std::path::{Path, PathBuf};

/// Why an entry of a manifest cannot run. Wrapped errors' texts are in the messages, so they
/// are not also their `source()` (the command line prints sources after an error).
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error(transparent)]
    Demo(#[from] crate::demo::DemoError),
    #[error(transparent)]
    DemoDigest(#[from] DigestError),
    #[error("target: {0}")]
    Target(crate::demo::UnknownBuiltin),
    #[error("target: {0}")]
    TargetDigest(DigestError),
    #[error(transparent)]
    DemoFiles(#[from] crate::pipeline::library::DemoFilesError),
    #[error("no demo left (all were of the target itself?)")]
    NoDemoLeft,
    /// `chain` is the error and its sources, as the command line prints them.
    #[error("{}: anchor: {chain}", .demo.display())]
    Anchor { demo: PathBuf, chain: String },
    #[error("{}: source: {chain}", .demo.display())]
    Source { demo: PathBuf, chain: String },
    #[error("target: {0}")]
    TargetMesh(String),
}

/// A pair's inputs, read and hashed before any job runs.
pub(super) struct PairInputs {
    pub demo: Demo,
    pub demo_digest: Digest,
    pub target: MeshSource,
    pub target_digest: Digest,
}

/// The pair's demo and target exist and parse (the demo's settings; its files and the target
/// read whole, to hash them).
pub(super) fn check_pair(base: &Path, e: &PairEntry) -> Result<PairInputs, InputError> {
    let demo = Demo::load(&base.join(&e.demo))?;
    let demo_digest = content::demo_digest(&demo)?;
    let target = MeshSource::parse(&e.target, base).map_err(InputError::Target)?;
    let target_digest = content::target_digest(&target).map_err(InputError::TargetDigest)?;
    Ok(PairInputs { demo, demo_digest, target, target_digest })
}

/// A library's demos (less the target's own, when asked) and target, read and hashed.
pub(super) struct LibraryInputs {
    pub demos: Vec<Demo>,
    pub digests: Vec<Digest>,
    pub target: MeshSource,
    pub target_digest: Digest,
}

pub(super) fn check_library(base: &Path, l: &LibraryEntry) -> Result<LibraryInputs, InputError> {
    let mut files = Vec::new();
    for d in &l.demos {
        let spec = base.join(d);
        files.extend(crate::pipeline::library::demo_files(&spec.display().to_string())?);
    }
    let target = MeshSource::parse(&l.target, base).map_err(InputError::Target)?;
    let target_digest = content::target_digest(&target).map_err(InputError::TargetDigest)?;
    let same_file = |a: &Path, b: &Path| a.canonicalize().ok().is_some_and(|a| b.canonicalize().ok() == Some(a));
    let (mut demos, mut digests) = (Vec::new(), Vec::new());
    for f in files {
        let demo = Demo::load(&f)?;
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
        return Err(InputError::NoDemoLeft);
    }
    Ok(LibraryInputs { demos, digests, target, target_digest })
}

/// A pair's meshes, read once for all its seeds and variants (the target in its own frame).
pub(super) struct PairFiles {
    pub anchor: LoadedAnchor,
    pub source: Mesh,
    pub target: Mesh,
}

pub(super) fn read_pair(p: &PairInputs) -> Result<PairFiles, InputError> {
    let demo = &p.demo;
    let anchor = demo
        .anchor
        .load(DEFAULT_WELD_TOLERANCE)
        .map_err(|e| InputError::Anchor { demo: demo.path.clone(), chain: chain(&e) })?;
    let source = demo
        .source
        .mesh(DEFAULT_WELD_TOLERANCE)
        .map_err(|e| InputError::Source { demo: demo.path.clone(), chain: chain(&e) })?
        .0;
    let target = Object { mesh: p.target.clone(), transform: Matrix4::identity() }
        .mesh(DEFAULT_WELD_TOLERANCE)
        .map_err(|e| InputError::TargetMesh(chain(&e)))?
        .0;
    Ok(PairFiles { anchor, source, target })
}

/// The largest distance of a vertex from the vertices' centroid.
pub(super) fn radius(mesh: &Mesh) -> f64 {
    let n = mesh.vertices.len().max(1) as f64;
    let c = mesh.vertices.iter().map(|p| p.coords).sum::<nalgebra::Vector3<f64>>() / n;
    mesh.vertices.iter().map(|p| (p.coords - c).norm()).fold(0.0, f64::max)
}
