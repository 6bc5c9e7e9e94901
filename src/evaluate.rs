//! Scoring one analogy against its demo with the paper's metrics (section 4.1): contact
//! precision / recall / F1 (the demo's contact vertices are the truth: same anchor, same vertex
//! indices), the penetration volume V and |dV| against the demo's own, and the IBS difference.

use crate::analogy::{AnalogySetup, HandSetup};
use crate::distance::SurfaceDistance;
use crate::geometry::pose::RigidPose;
use crate::geometry::{Matrix4, Point3, Vector3};
use crate::interface::{compute_ibs, Interaction};
use crate::mesh::Mesh;
use crate::metrics::{
    contact_score, contact_vertices, ibs_descriptor, ibs_difference, ContactScore, CONTACT_THRESHOLD, IBS_CLIP,
    PENETRATION_VOXEL,
};
use crate::objective::articulated::{on_surface, HandPose, SurfacePoint};
use crate::sampling::SurfaceSamples;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scores {
    /// Contact precision, recall and F1 at 2 mm; `None` where undefined (no predicted contact
    /// for precision; no contact in the demo for recall and F1).
    pub precision: Option<f64>,
    pub recall: Option<f64>,
    pub f1: Option<f64>,
    /// Penetration volume, cm^3, and its difference from the demo's.
    pub penetration_cm3: f64,
    pub dv_cm3: f64,
    /// Chi-squared distance of our two-histogram IBS descriptors (0: the same interaction);
    /// `None` when not computed (`--score fast`) or when no IBS could be built.
    pub ibs_difference: Option<f64>,
    /// The IBS difference as in Zhao et al. 2014 ([15], `metrics::zhao`: PFH, direction and
    /// distance histograms of the importance-sampled IBS, and its Betti numbers); `None` as
    /// above. Records written before it existed read as `None`.
    #[serde(default)]
    pub ibs_zhao: Option<f64>,
}

/// How much of the scoring to do: nothing, the contact and penetration scores (a few ms), or
/// those and the IBS difference (an IBS of the result: tens of ms).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScoreLevel {
    None,
    Fast,
    #[default]
    All,
}

/// A score level that is none of none, fast and all.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("'{0}': the score levels are none, fast and all")]
pub struct UnknownScoreLevel(pub String);

impl std::str::FromStr for ScoreLevel {
    type Err = UnknownScoreLevel;
    fn from_str(s: &str) -> Result<Self, UnknownScoreLevel> {
        match s {
            "none" => Ok(Self::None),
            "fast" => Ok(Self::Fast),
            "all" => Ok(Self::All),
            _ => Err(UnknownScoreLevel(s.into())),
        }
    }
}

/// What the scores compare against, computed once per demo (and kept beside its interface,
/// [`DemoReference::kept`]: it depends on the demo alone).
#[derive(Clone, Debug, PartialEq)]
pub struct DemoReference {
    contact: Vec<bool>,
    /// The demo's own penetration volume V (cm^3): the anchor and source overlapping.
    pub penetration_cm3: f64,
    descriptor: [Vec<f64>; 2],
    /// The demo's IBS described as Zhao et al. do (when the IBS scores are wanted).
    zhao: Option<crate::metrics::zhao::Descriptor>,
}

/// Whether Zhao et al.'s IBS difference is 1 when the Betti numbers b1 or b2 differ (the
/// reference code's `useTopo`). Off: the Betti numbers of an IBS of sampled surfaces count its
/// fragments and pinholes, and differ on near-identical interactions (the built-in demo's IBS has
/// b = (1, 0, 0), its DINA result's (1, 2, 0), at contact F1 0.89 and a geometric difference of
/// 0.04), so the rule would score such a result as far as an unrelated one.
pub const ZHAO_TOPOLOGY: bool = false;

/// Points moved back by the inverse of `moved`.
fn moved_back(moved: &RigidPose, points: &[Point3<f64>]) -> Vec<Point3<f64>> {
    points.iter().map(|p| moved.inverse_apply(p)).collect()
}

