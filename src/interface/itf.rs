//! The interaction interface (ITF, paper section 3.1): the anchor samples X_a that determine the
//! IBS, each with its distance d(p, O_s) = min over q in O_s of |p - q| to the source *surface*.

use super::ibs::Ibs;
use crate::distance::SurfaceDistance;
use crate::geometry::Point3;
use rayon::prelude::*;

/// ITF points with their demo distances.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Itf {
    /// Indices into the anchor samples the IBS was built from.
    pub indices: Vec<u32>,
    pub points: Vec<Point3<f64>>,
    /// d(p, O_s): exact point-to-triangle distance to the source mesh.
    pub distance: Vec<f64>,
    /// The closest point of the source surface to each ITF point.
    pub closest: Vec<Point3<f64>>,
}

impl Itf {
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }
}

/// Selects the anchor samples that generate an IBS face and measures their distance to the source.
pub fn extract_itf(anchor_samples: &[Point3<f64>], ibs: &Ibs, source: &SurfaceDistance) -> Itf {
    let indices = ibs.anchor_generators();
    let points: Vec<Point3<f64>> = indices.iter().map(|&i| anchor_samples[i as usize]).collect();
    // Each query is independent, and collect keeps the order: same result on any thread count.
    let nearest: Vec<_> = points.par_iter().map(|p| source.closest(p)).collect();
    Itf {
        indices,
        points,
        distance: nearest.iter().map(|c| c.distance).collect(),
        closest: nearest.iter().map(|c| c.point).collect(),
    }
}
