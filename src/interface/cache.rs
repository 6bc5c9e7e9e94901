//! The demo's interface computed once: interactions kept by the content hash of their inputs
//! (both meshes' vertices and triangles, and the settings), so a demo used against a thousand
//! targets pays for its IBS once: in memory within a process, and optionally in a folder on disk
//! across processes ([`InterfaceCache::with_folder`]). The result is the same as computing it
//! again (the computation is a pure function of those inputs, and a stored file is only used
//! when its checksum verifies and it carries the same hash); a file that does not verify is
//! computed again and replaced, with a warning ([`InterfaceCache::warnings`]).

use super::{stored, IbsError, Interaction, InterfaceSettings};
use crate::mesh::Mesh;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

type Slot = Arc<OnceLock<Result<Arc<Interaction>, IbsError>>>;

/// Files kept in a cache folder; the oldest go first.
const FOLDER_CAPACITY: usize = 64;

/// Interactions by content hash; at most `capacity` kept in memory (the oldest goes first).
pub struct InterfaceCache {
    capacity: usize,
    entries: Mutex<Vec<([u8; 32], Slot)>>,
    folder: Option<PathBuf>,
    /// How many interactions were computed, and how many read from the folder.
    computed: AtomicUsize,
    read: AtomicUsize,
    /// Why the folder could not be written (the run goes on without it).
    folder_error: Mutex<Option<String>>,
    /// Stored files that did not verify (each computed again and replaced).
    refused: Mutex<Vec<String>>,
    /// Set (by a user's Ctrl-C) to stop an interface being computed.
    stop: Option<crate::cancel::Cancel>,
    /// Values derived from a demo alone, kept beside its interfaces ([`DerivedStore`]).
    derived: DerivedMemory,
}

type DerivedSlot = Arc<OnceLock<Arc<[u8]>>>;
/// Derived values by key, shared by an [`InterfaceCache`] and its [`DerivedStore`]s.
type DerivedMemory = Arc<Mutex<Vec<([u8; 32], DerivedSlot)>>>;

/// Where values computed from a demo alone (the scores' reference: the demo's contact,
/// penetration and descriptors) are kept beside its interface: in memory as long as the
/// [`InterfaceCache`] it came from, and as files in its folder when it has one, each under a key
/// its user makes from [`Self::interface_key`] and whatever else the value depends on. The
/// store keeps bytes: encoding them, and checking them when read back, is its user's.
#[derive(Clone)]
pub struct DerivedStore {
    interface: [u8; 32],
    folder: Option<PathBuf>,
    memory: DerivedMemory,
    capacity: usize,
}

impl DerivedStore {
    /// The content hash of the interface this store belongs to ([`content_hash`]).
    pub fn interface_key(&self) -> &[u8; 32] {
        &self.interface
    }

    /// The bytes kept under `key`: from memory, else from the folder when `accept` takes the
    /// file's bytes, else `compute()`'s (computed once however many threads ask), kept in both.
    pub fn get_or_compute(
        &self,
        key: &[u8; 32],
        accept: impl Fn(&[u8]) -> bool + Sync,
        compute: impl FnOnce() -> Vec<u8> + Send,
    ) -> Arc<[u8]> {
        let slot = {
            let mut memory = self.memory.lock().unwrap_or_else(|e| e.into_inner());
            match memory.iter().find(|(k, _)| k == key) {
                Some((_, slot)) => slot.clone(),
                None => {
                    if memory.len() >= self.capacity {
                        memory.remove(0);
                    }
                    let slot = DerivedSlot::default();
                    memory.push((*key, slot.clone()));
                    slot
                }
            }
        };
        // Isolated, as the interfaces are: `compute` runs in parallel, and is asked for from
        // rayon's workers.
        slot.get_or_init(|| {
            crate::parallel::isolated(|| {
                let file = self.folder.as_ref().map(|f| f.join(format!("{}.ref", hex(key))));
                if let Some(bytes) = file.as_ref().and_then(|f| std::fs::read(f).ok()).filter(|b| accept(b)) {
                    return bytes.into();
                }
                let bytes = compute();
                if let Some(folder) = &self.folder {
                    // Best effort: without the file the next process computes it again.
                    let _ = write_whole(folder, &format!("{}.ref", hex(key)), &bytes, "ref");
                }
                bytes.into()
            })
        })
        .clone()
    }
}