fn zhao_descriptor(
    ibs: &crate::interface::Ibs,
    anchor: &[Point3<f64>],
    other: &[Point3<f64>],
    up: &Vector3<f64>,
    seed: u64,
) -> crate::metrics::zhao::Descriptor {
    crate::metrics::zhao::descriptor(
        ibs,
        anchor,
        other,
        up,
        &mut crate::sampling::rng(seed, crate::sampling::stream::ZHAO),
    )
}

impl DemoReference {
    /// `anchor` (its surface, already prepared) and `source` as in the demo; `demo` their
    /// interaction; `up` the anchor's up axis in the demo's world; `zhao_seed` (when the IBS
    /// scores are wanted) draws the points of Zhao et al.'s descriptor.
    /// `samples` the demo's samples of the scores' IBS ([`DemoSamples`]): when they are all
    /// of its interface's, their IBS is the demo's own; else it is built (the demo's own if
    /// that fails). The descriptors are left empty without `zhao_seed` (no IBS scores).
    pub fn new(
        anchor: &SurfaceDistance,
        source: &Mesh,
        demo: &Interaction,
        up: &Vector3<f64>,
        zhao_seed: Option<u64>,
        samples: &DemoSamples,
    ) -> Self {
        let s = SurfaceDistance::new(source);
        let built = (zhao_seed.is_some() && !samples.whole_interface)
            .then(|| compute_ibs(&samples.anchor.points, &samples.source).ok())
            .flatten();
        let (ibs, a, o) = match &built {
            Some(ibs) => (ibs, &samples.anchor.points[..], &samples.source[..]),
            None => (&demo.ibs, &demo.anchor_samples.points[..], &demo.source_samples.points[..]),
        };
        Self {
            contact: contact_vertices(&anchor.mesh().vertices, &s, CONTACT_THRESHOLD),
            penetration_cm3: interpenetration_cm3(anchor, &s),
            descriptor: match zhao_seed {
                Some(_) => ibs_descriptor(ibs, a, up, IBS_CLIP),
                None => [Vec::new(), Vec::new()],
            },
            zhao: zhao_seed.map(|seed| zhao_descriptor(ibs, a, o, up, seed)),
        }
    }
}

/// The demo's samples the scores' IBS is built from ([`crate::demo::ScoreConfig`]): the first
/// `n` per object of its interface's, or `n` drawn afresh on its anchor and source (a redraw).
/// A result's anchor samples are these anchor samples riding on it.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoSamples {
    pub anchor: SurfaceSamples,
    pub source: Vec<Point3<f64>>,
    /// Whether these are every one of the interface's samples (whose IBS is the demo's own).
    pub whole_interface: bool,
    /// The seed they were drawn from afresh, if they were.
    pub fresh: Option<u64>,
}

impl DemoSamples {
    /// `n` per object of `setup`'s demo: the interface's first, or drawn from `fresh`.
    pub fn new(setup: &AnalogySetup, n: usize, fresh: Option<u64>) -> Self {
        use crate::sampling::{rng, sample_surface, stream};
        let d = &setup.demo;
        if let Some(seed) = fresh {
            return Self {
                anchor: sample_surface(&setup.anchor, n, &mut rng(seed, stream::SCORE_ANCHOR)),
                source: sample_surface(&setup.source, n, &mut rng(seed, stream::SCORE_SOURCE)).points,
                whole_interface: false,
                fresh,
            };
        }
        let (a, o) = (&d.anchor_samples, &d.source_samples.points);
        let (k, m) = (n.min(a.points.len()), n.min(o.len()));
        Self {
            anchor: SurfaceSamples {
                points: a.points[..k].to_vec(),
                triangle: a.triangle[..k].to_vec(),
                barycentric: a.barycentric[..k].to_vec(),
            },
            source: o[..m].to_vec(),
            whole_interface: k == a.points.len() && m == o.len(),
            fresh,
        }
    }
}

/// The code a stored [`DemoReference`] depends on beyond its interface's (whose key covers the
/// meshes, the sampling, the IBS and the distance queries): a stored reference is used only by a
/// build of this same scoring code.
const REFERENCE_CODE: &[&[u8]] =
    &[include_bytes!("evaluate.rs"), include_bytes!("metrics/mod.rs"), include_bytes!("metrics/zhao.rs")];

