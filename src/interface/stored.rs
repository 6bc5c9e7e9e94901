//! An [`Interaction`] as bytes, for the on-disk interface cache: little-endian, a magic word and
//! the content hash first, lengths before every list, and the SHA-256 of everything before it
//! last. Reading verifies the checksum before anything else, so a flipped bit anywhere is found
//! (lengths alone would let a changed distance through), then checks every length against the
//! bytes left, so a file is never read past; what does not verify is refused with the reason
//! (the caller computes the interaction again).

use super::{Ibs, Interaction, Itf, StageTimings};
use crate::geometry::Point3;
use crate::sampling::SurfaceSamples;
use sha2::{Digest, Sha256};

const MAGIC: &[u8; 8] = b"DINAITF2";
/// The magic word of the format before the checksum: such a file cannot be verified.
const MAGIC_UNCHECKED: &[u8; 8] = b"DINAITF1";
const HEADER: usize = 8 + 32;
const CHECKSUM: usize = 32;

/// Why stored bytes were refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refused {
    /// Shorter than a header and a checksum: cut short.
    Truncated,
    /// Not an interface file of this format.
    NotAnInterface,
    /// Written by an older dina, with no checksum to verify it by.
    NoChecksum,
    /// The content does not match its checksum (damaged or cut short).
    BadChecksum,
    /// The checksum holds but the file is for another key (a renamed file).
    OtherKey,
    /// The checksum holds but the lists do not fit together.
    Inconsistent,
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Refused::Truncated => "it is cut short",
            Refused::NotAnInterface => "it is not a dina interface file",
            Refused::NoChecksum => "it was written by an older dina, without a checksum",
            Refused::BadChecksum => "its content does not match its checksum (damaged or cut short)",
            Refused::OtherKey => "it holds another interface than its name says",
            Refused::Inconsistent => "its lists do not fit together",
        })
    }
}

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
    let checksum = Sha256::digest(&w.0);
    w.0.extend_from_slice(&checksum);
    w.0
}

/// The interaction stored in `bytes`, if they hold one under `key` that verifies: whole (its
/// checksum holds) and consistent.
pub fn decode(key: &[u8; 32], bytes: &[u8]) -> Result<Interaction, Refused> {
    if bytes.len() >= 8 && &bytes[..8] == MAGIC_UNCHECKED {
        return Err(Refused::NoChecksum);
    }
    // Shorter than the magic word too: a cut file begins as it does.
    if !bytes.starts_with(MAGIC) && !MAGIC.starts_with(bytes) {
        return Err(Refused::NotAnInterface);
    }
    if bytes.len() < HEADER + CHECKSUM {
        return Err(Refused::Truncated);
    }
    let (content, checksum) = bytes.split_at(bytes.len() - CHECKSUM);
    if Sha256::digest(content).as_slice() != checksum {
        return Err(Refused::BadChecksum);
    }
    if &content[8..HEADER] != key {
        return Err(Refused::OtherKey);
    }
    parse(&content[HEADER..]).ok_or(Refused::Inconsistent)
}

/// The interaction in the content after the header.
fn parse(content: &[u8]) -> Option<Interaction> {
    let mut r = Reader(content);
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

    fn stored() -> (Interaction, [u8; 32], Vec<u8>) {
        let (anchor, source) = crate::builtin::default_scene();
        let settings = super::super::InterfaceSettings { anchor_samples: 500, source_samples: 500, seed: 2 };
        let it = Interaction::compute(&anchor, &source, &settings).unwrap();
        let key = [7u8; 32];
        let bytes = encode(&key, &it);
        (it, key, bytes)
    }

    #[test]
    fn an_interaction_reads_back_as_it_was_and_damage_is_refused() {
        let (it, key, bytes) = stored();
        let back = decode(&key, &bytes).unwrap();
        assert_eq!(back.anchor_samples, it.anchor_samples);
        assert_eq!(back.source_samples, it.source_samples);
        assert_eq!(back.ibs, it.ibs);
        assert_eq!(back.itf, it.itf);
        assert_eq!(decode(&[8u8; 32], &bytes).err(), Some(Refused::OtherKey));
        for cut in [0, 8, 40, 41, 71] {
            assert_eq!(decode(&key, &bytes[..cut]).err(), Some(Refused::Truncated), "cut at {cut}");
        }
        for cut in [72, bytes.len() / 2, bytes.len() - 1] {
            assert_eq!(decode(&key, &bytes[..cut]).err(), Some(Refused::BadChecksum), "cut at {cut}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert_eq!(decode(&key, &longer).err(), Some(Refused::BadChecksum));
        assert_eq!(decode(&key, b"solid cube\nfacet normal 0 0 1\n").err(), Some(Refused::NotAnInterface));
    }

    /// One flipped bit anywhere (a stored ITF distance among them, which every length check
    /// lets through) is found by the checksum.
    #[test]
    fn a_flipped_bit_anywhere_does_not_verify() {
        let (it, key, bytes) = stored();
        // The last ITF distance: before the closest points (3 f64 each) and the checksum.
        let distance = bytes.len() - CHECKSUM - 8 * (1 + 3 * it.itf.closest.len()) - 8;
        assert_eq!(
            f64::from_le_bytes(bytes[distance..distance + 8].try_into().unwrap()),
            *it.itf.distance.last().unwrap()
        );
        let step = (bytes.len() / 97).max(1);
        for at in (0..bytes.len()).step_by(step).chain([distance, bytes.len() - 1]) {
            let mut damaged = bytes.clone();
            damaged[at] ^= 1 << (at % 8);
            let expect = if at < 8 { Refused::NotAnInterface } else { Refused::BadChecksum };
            assert_eq!(decode(&key, &damaged).err(), Some(expect), "bit flipped at byte {at}");
        }
    }

    /// A file of the format before the checksum is refused as unverifiable, not read.
    #[test]
    fn an_entry_without_a_checksum_does_not_verify() {
        let (_, key, bytes) = stored();
        let mut old = bytes[..bytes.len() - CHECKSUM].to_vec();
        old[..8].copy_from_slice(MAGIC_UNCHECKED);
        assert_eq!(decode(&key, &old).err(), Some(Refused::NoChecksum));
    }

    /// A file whose checksum holds but whose lists disagree (written by a faulty writer) is
    /// refused too.
    #[test]
    fn a_verified_but_inconsistent_entry_is_refused() {
        let (_, key, bytes) = stored();
        let mut content = bytes[..bytes.len() - CHECKSUM].to_vec();
        content.extend_from_slice(&[0; 8]);
        let checksum = Sha256::digest(&content);
        content.extend_from_slice(&checksum);
        assert_eq!(decode(&key, &content).err(), Some(Refused::Inconsistent));
    }
}