impl Default for InterfaceCache {
    fn default() -> Self {
        Self::new(16)
    }
}

/// The source of everything that computes an [`Interaction`] from two meshes, and the
/// dependencies' versions. A stored interface is used only by a build of this same code: the
/// commit alone is not enough, as it says nothing of uncommitted changes and can be stale in a
/// target folder shared by two checkouts (a run of 2026-12-15 read interfaces an older build
/// had stored under the same commit string, their ITF distances 1.5e-9 m apart).
const CODE: &[&[u8]] = &[
    include_bytes!("mod.rs"),
    include_bytes!("ibs.rs"),
    include_bytes!("itf.rs"),
    include_bytes!("near.rs"),
    include_bytes!("shell.rs"),
    include_bytes!("stored.rs"),
    include_bytes!("cache.rs"),
    include_bytes!("../sampling.rs"),
    include_bytes!("../distance/mod.rs"),
    include_bytes!("../distance/bvh.rs"),
    include_bytes!("../geometry/mod.rs"),
    include_bytes!("../geometry/delaunay.rs"),
    include_bytes!("../geometry/order.rs"),
    include_bytes!("../geometry/point_triangle.rs"),
    include_bytes!("../geometry/pose.rs"),
    include_bytes!("../geometry/segment_segment.rs"),
    include_bytes!("../geometry/transform.rs"),
    include_bytes!("../geometry/weld.rs"),
    include_bytes!("../mesh/mod.rs"),
    include_bytes!("../mesh/validate.rs"),
    include_bytes!("../../Cargo.lock"),
];

/// SHA-256 of [`CODE`], taken once.
fn code_digest() -> [u8; 32] {
    static DIGEST: OnceLock<[u8; 32]> = OnceLock::new();
    *DIGEST.get_or_init(|| {
        let mut h = Sha256::new();
        for code in CODE {
            h.update((code.len() as u64).to_le_bytes());
            h.update(code);
        }
        h.finalize().into()
    })
}

/// SHA-256 of the inputs of [`Interaction::compute`], and of the dina build that computes it
/// (so a stored interface never outlives a change of the code that made it).
pub fn content_hash(anchor: &Mesh, source: &Mesh, settings: &InterfaceSettings) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(concat!(env!("CARGO_PKG_VERSION"), " ", env!("DINA_GIT_COMMIT")).as_bytes());
    h.update(code_digest());
    for mesh in [anchor, source] {
        h.update((mesh.vertices.len() as u64).to_le_bytes());
        for v in &mesh.vertices {
            for c in v.iter() {
                h.update(c.to_bits().to_le_bytes());
            }
        }
        h.update((mesh.triangles.len() as u64).to_le_bytes());
        for t in &mesh.triangles {
            for i in t {
                h.update(i.to_le_bytes());
            }
        }
    }
    for x in [settings.anchor_samples as u64, settings.source_samples as u64, settings.seed] {
        h.update(x.to_le_bytes());
    }
    h.finalize().into()
}