const REFERENCE_MAGIC: &[u8] = b"dina score reference 1\n";

impl DemoReference {
    /// The key of the reference of the demo whose interface has key `interface`: that key, the
    /// scoring code, and what else the reference depends on (the up axis, Zhao's seed, the
    /// demo's samples of its IBS: how many, and the seed of a redraw).
    pub fn key(interface: &[u8; 32], up: &Vector3<f64>, zhao_seed: Option<u64>, samples: &DemoSamples) -> [u8; 32] {
        use sha2::{Digest, Sha256};
        let mut h = Sha256::new();
        h.update(REFERENCE_MAGIC);
        h.update(interface);
        for code in REFERENCE_CODE {
            h.update((code.len() as u64).to_le_bytes());
            h.update(code);
        }
        for c in up.iter() {
            h.update(c.to_bits().to_le_bytes());
        }
        h.update([zhao_seed.is_some() as u8]);
        h.update(zhao_seed.unwrap_or(0).to_le_bytes());
        h.update((samples.anchor.points.len() as u64).to_le_bytes());
        h.update((samples.source.len() as u64).to_le_bytes());
        h.update([samples.fresh.is_some() as u8]);
        h.update(samples.fresh.unwrap_or(0).to_le_bytes());
        h.finalize().into()
    }

    /// [`Self::new`], from `store` when it holds this reference (in memory, or a file that
    /// verifies), else computed and kept there: the demo's contact, penetration and descriptors
    /// cost more than a rigid analogy's scores, and are the same for every target.
    pub fn kept(
        store: &crate::interface::cache::DerivedStore,
        anchor: &SurfaceDistance,
        source: &Mesh,
        demo: &Interaction,
        up: &Vector3<f64>,
        zhao_seed: Option<u64>,
        samples: &DemoSamples,
    ) -> Self {
        let key = Self::key(store.interface_key(), up, zhao_seed, samples);
        let fresh = || Self::new(anchor, source, demo, up, zhao_seed, samples);
        let bytes = store.get_or_compute(&key, |b| Self::decode(&key, b).is_some(), || fresh().encode(&key));
        Self::decode(&key, &bytes).unwrap_or_else(fresh)
    }

    /// The reference as bytes: a header, `key`, its values (f64 as their bits: read back bit
    /// for bit), and the SHA-256 of all that.
    pub fn encode(&self, key: &[u8; 32]) -> Vec<u8> {
        let mut b = REFERENCE_MAGIC.to_vec();
        b.extend_from_slice(key);
        let floats = |b: &mut Vec<u8>, v: &[f64]| {
            b.extend_from_slice(&(v.len() as u64).to_le_bytes());
            v.iter().for_each(|x| b.extend_from_slice(&x.to_bits().to_le_bytes()));
        };
        b.extend_from_slice(&(self.contact.len() as u64).to_le_bytes());
        b.extend(self.contact.iter().map(|&c| c as u8));
        floats(&mut b, &[self.penetration_cm3]);
        floats(&mut b, &self.descriptor[0]);
        floats(&mut b, &self.descriptor[1]);
        b.push(self.zhao.is_some() as u8);
        if let Some(z) = &self.zhao {
            floats(&mut b, &z.pfh);
            floats(&mut b, &z.direction);
            floats(&mut b, &z.distance);
            z.betti.iter().for_each(|x| b.extend_from_slice(&(*x as u64).to_le_bytes()));
        }
        let sum: [u8; 32] = <sha2::Sha256 as sha2::Digest>::digest(&b).into();
        b.extend_from_slice(&sum);
        b
    }

