//! The interaction interface of the paper (section 3.1): the Interaction Bisector Surface (IBS)
//! between two sampled objects, and the ITF, the anchor samples that generate it, each with its
//! distance to the source. Plain data in, plain data out.

pub mod cache;
pub mod ibs;
pub mod itf;
pub mod near;
pub mod shell;
pub mod stored;

pub use ibs::{compute_ibs, compute_ibs_near, Ibs, IbsBase, IbsError};
pub use itf::{extract_itf, Itf};
pub use shell::bounding_shell;

use crate::distance::SurfaceDistance;
use crate::mesh::Mesh;
use crate::sampling::{self, sample_surface, SurfaceSamples};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// How a demo interaction is described.
#[derive(Clone, Debug, PartialEq)]
pub struct InterfaceSettings {
    pub anchor_samples: usize,
    pub source_samples: usize,
    pub seed: u64,
}

impl Default for InterfaceSettings {
    fn default() -> Self {
        Self { anchor_samples: sampling::DEFAULT_SAMPLES, source_samples: sampling::DEFAULT_SAMPLES, seed: 0 }
    }
}

/// Wall-clock time of each stage of [`Interaction::compute`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimings {
    pub sampling: Duration,
    pub ibs: Duration,
    pub itf: Duration,
}

/// A demo interaction (O_a, O_s) described as in section 3.1: samples, IBS and ITF.
#[derive(Clone, Debug)]
pub struct Interaction {
    pub anchor_samples: SurfaceSamples,
    pub source_samples: SurfaceSamples,
    pub ibs: Ibs,
    pub itf: Itf,
    pub timings: StageTimings,
}

/// About how many bytes building the IBS of `samples` points (both objects together) takes at
/// its peak: the Delaunay tetrahedra, the Voronoi faces and the samples, measured at 1.1 kB per
/// sample from 10^4 to 4 x 10^5 samples, plus what the rest of a run holds.
pub fn memory_estimate(samples: usize) -> u64 {
    (samples as u64).saturating_mul(1200).saturating_add(64 << 20)
}

impl Interaction {
    /// Samples both surfaces, builds the IBS and extracts the ITF with distances to `source`.
    pub fn compute(anchor: &Mesh, source: &Mesh, settings: &InterfaceSettings) -> Result<Self, IbsError> {
        Self::compute_until(anchor, source, settings, &|| false)
    }

    /// [`Self::compute`], giving up ([`IbsError::Stopped`]) soon after `stop` says so.
    pub fn compute_until(
        anchor: &Mesh,
        source: &Mesh,
        settings: &InterfaceSettings,
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Self, IbsError> {
        let t0 = Instant::now();
        let anchor_samples = sample_surface(
            anchor,
            settings.anchor_samples,
            &mut sampling::rng(settings.seed, sampling::stream::ANCHOR),
        );
        let source_samples = sample_surface(
            source,
            settings.source_samples,
            &mut sampling::rng(settings.seed, sampling::stream::SOURCE),
        );
        let t1 = Instant::now();
        // The source's BVH is built on the other core while the Delaunay runs (it is sequential).
        let (ibs, source_distance) = rayon::join(
            || ibs::compute_ibs_until(&anchor_samples.points, &source_samples.points, stop),
            || SurfaceDistance::new(source),
        );
        let ibs = ibs?;
        if stop() {
            return Err(IbsError::Stopped);
        }
        let t2 = Instant::now();
        let itf = extract_itf(&anchor_samples.points, &ibs, &source_distance);
        let t3 = Instant::now();
        let timings = StageTimings { sampling: t1 - t0, ibs: t2 - t1, itf: t3 - t2 };
        Ok(Self { anchor_samples, source_samples, ibs, itf, timings })
    }
}

/// Each IBS vertex's distance to the nearer of the two object surfaces (for colouring the IBS:
/// small where the objects are close, i.e. where the interaction happens).
pub fn ibs_clearance(ibs: &Ibs, anchor: &SurfaceDistance, source: &SurfaceDistance) -> Vec<f64> {
    ibs.vertices.par_iter().map(|v| anchor.distance(v).min(source.distance(v))).collect()
}
