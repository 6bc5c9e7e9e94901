//! Area-weighted uniform sampling of a mesh surface (paper section 3.1: "we first sample a set of
//! points on the surfaces of the two interacting objects uniformly").
//!
//! Sampling is sequential and driven by a seeded ChaCha8 stream, so the same seed gives the same
//! samples on any machine and any thread count. Each sample keeps its triangle and barycentric
//! coordinates, so it can follow the surface when the mesh moves or deforms.

use crate::geometry::Point3;
use crate::mesh::Mesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Default samples per object, as in the IBS code of the paper's authors.
pub const DEFAULT_SAMPLES: usize = 5000;

/// The fewest samples per object an IBS is built from: below this the Voronoi faces between two
/// objects are too few to describe an interface (one sample gives none at all).
pub const MIN_SAMPLES: usize = 50;

/// Points on a surface with the place each came from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceSamples {
    pub points: Vec<Point3<f64>>,
    pub triangle: Vec<u32>,
    pub barycentric: Vec<[f64; 3]>,
}

/// Every random stream drawn from a run's seed, in one table so that no two purposes share one
/// (a shared stream would tie, say, the target's samples to the restarts' rotations). The
/// values are part of every recorded result: changing one changes results.
pub mod stream {
    /// The demo's anchor samples (its IBS and ITF, section 3.1).
    pub const ANCHOR: u64 = 1;
    /// The demo's source samples.
    pub const SOURCE: u64 = 2;
    /// The target's samples for L_PEN.
    pub const TARGET: u64 = 3;
    /// The target's samples of the scorer's IBS.
    pub const SCORE: u64 = 7;
    /// The demo's anchor and source samples of the scorer's IBS, when they are drawn afresh
    /// (`score.redraw`) rather than taken from its interface's.
    pub const SCORE_ANCHOR: u64 = 9;
    pub const SCORE_SOURCE: u64 = 10;
    /// Zhao et al.'s IBS descriptor's sample points: the demo's and every result's drawn alike,
    /// so that the same interaction gets the same descriptor.
    pub const ZHAO: u64 = 8;
    /// The basis point set of the `bps` variant.
    pub const BPS: u64 = 11;
    /// ContactOpt's optimiser (its random restarts of the contact map's noise).
    pub const CONTACTOPT: u64 = 21;
    /// ContactOpt's object points on the source and on the target.
    pub const CONTACTOPT_SOURCE: u64 = 22;
    pub const CONTACTOPT_TARGET: u64 = 23;
    /// RINA's restarts: the spread's base rotation at `RESTARTS - 1`, restart k's random
    /// rotation at `RESTARTS + k`, and its translation noise at `RESTARTS + 500 + k`.
    pub const RESTARTS: u64 = 1000;
}

/// Independent random streams derived from one user seed (one per object and purpose, see
/// [`stream`]).
pub fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// `count` points uniform over the surface area of `mesh`: a triangle drawn with probability
/// proportional to its area, then a uniform point in it (u = 1 - sqrt(r1), v = sqrt(r1)(1 - r2),
/// w = sqrt(r1) r2). Zero-area triangles are never drawn.
pub fn sample_surface(mesh: &Mesh, count: usize, rng: &mut impl Rng) -> SurfaceSamples {
    let mut cdf = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0.0;
    for t in 0..mesh.triangles.len() {
        total += mesh.triangle_area(t);
        cdf.push(total);
    }
    let mut out = SurfaceSamples::default();
    if total <= 0.0 || count == 0 {
        return out;
    }
    out.points.reserve(count);
    for _ in 0..count {
        let x = rng.random::<f64>() * total;
        // First triangle whose cumulative area exceeds x; skips zero-area triangles.
        let t = cdf.partition_point(|&c| c <= x).min(cdf.len() - 1);
        let (r1, r2): (f64, f64) = (rng.random(), rng.random());
        let s = r1.sqrt();
        let bary = [1.0 - s, s * (1.0 - r2), s * r2];
        let [a, b, c] = mesh.corners(t);
        out.points.push(Point3::from(a.coords * bary[0] + b.coords * bary[1] + c.coords * bary[2]));
        out.triangle.push(t as u32);
        out.barycentric.push(bary);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two triangles of area 1 and 3: about a quarter of the samples land in the first.
    #[test]
    fn area_weighted_and_seeded() {
        let mesh = Mesh::new(
            vec![
                Point3::new(0., 0., 0.),
                Point3::new(2., 0., 0.),
                Point3::new(0., 1., 0.),
                Point3::new(10., 0., 0.),
                Point3::new(16., 0., 0.),
                Point3::new(10., 1., 0.),
            ],
            vec![[0, 1, 2], [3, 4, 5]],
        );
        let s = sample_surface(&mesh, 20000, &mut rng(7, 0));
        let first = s.triangle.iter().filter(|&&t| t == 0).count() as f64 / 20000.0;
        assert!((first - 0.25).abs() < 0.015, "{first}");
        assert!(s.points.iter().zip(&s.triangle).all(|(p, &t)| (t == 0) == (p.x < 5.0)));
        assert_eq!(s, sample_surface(&mesh, 20000, &mut rng(7, 0)));
        assert_ne!(s.points, sample_surface(&mesh, 20000, &mut rng(8, 0)).points);
        assert_ne!(s.points, sample_surface(&mesh, 20000, &mut rng(7, 1)).points);
    }

    /// Uniform inside a triangle: the mean of the samples is the centroid.
    #[test]
    fn uniform_within_triangle() {
        let mesh =
            Mesh::new(vec![Point3::new(0., 0., 0.), Point3::new(3., 0., 0.), Point3::new(0., 3., 0.)], vec![[0, 1, 2]]);
        let s = sample_surface(&mesh, 40000, &mut rng(1, 0));
        let mean = s.points.iter().fold(nalgebra::Vector3::zeros(), |acc, p| acc + p.coords) / 40000.0;
        assert!((mean - nalgebra::Vector3::new(1., 1., 0.)).norm() < 0.02, "{mean}");
    }
}