    /// The reference [`Self::encode`] wrote under `key`; `None` for anything else (another key,
    /// a file cut short or changed).
    pub fn decode(key: &[u8; 32], bytes: &[u8]) -> Option<Self> {
        let (body, sum) = bytes.split_at_checked(bytes.len().checked_sub(32)?)?;
        if <[u8; 32]>::from(<sha2::Sha256 as sha2::Digest>::digest(body)) != *sum {
            return None;
        }
        let mut r = Reader(body.strip_prefix(REFERENCE_MAGIC)?.strip_prefix(key.as_slice())?);
        let n = usize::try_from(r.word()?).ok()?;
        let contact: Vec<bool> = r.take(n)?.iter().map(|&c| c != 0).collect();
        let penetration_cm3 = *r.floats()?.first()?;
        let descriptor = [r.floats()?, r.floats()?];
        let zhao = match r.take(1)?[0] {
            0 => None,
            _ => Some(crate::metrics::zhao::Descriptor {
                pfh: r.floats()?,
                direction: r.floats()?,
                distance: r.floats()?,
                betti: [r.word()? as usize, r.word()? as usize, r.word()? as usize],
            }),
        };
        r.0.is_empty().then_some(Self { contact, penetration_cm3, descriptor, zhao })
    }
}

/// Bytes read from the front.
struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let (head, tail) = self.0.split_at_checked(n)?;
        self.0 = tail;
        Some(head)
    }

    fn word(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    fn floats(&mut self) -> Option<Vec<f64>> {
        let n = usize::try_from(self.word()?).ok()?;
        let bytes = self.take(n.checked_mul(8)?)?;
        Some(
            bytes.chunks_exact(8).map(|c| f64::from_bits(u64::from_le_bytes(c.try_into().expect("8 bytes")))).collect(),
        )
    }
}

/// How much of the demo's source is inside its anchor, cm^3 (the penetration measure).
pub fn interpenetration_cm3(anchor: &SurfaceDistance, source: &SurfaceDistance) -> f64 {
    crate::metrics::penetration_volume(source, anchor, PENETRATION_VOXEL) * 1e6
}

/// The warning for a demo (`what` names it: its file, or its two meshes) whose anchor and
/// source interpenetrate by `cm3` ([`interpenetration_cm3`]); `None` when they do not.
pub fn interpenetration_warning(what: &str, cm3: f64) -> Option<String> {
    (cm3 > 0.0).then(|| format!(
        "{what}: the demo's anchor and source interpenetrate ({cm3:.2} cm^3 of the source is inside the anchor): the ITF distances there are 0 and mean little, and an analogy that reproduces them penetrates too; fix the demo's placement"
    ))
}

/// Scores a result: the anchor's vertices where the analogy put them (same indices as the
/// demo's), its surface samples there (for the IBS, when `with_ibs`), the target, its samples,
/// the anchor's up axis in the demo, and `moved`, the rigid map that took the demo's anchor to
/// the result: the result's IBS is built with everything moved back by its inverse, where the
/// demo's anchor was, as the demo's own IBS is, so that its bounding shell, and with it its far
/// faces and the points drawn on it, depend on the interaction, not on where it is;
/// `zhao_seed` as the reference's.
#[allow(clippy::too_many_arguments)]
pub fn score(
    reference: &DemoReference,
    anchor: &Mesh,
    anchor_samples: &[Point3<f64>],
    target: &SurfaceDistance,
    target_samples: &[Point3<f64>],
    up: &Vector3<f64>,
    moved: &RigidPose,
    with_ibs: bool,
    zhao_seed: u64,
) -> Scores {
    // The IBS (a sequential Delaunay) beside the contact and penetration queries.
    let ((contact, penetration_cm3), (ibs_difference, ibs_zhao)) = rayon::join(
        || {
            let contact: ContactScore =
                contact_score(&contact_vertices(&anchor.vertices, target, CONTACT_THRESHOLD), &reference.contact);
            let v = crate::metrics::penetration_volume(target, &SurfaceDistance::new(anchor), PENETRATION_VOXEL);
            (contact, v * 1e6)
        },
        || {
            if !with_ibs {
                return (None, None);
            }
            let (a, o) = (moved_back(moved, anchor_samples), moved_back(moved, target_samples));
            let Ok(ibs) = compute_ibs(&a, &o) else { return (None, None) };
            // Our descriptor (a sequential pass over the IBS) beside Zhao's.
            let (ours, zhao) = rayon::join(
                || ibs_difference(&reference.descriptor, &ibs_descriptor(&ibs, &a, up, IBS_CLIP)),
                || {
                    reference.zhao.as_ref().map(|demo| {
                        let result = zhao_descriptor(&ibs, &a, &o, up, zhao_seed);
                        crate::metrics::zhao::difference(demo, &result, ZHAO_TOPOLOGY)
                    })
                },
            );
            (Some(ours), zhao)
        },
    );
    Scores {
        precision: contact.precision,
        recall: contact.recall,
        f1: contact.f1,
        penetration_cm3,
        dv_cm3: (penetration_cm3 - reference.penetration_cm3).abs(),
        ibs_difference,
        ibs_zhao,
    }
}