impl InterfaceCache {
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity: capacity.max(1),
            entries: Mutex::new(Vec::new()),
            folder: None,
            computed: AtomicUsize::new(0),
            read: AtomicUsize::new(0),
            folder_error: Mutex::new(None),
            refused: Mutex::new(Vec::new()),
            stop: None,
            derived: Arc::default(),
        }
    }

    /// The store of values derived from the demo whose interface has key `interface` (as
    /// [`Self::get_keyed`] gives it), sharing this cache's memory and folder.
    pub fn derived(&self, interface: [u8; 32]) -> DerivedStore {
        DerivedStore {
            interface,
            folder: self.folder.clone(),
            memory: self.derived.clone(),
            capacity: 4 * self.capacity,
        }
    }

    /// Stops computing an interface soon after `cancel` is set (its result is then
    /// [`IbsError::Stopped`], and nothing is kept).
    pub fn with_stop(mut self, cancel: crate::cancel::Cancel) -> Self {
        self.stop = Some(cancel);
        self
    }

    /// Whether the stop of [`Self::with_stop`] has been set: the work that prepares a run beside
    /// its interface (a large target's surface) gives up too.
    pub fn stopped(&self) -> bool {
        self.stop.as_ref().is_some_and(|c| c.is_cancelled())
    }

    /// Also keeps interactions as files in `folder` (created when needed), for later processes.
    pub fn with_folder(mut self, folder: PathBuf) -> Self {
        self.folder = Some(folder);
        self
    }

    /// [`Self::with_folder`] when there is a folder (`None`: the user asked for none, or has
    /// no home to keep one in).
    pub fn with_folder_if(mut self, folder: Option<PathBuf>) -> Self {
        self.folder = folder;
        self
    }

    /// (computed, read from the folder) so far.
    pub fn counts(&self) -> (usize, usize) {
        (self.computed.load(Ordering::Relaxed), self.read.load(Ordering::Relaxed))
    }

    /// What the user should know of the folder: stored files that did not verify (computed
    /// again and replaced), and why the folder could not be written, if it could not.
    pub fn warnings(&self) -> Vec<String> {
        let mut all = self.refused.lock().map(|r| r.clone()).unwrap_or_default();
        all.extend(self.folder_error.lock().ok().and_then(|e| e.clone()));
        all
    }

    fn file(folder: &Path, key: &[u8; 32]) -> PathBuf {
        folder.join(format!("{}.itf", hex(key)))
    }

    fn load_or_compute(
        &self,
        key: &[u8; 32],
        anchor: &Mesh,
        source: &Mesh,
        settings: &InterfaceSettings,
    ) -> Result<Arc<Interaction>, IbsError> {
        if let Some(folder) = &self.folder {
            let file = Self::file(folder, key);
            match read(&file, key) {
                Ok(Some(it)) => {
                    self.read.fetch_add(1, Ordering::Relaxed);
                    return Ok(Arc::new(it));
                }
                Ok(None) => {}
                Err(why) => {
                    let message =
                        format!("{}: {why}; its interface is computed again and the file replaced", file.display());
                    self.refused.lock().unwrap_or_else(|e| e.into_inner()).push(message);
                }
            }
        }
        let stop = &self.stop;
        let it =
            Interaction::compute_until(anchor, source, settings, &|| stop.as_ref().is_some_and(|c| c.is_cancelled()))?;
        self.computed.fetch_add(1, Ordering::Relaxed);
        if let Some(folder) = &self.folder {
            if let Err(e) = store(folder, key, &it) {
                let message = format!("{}: cannot keep the demo's interface there ({e})", folder.display());
                if let Ok(mut slot) = self.folder_error.lock() {
                    *slot = Some(message);
                }
            }
        }
        Ok(Arc::new(it))
    }

    /// The interaction of `anchor` and `source`: from the cache, or computed (once, even when
    /// several threads ask for it at the same time) and kept.
    pub fn get(
        &self,
        anchor: &Mesh,
        source: &Mesh,
        settings: &InterfaceSettings,
    ) -> Result<Arc<Interaction>, IbsError> {
        self.get_keyed(anchor, source, settings).map(|(it, _)| it)
    }

    /// [`Self::get`], with the interaction's key ([`content_hash`]: the meshes are hashed once).
    pub fn get_keyed(
        &self,
        anchor: &Mesh,
        source: &Mesh,
        settings: &InterfaceSettings,
    ) -> Result<(Arc<Interaction>, [u8; 32]), IbsError> {
        let key = content_hash(anchor, source, settings);
        let slot = {
            let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
            match entries.iter().find(|(k, _)| *k == key) {
                Some((_, slot)) => slot.clone(),
                None => {
                    if entries.len() >= self.capacity {
                        entries.remove(0);
                    }
                    let slot = Slot::default();
                    entries.push((key, slot.clone()));
                    slot
                }
            }
        };
        // Isolated: the IBS is computed in parallel, and asked for from rayon's workers.
        slot.get_or_init(|| crate::parallel::isolated(|| self.load_or_compute(&key, anchor, source, settings)))
            .clone()
            .map(|it| (it, key))
    }

    /// How many interactions are kept.
    pub fn len(&self) -> usize {
        self.entries.lock().map(|e| e.len()).unwrap_or(0)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Why a stored interface file cannot be used (it is then computed again).
#[derive(Debug, thiserror::Error)]
enum Unusable {
    #[error("{0}")]
    Refused(stored::Refused),
    #[error("cannot read it ({0})")]
    Unreadable(std::io::Error),
}

/// The interaction stored in `file` under `key`: `None` when there is no such file (nothing to
/// warn of), an error saying why when there is one that cannot be used.
fn read(file: &Path, key: &[u8; 32]) -> Result<Option<Interaction>, Unusable> {
    match std::fs::read(file) {
        Ok(bytes) => stored::decode(key, &bytes).map(Some).map_err(Unusable::Refused),
        // Also a folder that does not exist, or that is a file: storing says so.
        Err(e) if matches!(e.kind(), std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory) => Ok(None),
        Err(e) => Err(Unusable::Unreadable(e)),
    }
}

/// A key in hexadecimal (the files' names).
fn hex(key: &[u8; 32]) -> String {
    key.iter().map(|b| format!("{b:02x}")).collect()
}

fn store(folder: &Path, key: &[u8; 32], it: &Interaction) -> std::io::Result<()> {
    write_whole(folder, &format!("{}.itf", hex(key)), &stored::encode(key, it), "itf")
}

/// Writes `name` in `folder` whole or not at all (a temporary file of this process and call, in
/// the same folder, renamed over it: processes sharing the folder each see an old file or a
/// whole new one), then keeps the folder to its newest [`FOLDER_CAPACITY`] files ending in
/// `extension`.
fn write_whole(folder: &Path, name: &str, bytes: &[u8], extension: &str) -> std::io::Result<()> {
    static CALLS: AtomicUsize = AtomicUsize::new(0);
    std::fs::create_dir_all(folder)?;
    let path = folder.join(name);
    let call = CALLS.fetch_add(1, Ordering::Relaxed);
    let tmp = path.with_extension(format!("tmp{}-{call}", std::process::id()));
    let written = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, &path));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    let mut files: Vec<(std::time::SystemTime, PathBuf)> = std::fs::read_dir(folder)?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == extension))
        .filter_map(|e| Some((e.metadata().ok()?.modified().ok()?, e.path())))
        .collect();
    if files.len() > FOLDER_CAPACITY {
        files.sort();
        for (_, old) in &files[..files.len() - FOLDER_CAPACITY] {
            let _ = std::fs::remove_file(old);
        }
    }
    Ok(())
}

