//! An [`Interaction`] as bytes, for the on-disk interface cache: little-endian, a magic word and
//! the content hash first, lengths before every list. Reading checks every length against the
//! bytes left, so a torn or foreign file is refused (the caller computes the interaction again),
//! never read past.

use super::{Ibs, Interaction, Itf, StageTimings};
use crate::geometry::Point3;
use crate::sampling::SurfaceSamples;

const MAGIC: &[u8; 8] = b"DINAITF1";

struct Writer(Vec<u8>);

impl Writer {
    fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn f64(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn u32s(&mut self, xs: impl ExactSizeIterator<Item = u32>) {
        self.u64(xs.len() as u64);
        for x in xs {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
    fn f64s(&mut self, xs: impl ExactSizeIterator<Item = f64>) {
        self.u64(xs.len() as u64);
        for x in xs {
            self.f64(x);
        }
    }
    fn points(&mut self, ps: &[Point3<f64>]) {
        self.f64s(ps.iter().flat_map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>().into_iter());
    }
    fn samples(&mut self, s: &SurfaceSamples) {
        self.points(&s.points);
        self.u32s(s.triangle.iter().copied());
        self.f64s(s.barycentric.iter().flatten().copied().collect::<Vec<_>>().into_iter());
    }
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Option<&[u8]> {
        (self.0.len() >= n).then(|| {
            let (head, rest) = self.0.split_at(n);
            self.0 = rest;
            head
        })
    }
    fn u64(&mut self) -> Option<u64> {
        self.take(8).map(|b| u64::from_le_bytes(b.try_into().unwrap_or_default()))
    }
    fn len(&mut self, item: usize) -> Option<usize> {
        let n = usize::try_from(self.u64()?).ok()?;
        (n.checked_mul(item)? <= self.0.len()).then_some(n)
    }
    fn u32s(&mut self) -> Option<Vec<u32>> {
        let n = self.len(4)?;
        let b = self.take(n * 4)?;
        Some(b.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap_or_default())).collect())
    }
    fn f64s(&mut self) -> Option<Vec<f64>> {
        let n = self.len(8)?;
        let b = self.take(n * 8)?;
        Some(b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or_default())).collect())
    }
    fn points(&mut self) -> Option<Vec<Point3<f64>>> {
        let v = self.f64s()?;
        (v.len() % 3 == 0).then(|| v.chunks_exact(3).map(|c| Point3::new(c[0], c[1], c[2])).collect())
    }
    fn triples(&mut self) -> Option<Vec<[u32; 3]>> {
        let v = self.u32s()?;
        (v.len() % 3 == 0).then(|| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }
    fn samples(&mut self) -> Option<SurfaceSamples> {
        let points = self.points()?;
        let triangle = self.u32s()?;
        let b = self.f64s()?;
        let barycentric: Vec<[f64; 3]> = b.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        (triangle.len() == points.len() && barycentric.len() == points.len() && b.len() % 3 == 0)
            .then_some(SurfaceSamples { points, triangle, barycentric })
    }
}

/// The bytes of `interaction`, under the content hash `key`.
pub fn encode(key: &[u8; 32], interaction: &Interaction) -> Vec<u8> {
    let mut w = Writer(Vec::new());
    w.0.extend_from_slice(MAGIC);
    w.0.extend_from_slice(key);
    w.samples(&interaction.anchor_samples);
    w.samples(&interaction.source_samples);
    let ibs = &interaction.ibs;
    w.points(&ibs.vertices);
    w.u32s(ibs.triangles.iter().flatten().copied().collect::<Vec<_>>().into_iter());
    w.u32s(ibs.pairs.iter().flatten().copied().collect::<Vec<_>>().into_iter());
    w.u64(ibs.faces as u64);
    w.points(&ibs.shell);
    let itf = &interaction.itf;
    w.u32s(itf.indices.iter().copied());
    w.points(&itf.points);
    w.f64s(itf.distance.iter().copied());
    w.points(&itf.closest);
    w.0
}

/// The interaction stored in `bytes`, if they hold one under `key`, whole and consistent.
pub fn decode(key: &[u8; 32], bytes: &[u8]) -> Option<Interaction> {
    let mut r = Reader(bytes);
    if r.take(8)? != MAGIC || r.take(32)? != key {
        return None;
    }
    let anchor_samples = r.samples()?;
    let source_samples = r.samples()?;
    let vertices = r.points()?;
    let triangles = r.triples()?;
    let pairs: Vec<[u32; 2]> = {
        let v = r.u32s()?;
        if v.len() % 2 != 0 {
            return None;
        }
        v.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
    };
    let faces = usize::try_from(r.u64()?).ok()?;
    let shell = r.points()?;
    let indices = r.u32s()?;
    let points = r.points()?;
    let distance = r.f64s()?;
    let closest = r.points()?;
    let n = indices.len();
    let consistent = r.0.is_empty()
        && pairs.len() == triangles.len()
        && triangles.iter().flatten().all(|&v| (v as usize) < vertices.len())
        && pairs
            .iter()
            .all(|p| (p[0] as usize) < anchor_samples.points.len() && (p[1] as usize) < source_samples.points.len())
        && indices.iter().all(|&i| (i as usize) < anchor_samples.points.len())
        && points.len() == n
        && distance.len() == n
        && closest.len() == n;
    consistent.then(|| Interaction {
        anchor_samples,
        source_samples,
        ibs: Ibs { vertices, triangles, pairs, faces, shell },
        itf: Itf { indices, points, distance, closest },
        timings: StageTimings::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_interaction_reads_back_as_it_was_and_damage_is_refused() {
        let (anchor, source) = crate::builtin::default_scene();
        let settings = super::super::InterfaceSettings { anchor_samples: 500, source_samples: 500, seed: 2 };
        let it = Interaction::compute(&anchor, &source, &settings).unwrap();
        let key = [7u8; 32];
        let bytes = encode(&key, &it);
        let back = decode(&key, &bytes).unwrap();
        assert_eq!(back.anchor_samples, it.anchor_samples);
        assert_eq!(back.source_samples, it.source_samples);
        assert_eq!(back.ibs, it.ibs);
        assert_eq!(back.itf, it.itf);
        assert!(decode(&[8u8; 32], &bytes).is_none(), "another key");
        for cut in [0, 8, 40, 41, bytes.len() / 2, bytes.len() - 1] {
            assert!(decode(&key, &bytes[..cut]).is_none(), "cut at {cut}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(decode(&key, &longer).is_none());
    }
}