/// Scores the results of one analogy: the demo's reference and the target (sampled as densely
/// as the demo's samples of the scores' IBS), prepared once.
pub struct Scorer<'a> {
    setup: &'a AnalogySetup,
    pub reference: DemoReference,
    samples: DemoSamples,
    target_samples: Vec<Point3<f64>>,
    up: Vector3<f64>,
    with_ibs: bool,
    seed: u64,
}

impl<'a> Scorer<'a> {
    /// `placement` is the anchor's world placement in the demo (its +z the up axis); `with_ibs`
    /// adds the IBS differences, their IBS built from `samples` per object (at most the
    /// interface's) and `seed` drawing the target's samples and Zhao's points; `redraw` draws
    /// the demo's samples afresh from `seed` too, instead of taking the interface's first.
    /// `store`, when given, keeps the demo's reference beside its interface
    /// ([`DemoReference::kept`]).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        setup: &'a AnalogySetup,
        placement: &Matrix4<f64>,
        samples: usize,
        seed: u64,
        redraw: bool,
        with_ibs: bool,
        store: Option<&crate::interface::cache::DerivedStore>,
    ) -> Self {
        let n = samples.min(setup.demo.anchor_samples.points.len()).max(1);
        let up = placement.fixed_view::<3, 3>(0, 0) * Vector3::z();
        let (anchor, source, demo, zhao) =
            (&setup.anchor_surface, &setup.source, &setup.demo, with_ibs.then_some(seed));
        let samples = DemoSamples::new(setup, if with_ibs { n } else { 0 }, redraw.then_some(seed));
        Self {
            setup,
            reference: match store {
                Some(store) => DemoReference::kept(store, anchor, source, demo, &up, zhao, &samples),
                None => DemoReference::new(anchor, source, demo, &up, zhao, &samples),
            },
            target_samples: if with_ibs {
                crate::sampling::sample_surface(
                    &setup.target,
                    n,
                    &mut crate::sampling::rng(seed, crate::sampling::stream::SCORE),
                )
                .points
            } else {
                Vec::new()
            },
            samples,
            up,
            with_ibs,
            seed,
        }
    }

    /// `moved` is the rigid map that took the demo's anchor to this result.
    fn score(&self, anchor: &Mesh, samples: &[Point3<f64>], moved: &RigidPose) -> Scores {
        let target = &self.setup.target_surface;
        score(&self.reference, anchor, samples, target, &self.target_samples, &self.up, moved, self.with_ibs, self.seed)
    }

    /// The anchor moved rigidly by `pose` (RINA's result).
    pub fn rigid(&self, pose: &RigidPose) -> Scores {
        let anchor = self.setup.anchor.transformed(&pose.matrix());
        let samples: Vec<_> = self.samples.anchor.points.iter().map(|p| pose.apply(p)).collect();
        self.score(&anchor, &samples, pose)
    }

    /// The hand deformed and placed by `pose` (DINA's result), its samples riding on the skin.
    pub fn deformed(&self, hand: &HandSetup, pose: &HandPose) -> Scores {
        let vertices = self.setup.articulated_objective(hand, 0.0).vertices(pose);
        let s = &self.samples.anchor;
        let samples: Vec<_> = (0..s.points.len())
            .map(|i| {
                let p = SurfacePoint { triangle: s.triangle[i], barycentric: s.barycentric[i] };
                on_surface(&hand.model.rest, &vertices, &p)
            })
            .collect();
        let mesh = Mesh::new(vertices, hand.model.rest.triangles.clone());
        self.score(&mesh, &samples, &pose.rigid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::{Demo, MeshSource, Object, BUILTIN_DEMO};
    use crate::interface::cache::InterfaceCache;
    use crate::pipeline::{Analogy, Options};

    #[test]
    fn a_reference_reads_back_as_written_and_nothing_else_does() {
        let reference = DemoReference {
            contact: vec![true, false, false, true],
            penetration_cm3: 0.125,
            descriptor: [vec![0.5, 0.25, f64::MIN_POSITIVE], vec![1.0 / 3.0]],
            zhao: Some(crate::metrics::zhao::Descriptor {
                pfh: vec![0.1; 250],
                direction: vec![0.2, -0.0],
                distance: vec![],
                betti: [1, 2, 3],
            }),
        };
        let (key, other) = ([7u8; 32], [8u8; 32]);
        let bytes = reference.encode(&key);
        assert_eq!(DemoReference::decode(&key, &bytes), Some(reference.clone()));
        let without = DemoReference { zhao: None, ..reference.clone() };
        assert_eq!(DemoReference::decode(&key, &without.encode(&key)), Some(without));
        assert_eq!(DemoReference::decode(&other, &bytes), None, "another key");
        assert_eq!(DemoReference::decode(&key, &bytes[..bytes.len() - 1]), None, "cut short");
        for at in [0, 40, bytes.len() / 2, bytes.len() - 1] {
            let mut flipped = bytes.clone();
            flipped[at] ^= 1;
            assert_eq!(DemoReference::decode(&key, &flipped), None, "byte {at} changed");
        }
    }

    /// The built-in demo's reference kept in a cache folder, read back by a later cache, and
    /// computed afresh: the same reference, and the same scores bit for bit, RINA's kind and
    /// DINA's kind of result alike.
    #[test]
    fn kept_references_score_as_fresh_ones() {
        let folder = std::env::temp_dir().join(format!("dina-reference-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&folder);
        let demo = Demo::parse(BUILTIN_DEMO, std::path::Path::new("builtin:demo")).unwrap();
        let turn = crate::geometry::Matrix4::new_rotation(Vector3::new(0.0, 0.0, 0.3));
        let target = Object { mesh: MeshSource::Builtin("slim_can".into()), transform: turn };
        let prepare = || {
            let cache = InterfaceCache::new(2).with_folder(folder.clone());
            (Analogy::prepare(&demo, &target, &Options::default(), &cache).unwrap(), cache)
        };
        let (first, _cache) = prepare();
        let placement = first.demo.anchor.transform();
        let fresh = Scorer::new(
            &first.setup,
            placement,
            first.demo.score.samples_of(first.setup.demo.anchor_samples.points.len()),
            first.demo.interface.seed,
            false,
            true,
            None,
        );
        let kept = first.scorer(ScoreLevel::All).unwrap();
        let files = || {
            std::fs::read_dir(&folder)
                .unwrap()
                .filter(|f| f.as_ref().unwrap().path().extension().is_some_and(|x| x == "ref"))
                .count()
        };
        assert_eq!(files(), 1, "the reference is kept in the folder");
        let (second, _cache) = prepare();
        let read = second.scorer(ScoreLevel::All).unwrap();
        assert_eq!(fresh.reference, kept.reference);
        assert_eq!(fresh.reference, read.reference);
        let pose = RigidPose::identity_about(first.setup.frame.source);
        let hand = first.hand.as_ref().unwrap();
        let hand_pose = HandPose { rigid: pose, articulation: hand.demo_articulation.clone() };
        let (rigid, deformed) = (fresh.rigid(&pose), fresh.deformed(hand, &hand_pose));
        assert!(rigid.ibs_zhao.is_some() && deformed.ibs_difference.is_some());
        assert_eq!(read.rigid(&pose), rigid);
        assert_eq!(read.deformed(second.hand.as_ref().unwrap(), &hand_pose), deformed);
        // A file that does not verify is computed again (and replaced): the same reference.
        let file = std::fs::read_dir(&folder)
            .unwrap()
            .map(|f| f.unwrap().path())
            .find(|p| p.extension().is_some_and(|x| x == "ref"))
            .unwrap();
        let mut bytes = std::fs::read(&file).unwrap();
        let middle = bytes.len() / 2;
        bytes[middle] ^= 1;
        std::fs::write(&file, &bytes).unwrap();
        let (third, _cache) = prepare();
        assert_eq!(third.scorer(ScoreLevel::All).unwrap().reference, fresh.reference);
        bytes[middle] ^= 1;
        assert_eq!(std::fs::read(&file).unwrap(), bytes, "replaced by the whole file");
        // The fast level keeps its own reference (without Zhao's descriptor).
        let fast = third.scorer(ScoreLevel::Fast).unwrap();
        assert_eq!(fast.reference.zhao, None);
        assert_eq!(fast.reference.contact, fresh.reference.contact);
        assert_eq!(files(), 2);
        let _ = std::fs::remove_dir_all(&folder);
    }

    /// The scores' IBS density (`score.samples`) and redraws (`score.redraw`) move the IBS
    /// differences only: a density at or above the interface's is the demo's own IBS, a lower
    /// one the IBS of the interface's first samples, a redraw that of samples drawn afresh (at
    /// any density); contact and penetration are the same whatever either is.
    #[test]
    fn the_scores_density_and_redraws_move_only_the_ibs_differences() {
        let demo = Demo::parse(BUILTIN_DEMO, std::path::Path::new("builtin:demo")).unwrap();
        let turn = crate::geometry::Matrix4::new_rotation(Vector3::new(0.0, 0.0, 0.3));
        let target = Object { mesh: MeshSource::Builtin("slim_can".into()), transform: turn };
        let a = Analogy::prepare(&demo, &target, &Options::default(), &InterfaceCache::new(2)).unwrap();
        let (d, placement, seed) = (&a.setup.demo, a.demo.anchor.transform(), a.demo.interface.seed);
        let n = d.anchor_samples.points.len();
        let scorer = |samples: usize, seed: u64, redraw: bool| {
            Scorer::new(&a.setup, placement, samples, seed, redraw, true, None)
        };
        let full = scorer(n, seed, false);
        assert!(full.samples.whole_interface);
        assert_eq!(scorer(2 * n, seed, false).reference, full.reference, "above the interface's: its own");
        let thin = scorer(n / 2, seed, false);
        let (da, ds) = (&d.anchor_samples.points[..n / 2], &d.source_samples.points[..n / 2]);
        let ibs = compute_ibs(da, ds).unwrap();
        assert_eq!(thin.reference.descriptor, ibs_descriptor(&ibs, da, &full.up, IBS_CLIP));
        let redrawn = crate::demo::ScoreConfig { samples: 0, redraw: 1 }.seed(seed);
        assert_ne!(redrawn, seed);
        assert_eq!(crate::demo::ScoreConfig::default().seed(seed), seed, "no redraw: the demo's seed");
        let fresh = scorer(n, redrawn, true);
        assert!(!fresh.samples.whole_interface && fresh.samples.anchor.points.len() == n);
        assert_ne!(fresh.samples.anchor.points, d.anchor_samples.points);
        let pose = RigidPose::identity_about(a.setup.frame.source);
        let f = full.rigid(&pose);
        for s in [thin.rigid(&pose), scorer(n, redrawn, false).rigid(&pose), fresh.rigid(&pose)] {
            let others = |s: &Scores| (s.precision, s.recall, s.f1, s.penetration_cm3, s.dv_cm3);
            assert_eq!(others(&s), others(&f));
            assert!(s.ibs_difference.is_some() && s.ibs_difference != f.ibs_difference);
            assert!(s.ibs_zhao.is_some() && s.ibs_zhao != f.ibs_zhao);
        }
    }
}
