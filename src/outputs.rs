//! Where the commands (and the Python package's `record=` and `eval`) write, checked before
//! any work. Each output must be a file that can be written (not a folder, a FIFO or a device,
//! in a folder that exists and takes new files), and it must be none of the command's inputs
//! (the files a demo names included) and no other of its outputs, however the paths are
//! spelled: symlinks, `..` and hard links name the same file. A file's name must not say it is
//! of another kind than the one written there (JSON into `a.rrd` would replace a recording with
//! text, and no viewer would open it again).

use crate::demo::{Anchor, Demo, HandSource, MeshSource, Object};
use crate::mesh::write::check_format;
use anyhow::{anyhow, bail};
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};

/// The file a path names: an existing one by device and inode, one not there yet by its
/// folder's canonical path and its name.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Identity {
    Inode(u64, u64),
    New(PathBuf),
}

/// How many symlinks are followed before giving up (the kernel's own limit).
const MAX_LINKS: usize = 40;

/// The path that writing `path` creates: a dangling symlink writes its target.
fn through_links(path: &Path) -> PathBuf {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        let Ok(target) = std::fs::read_link(&p) else { break };
        // A relative target is relative to the link's folder; `join` keeps an absolute one.
        p = p.parent().unwrap_or(Path::new("")).join(target);
    }
    p
}

fn folder_of(path: &Path) -> &Path {
    path.parent().filter(|f| !f.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

fn identity(path: &Path) -> Option<Identity> {
    if let Ok(m) = std::fs::metadata(path) {
        return Some(Identity::Inode(m.dev(), m.ino()));
    }
    let p = through_links(path);
    let name = p.file_name()?;
    Some(Identity::New(std::fs::canonicalize(folder_of(&p)).ok()?.join(name)))
}

/// What kind of file system object `m` is, when it is not a regular file or a folder.
fn special_kind(m: &std::fs::Metadata) -> Option<&'static str> {
    let t = m.file_type();
    [
        (t.is_fifo(), "a FIFO (named pipe)"),
        (t.is_char_device(), "a character device"),
        (t.is_block_device(), "a block device"),
        (t.is_socket(), "a socket"),
    ]
    .into_iter()
    .find_map(|(is, kind)| is.then_some(kind))
}

/// What an output file holds, so that its name can be checked against it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Written {
    /// A JSON document (`dina run --output`, `dina itf --export`, keypoints).
    Json,
    /// A demo file (TOML).
    Demo,
    /// A Rerun recording.
    Recording,
}

impl Written {
    fn name(self) -> &'static str {
        match self {
            Written::Json => "JSON",
            Written::Demo => "a demo (TOML)",
            Written::Recording => "a Rerun recording",
        }
    }

    fn extension(self) -> &'static str {
        match self {
            Written::Json => "json",
            Written::Demo => "toml",
            Written::Recording => "rrd",
        }
    }
}

/// The kinds of file that dina reads or writes, by extension: an output named so holds that
/// kind or is refused. Other names (none, `.txt`, `.out`) take any output.
const KNOWN_EXTENSIONS: &[(&str, &str)] = &[
    ("rrd", "a Rerun recording"),
    ("json", "a JSON file"),
    ("jsonl", "a JSON lines file"),
    ("toml", "a TOML file (a demo or manifest)"),
    ("obj", "a mesh"),
    ("ply", "a mesh"),
    ("stl", "a mesh"),
    ("glb", "a mesh"),
    ("gltf", "a mesh"),
    ("npz", "a NumPy archive"),
    ("npy", "a NumPy array"),
    ("pkl", "a pickle (a MANO model)"),
    ("csv", "a CSV table"),
    ("svg", "an image"),
    ("png", "an image"),
];

/// Refuses an output whose name says it is a kind of file other than the one written there.
fn named_as(flag: &str, path: &Path, written: Written) -> anyhow::Result<()> {
    let Some(ext) = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase) else { return Ok(()) };
    match KNOWN_EXTENSIONS.iter().find(|(e, _)| *e == ext) {
        Some((e, kind)) if *e != written.extension() => bail!(
            "{flag} {}: a .{e} name says {kind}, but {flag} writes {}; give a path ending in .{}",
            path.display(),
            written.name(),
            written.extension()
        ),
        _ => Ok(()),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    File(Written),
    /// A mesh file: its extension must be a format dina writes.
    Mesh,
    /// A file a folder output (`--output-all`, `eval --out`) may write: checked against the
    /// inputs and the other outputs only (the folder is made when the work starts).
    InFolder,
}