/// The folder `dina` keeps interfaces in by default: `$DINA_CACHE_DIR`, else
/// `$XDG_CACHE_HOME/dina/interfaces`, else `$HOME/.cache/dina/interfaces`.
pub fn default_folder() -> Option<PathBuf> {
    let env = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    env("DINA_CACHE_DIR")
        .or_else(|| env("XDG_CACHE_HOME").map(|d| d.join("dina/interfaces")))
        .or_else(|| env("HOME").map(|d| d.join(".cache/dina/interfaces")))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every source file of the folders that compute an interface is in the key's [`CODE`] (a
    /// file added there and not listed would let a stored interface outlive a change of it).
    #[test]
    fn the_key_covers_the_code_that_computes_an_interface() {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut files = vec![src.join("sampling.rs"), src.join("mesh/mod.rs"), src.join("mesh/validate.rs")];
        for folder in ["interface", "distance", "geometry"] {
            for entry in std::fs::read_dir(src.join(folder)).unwrap() {
                files.push(entry.unwrap().path());
            }
        }
        for file in files.iter().filter(|f| f.extension().is_some_and(|e| e == "rs")) {
            let bytes = std::fs::read(file).unwrap();
            assert!(CODE.contains(&bytes.as_slice()), "{} is not in interface::cache::CODE", file.display());
        }
        assert!(CODE.contains(&std::fs::read(src.join("../Cargo.lock")).unwrap().as_slice()));
    }

    #[test]
    fn the_same_inputs_are_computed_once_and_others_apart() {
        let anchor = crate::builtin::by_name("rack").unwrap();
        let source = crate::builtin::by_name("ring").unwrap();
        let settings = InterfaceSettings { anchor_samples: 400, source_samples: 400, seed: 3 };
        let cache = InterfaceCache::new(2);
        let a = cache.get(&anchor, &source, &settings).unwrap();
        let b = cache.get(&anchor, &source, &settings).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        let fresh = Interaction::compute(&anchor, &source, &settings).unwrap();
        assert_eq!(a.itf.indices, fresh.itf.indices);
        assert_eq!(a.itf.distance, fresh.itf.distance);
        let other = cache.get(&anchor, &source, &InterfaceSettings { seed: 4, ..settings.clone() }).unwrap();
        assert!(!Arc::ptr_eq(&a, &other));
        let moved = source.transformed(&crate::geometry::Matrix4::new_translation(&crate::geometry::Vector3::x()));
        assert_ne!(content_hash(&anchor, &source, &settings), content_hash(&anchor, &moved, &settings));
        assert_eq!(cache.len(), 2);
    }

    #[test]
    fn a_folder_serves_later_caches_and_a_damaged_file_is_computed_again() {
        let anchor = crate::builtin::by_name("rack").unwrap();
        let source = crate::builtin::by_name("ring").unwrap();
        let settings = InterfaceSettings { anchor_samples: 300, source_samples: 300, seed: 1 };
        let folder = std::env::temp_dir().join(format!("dina-cache-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&folder);
        let first = InterfaceCache::new(4).with_folder(folder.clone());
        let a = first.get(&anchor, &source, &settings).unwrap();
        assert_eq!(first.counts(), (1, 0));
        let second = InterfaceCache::new(4).with_folder(folder.clone());
        let b = second.get(&anchor, &source, &settings).unwrap();
        assert_eq!(second.counts(), (0, 1));
        assert_eq!((&a.itf, &a.ibs, &a.anchor_samples), (&b.itf, &b.ibs, &b.anchor_samples));
        let file = InterfaceCache::file(&folder, &content_hash(&anchor, &source, &settings));
        let bytes = std::fs::read(&file).unwrap();
        std::fs::write(&file, &bytes[..bytes.len() / 3]).unwrap();
        let third = InterfaceCache::new(4).with_folder(folder.clone());
        let c = third.get(&anchor, &source, &settings).unwrap();
        assert_eq!(third.counts(), (1, 0));
        assert_eq!(c.itf, a.itf);
        let warnings = third.warnings();
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(warnings[0].contains(&file.display().to_string()) && warnings[0].contains("cut short"), "{warnings:?}");
        // Replaced by a whole file: the next cache reads it, with nothing to warn of.
        assert_eq!(std::fs::read(&file).unwrap(), bytes);
        let fourth = InterfaceCache::new(4).with_folder(folder.clone());
        fourth.get(&anchor, &source, &settings).unwrap();
        assert_eq!((fourth.counts(), fourth.warnings().len()), ((0, 1), 0));
        // One bit of one stored value flipped: refused, computed again, replaced.
        let mut flipped = bytes.clone();
        flipped[bytes.len() / 2] ^= 4;
        std::fs::write(&file, &flipped).unwrap();
        let fifth = InterfaceCache::new(4).with_folder(folder.clone());
        let e = fifth.get(&anchor, &source, &settings).unwrap();
        assert_eq!(fifth.counts(), (1, 0));
        assert_eq!((&e.itf, &e.ibs), (&a.itf, &a.ibs));
        assert!(fifth.warnings()[0].contains("does not match its checksum"), "{:?}", fifth.warnings());
        assert_eq!(std::fs::read(&file).unwrap(), bytes);
        assert!(
            std::fs::read_dir(&folder).unwrap().all(|f| f.unwrap().path().extension().is_some_and(|x| x == "itf")),
            "no temporary file left"
        );
        let _ = std::fs::remove_dir_all(&folder);
    }

    /// A cache folder that is a file: nothing read, the interface computed, and a warning that
    /// it cannot be kept there.
    #[test]
    fn a_folder_that_is_a_file_is_a_warning() {
        let anchor = crate::builtin::by_name("rack").unwrap();
        let source = crate::builtin::by_name("ring").unwrap();
        let settings = InterfaceSettings { anchor_samples: 200, source_samples: 200, seed: 1 };
        let file = std::env::temp_dir().join(format!("dina-cache-file-{}", std::process::id()));
        std::fs::write(&file, "not a folder").unwrap();
        let cache = InterfaceCache::new(1).with_folder(file.clone());
        cache.get(&anchor, &source, &settings).unwrap();
        assert_eq!(cache.counts(), (1, 0));
        let warnings = cache.warnings();
        assert!(
            warnings.len() == 1
                && warnings[0].contains(&file.display().to_string())
                && warnings[0].contains("cannot keep"),
            "{warnings:?}"
        );
        let _ = std::fs::remove_file(&file);
    }
}