/// An output: its flag, its path and what is written there.
type Output = (String, PathBuf, Kind);

/// A command's inputs and outputs, to be checked together before the work.
#[derive(Default)]
pub struct Files {
    /// (what it is, e.g. `--target` or `the anchor mesh demo.toml names`; path).
    inputs: Vec<(String, PathBuf)>,
    /// (flag, path, kind).
    outputs: Vec<Output>,
}

impl Files {
    pub fn input(&mut self, what: impl Into<String>, path: &Path) -> &mut Self {
        self.inputs.push((what.into(), path.to_path_buf()));
        self
    }

    /// A transform flag's value, when it is the path of a file holding the numbers.
    pub fn transform(&mut self, flag: &str, value: Option<&str>) -> &mut Self {
        match value {
            Some(v) if Path::new(v).is_file() => self.input(flag, Path::new(v)),
            _ => self,
        }
    }

    pub fn object(&mut self, what: impl Into<String>, object: &Object) -> &mut Self {
        if let MeshSource::File(p) = &object.mesh {
            self.input(what, p);
        }
        self
    }

    /// A hand's files: a skinned-hand/1 JSON and the mesh it names, or a MANO model.
    pub fn hand(&mut self, what: &str, hand: &HandSource) -> &mut Self {
        match hand {
            HandSource::Builtin => {}
            HandSource::Skinned(json) => {
                self.input(what, json);
                if let Some(mesh) = skinned_mesh(json) {
                    self.input(format!("the mesh {} names", json.display()), &mesh);
                }
            }
            HandSource::Mano { path, .. } => {
                self.input(what, path);
            }
        }
        self
    }

    /// A demo file and every file it names: its anchor (mesh, or hand files), its captured MANO
    /// pose file, its source.
    pub fn demo(&mut self, demo: &Demo) -> &mut Self {
        let file = demo.path.display().to_string();
        self.input(format!("the demo file {file}"), &demo.path);
        if let Some(pose) = mano_pose_file(&demo.path) {
            self.input(format!("the MANO pose file {file} names"), &pose);
        }
        self.named_by(demo, &format!(" {file} names"))
    }

    /// The files a demo made in memory names (its `path` only a name): its anchor (mesh, or
    /// hand files) and its source.
    pub fn demo_in_memory(&mut self, demo: &Demo) -> &mut Self {
        self.named_by(demo, " of the demo")
    }

    /// A demo's anchor and source files, each described as "the anchor mesh{named}".
    fn named_by(&mut self, demo: &Demo, named: &str) -> &mut Self {
        match &demo.anchor {
            Anchor::Rigid(o) => {
                self.object(format!("the anchor mesh{named}"), o);
            }
            Anchor::Hand(h) => {
                self.hand(&format!("the hand{named}"), &h.hand);
            }
        }
        self.object(format!("the source mesh{named}"), &demo.source)
    }

    /// An output file holding `written`.
    pub fn output(&mut self, flag: &str, path: Option<&Path>, written: Written) -> &mut Self {
        self.add_output(flag, path, Kind::File(written))
    }

    /// An output mesh (.obj, .ply).
    pub fn mesh_output(&mut self, flag: &str, path: Option<&Path>) -> &mut Self {
        self.add_output(flag, path, Kind::Mesh)
    }

    /// A folder output and the names of the files that may be written in it.
    pub fn folder_output(
        &mut self,
        flag: &str,
        folder: &Path,
        names: impl IntoIterator<Item = String>,
    ) -> anyhow::Result<&mut Self> {
        if let Ok(m) = std::fs::metadata(folder) {
            anyhow::ensure!(
                m.is_dir(),
                "{flag} {}: is a file, not a folder; give a folder (it is created if it does not exist)",
                folder.display()
            );
        }
        for name in names {
            self.add_output(flag, Some(&folder.join(name)), Kind::InFolder);
        }
        Ok(self)
    }

    fn add_output(&mut self, flag: &str, path: Option<&Path>, kind: Kind) -> &mut Self {
        if let Some(p) = path {
            self.outputs.push((flag.to_string(), p.to_path_buf(), kind));
        }
        self
    }

    /// Refuses an output that is an input or another output, then one that cannot be written.
    pub fn check(&self) -> anyhow::Result<()> {
        let inputs: Vec<(&String, &PathBuf, (u64, u64))> = self
            .inputs
            .iter()
            .filter_map(|(what, p)| std::fs::metadata(p).ok().map(|m| (what, p, (m.dev(), m.ino()))))
            .collect();
        let outputs: Vec<(&Output, Option<Identity>)> = self.outputs.iter().map(|o| (o, identity(&o.1))).collect();
        for (k, ((flag, path, _), id)) in outputs.iter().enumerate() {
            let Some(id) = id else { continue };
            if let Some((what, input, _)) = inputs.iter().find(|(_, _, i)| *id == Identity::Inode(i.0, i.1)) {
                bail!(
                    "{flag} {} and {what} ({}) are the same file: writing {flag} would destroy that input; give {flag} another path",
                    path.display(),
                    input.display()
                );
            }
            if let Some(((other, other_path, _), _)) = outputs[..k].iter().find(|(_, o)| o.as_ref() == Some(id)) {
                bail!(
                    "{other} {} and {flag} {} are the same file: one output would replace the other; give each output its own path",
                    other_path.display(),
                    path.display()
                );
            }
        }
        for (flag, path, kind) in &self.outputs {
            match kind {
                Kind::File(written) => {
                    named_as(flag, path, *written)?;
                    writable(flag, path)?;
                }
                Kind::Mesh => {
                    writable(flag, path)?;
                    check_format(path).map_err(|e| anyhow!("{flag}: {e}"))?;
                }
                Kind::InFolder => {}
            }
        }
        Ok(())
    }
}

/// An output file that can be written: a regular file or a new name, in a folder that exists and
/// takes files. Nothing is left behind and an existing file is not changed.
fn writable(flag: &str, path: &Path) -> anyhow::Result<()> {
    let p = path.display();
    if path.file_name().is_none() || path.as_os_str().to_string_lossy().ends_with('/') {
        bail!("{flag} {p}: names a folder; give the path of a file to write");
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => {
            bail!("{flag} {p}: is a folder; give the path of a file to write (a new name in it, for instance)")
        }
        Ok(m) => {
            if let Some(kind) = special_kind(&m) {
                bail!("{flag} {p}: is {kind}, not a regular file; dina writes its outputs into files: give the path of a file");
            }
            // Opened for writing without truncating it: the file stays as it is.
            std::fs::OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(|e| anyhow!("{flag} {p}: cannot be written ({e}); give a path you can write to"))?;
        }
        Err(_) => {
            let target = through_links(path);
            let folder = folder_of(&target);
            match std::fs::metadata(folder) {
                Ok(m) if m.is_dir() => {}
                Ok(_) => bail!("{flag} {p}: {} is not a folder; give a path in a folder", folder.display()),
                Err(_) => bail!("{flag} {p}: the folder {} does not exist; create it first", folder.display()),
            }
            std::fs::OpenOptions::new().write(true).create_new(true).open(&target).map_err(|e| {
                anyhow!(
                    "{flag} {p}: cannot create a file in {} ({e}); choose a folder you can write to",
                    folder.display()
                )
            })?;
            let _ = std::fs::remove_file(&target);
        }
    }
    Ok(())
}

/// The mesh a skinned-hand/1 file names, resolved as `dina::hand::file` loads it (relative to
/// the file); `None` when the file cannot be read (its loading reports that).
fn skinned_mesh(json: &Path) -> Option<PathBuf> {
    crate::hand::file::named_mesh(json).ok().flatten()
}

/// `[anchor.mano] file` of a demo file, relative to the demo file as the demo reads it.
fn mano_pose_file(demo: &Path) -> Option<PathBuf> {
    let text = std::fs::read_to_string(demo).ok()?;
    let table: toml::Table = toml::from_str(&text).ok()?;
    let file = table.get("anchor")?.get("mano")?.get("file")?.as_str()?;
    Some(folder_of(demo).join(file))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dina-outputs-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("sub")).unwrap();
        d
    }

    fn clash(input: &Path, output: &Path) -> Option<String> {
        let mut f = Files::default();
        f.input("--target", input).output("--output", Some(output), Written::Json);
        f.check().err().map(|e| e.to_string())
    }

    #[test]
    fn every_spelling_of_an_input_is_the_input() {
        let d = scratch("spellings");
        let input = d.join("mesh.obj");
        std::fs::write(&input, "v 0 0 0\n").unwrap();
        std::os::unix::fs::symlink(&input, d.join("link.obj")).unwrap();
        std::fs::hard_link(&input, d.join("hard.obj")).unwrap();
        for spelling in [input.clone(), d.join("sub/../mesh.obj"), d.join("link.obj"), d.join("hard.obj")] {
            let e = clash(&input, &spelling).unwrap_or_else(|| panic!("{} is the input", spelling.display()));
            assert!(e.contains("--output") && e.contains("--target") && e.contains("another path"), "{e}");
        }
        assert_eq!(std::fs::read_to_string(&input).unwrap(), "v 0 0 0\n");
        assert_eq!(clash(&input, &d.join("other.json")), None);
    }

    #[test]
    fn two_outputs_that_are_one_new_file_clash() {
        let d = scratch("two-outputs");
        // A dangling symlink writes its target: the same new file as the target's own name.
        std::os::unix::fs::symlink("new.json", d.join("sub/../dangling.json")).unwrap();
        let mut f = Files::default();
        f.output("--output", Some(&d.join("new.json")), Written::Json).output(
            "--record",
            Some(&d.join("sub/../dangling.json")),
            Written::Recording,
        );
        let e = f.check().unwrap_err().to_string();
        assert!(e.contains("--output") && e.contains("--record") && e.contains("its own path"), "{e}");
        assert!(!d.join("new.json").exists());
        let mut f = Files::default();
        f.output("--output", Some(&d.join("a.json")), Written::Json).output(
            "--record",
            Some(&d.join("b.rrd")),
            Written::Recording,
        );
        f.check().unwrap();
        assert!(!d.join("a.json").exists() && !d.join("b.rrd").exists(), "the probe leaves nothing");
    }

    #[test]
    fn outputs_that_cannot_be_files_are_refused() {
        let d = scratch("kinds");
        let refused = |path: &Path, words: &[&str]| {
            let mut f = Files::default();
            f.output("--output", Some(path), Written::Json);
            let e = f.check().unwrap_err().to_string();
            for w in words {
                assert!(e.contains(w), "{}: {e} should say {w:?}", path.display());
            }
        };
        refused(&d, &["is a folder"]);
        refused(&d.join("sub/.."), &["names a folder"]);
        refused(&d.join("missing/x.json"), &["does not exist", "create it first"]);
        refused(Path::new("/dev/full"), &["character device", "not a regular file"]);
        std::fs::write(d.join("file"), "").unwrap();
        refused(&d.join("file/x.json"), &["is not a folder"]);
    }

    #[test]
    fn an_output_named_as_another_kind_of_file_is_refused_and_left_as_it_is() {
        let d = scratch("names");
        std::fs::write(d.join("run.rrd"), "a recording").unwrap();
        for (path, written, words) in [
            (d.join("run.rrd"), Written::Json, [".rrd name says a Rerun recording", "writes JSON", "ending in .json"]),
            (
                d.join("demo.TOML"),
                Written::Recording,
                [".toml name says a TOML", "a Rerun recording", "ending in .rrd"],
            ),
            (d.join("mesh.obj"), Written::Demo, [".obj name says a mesh", "a demo (TOML)", "ending in .toml"]),
        ] {
            let mut f = Files::default();
            f.output("--out", Some(&path), written);
            let e = f.check().unwrap_err().to_string();
            assert!(words.iter().all(|w| e.contains(w)), "{e}");
        }
        assert_eq!(std::fs::read_to_string(d.join("run.rrd")).unwrap(), "a recording");
        for (name, written) in
            [("a.json", Written::Json), ("b.RRD", Written::Recording), ("c", Written::Demo), ("d.txt", Written::Json)]
        {
            let mut f = Files::default();
            f.output("--out", Some(&d.join(name)), written);
            f.check().unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }
}
