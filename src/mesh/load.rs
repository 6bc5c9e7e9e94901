//! Reading OBJ (dina's own reader of the common records, tobj for the rest), PLY (the same
//! for vertex-and-face files, ply-rs-bw for the rest),
//! STL (stl_io) and glTF 2.0 (gltf: `.gltf`, `.glb`) files into a checked [`Mesh`].

mod gltf_mesh;
mod obj;
mod ply;

use super::validate::{self, MeshProblem, MeshWarning};
use super::Mesh;
use crate::geometry::Point3;
use std::path::{Path, PathBuf};

/// Why a mesh file could not be used. Every message names the file and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{}: no such file: looked for it in {} (a relative path in a demo, keypoints or manifest file starts from that file's folder, one on the command line from the current directory); check the path", .path.display(), looked_in(.path))]
    NotFound { path: PathBuf },
    #[error("{}: the file is {format}-compressed; decompress it first and give dina the .obj, .ply, .stl, .gltf or .glb inside", .path.display())]
    Compressed { path: PathBuf, format: &'static str },
    #[error("{}: the file is empty (0 bytes); give a mesh file with its vertices and faces", .path.display())]
    Empty { path: PathBuf },
    #[error("{}: cannot read the file ({source}); check that it is a readable file", .path.display())]
    Unreadable { path: PathBuf, source: std::io::Error },
    #[error("{}: unknown mesh format '{ext}'; dina reads .obj, .ply, .stl, .gltf and .glb files", .path.display())]
    UnknownFormat { path: PathBuf, ext: String },
    #[error("{}: not a valid {format} file: {detail}", .path.display())]
    Parse { path: PathBuf, format: &'static str, detail: String },
    #[error("{}: {problem}", .path.display())]
    Invalid { path: PathBuf, problem: MeshProblem },
    /// A well-formed file that holds what dina does not read (a glTF line primitive, a
    /// compression extension, a buffer at a URL); `detail` says what and what to do.
    #[error("{}: {detail}", .path.display())]
    Unusable { path: PathBuf, detail: String },
}

/// The folder a missing file was looked for in, absolute, so that a path resolved against a
/// demo's folder is told apart from one taken from the current directory.
fn looked_in(path: &Path) -> String {
    let folder = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let absolute = if folder.is_absolute() {
        folder.to_path_buf()
    } else {
        std::env::current_dir().map(|d| d.join(folder)).unwrap_or_else(|_| folder.to_path_buf())
    };
    // `a/./b` and a trailing `/.` say nothing: drop the `.` components.
    let clean: PathBuf = absolute.components().filter(|c| !matches!(c, std::path::Component::CurDir)).collect();
    clean.display().to_string()
}

/// The compressed formats a mesh file is sometimes given in, by their first bytes.
const COMPRESSED: [(&[u8], &str); 5] = [
    (&[0x1f, 0x8b], "gzip"),
    (b"PK\x03\x04", "zip"),
    (&[0xfd, b'7', b'z', b'X', b'Z', 0x00], "xz"),
    (&[0x28, 0xb5, 0x2f, 0xfd], "zstd"),
    (b"BZh", "bzip2"),
];

/// The compression format whose magic bytes `head` starts with.
fn compression(head: &[u8]) -> Option<&'static str> {
    COMPRESSED.iter().find(|(magic, _)| head.starts_with(magic)).map(|&(_, name)| name)
}

/// A mesh as loaded, with what was odd about it.
#[derive(Clone, Debug)]
pub struct LoadedMesh {
    pub path: PathBuf,
    pub mesh: Mesh,
    pub warnings: Vec<MeshWarning>,
}

/// Default vertex-merge tolerance, metres: far below any scan resolution, far above f32 noise
/// in coordinates that were written twice.
pub const DEFAULT_WELD_TOLERANCE: f64 = 1e-6;

/// Reads and checks a mesh file as written: no welding, no cleaning, vertex order kept (for
/// files whose vertex indices other data refers to, like a skinned hand's weights).
pub fn load_raw(path: &Path) -> Result<Mesh, MeshError> {
    read_checked(path, read_obj_in_order, MeshReader::Fast).map(|(mesh, _)| mesh)
}

/// The other files a mesh file is read from (a `.gltf`'s buffer files, named by relative URIs),
/// for what hashes or stores a mesh file by its bytes; none for the other formats.
pub fn companion_files(path: &Path) -> Vec<PathBuf> {
    match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
        Some("gltf" | "glb") => gltf_mesh::buffer_files(path),
        _ => Vec::new(),
    }
}

/// Reads a mesh file (OBJ through `read_obj`, PLY through `ply`'s reader) and checks its indices
/// and coordinates; with what the reader dropped.
fn read_checked(
    path: &Path,
    read_obj: fn(&Path) -> Result<RawMesh, MeshError>,
    ply: MeshReader,
) -> Result<(Mesh, Vec<MeshWarning>), MeshError> {
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => MeshError::NotFound { path: path.into() },
        _ => MeshError::Unreadable { path: path.into(), source: e },
    })?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "it is a directory, not a file"
        } else {
            "it is not a regular file (a device, a FIFO or a socket); give a mesh file"
        };
        return Err(MeshError::Unreadable { path: path.into(), source: std::io::Error::other(what) });
    }
    if meta.len() == 0 {
        return Err(MeshError::Empty { path: path.into() });
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let mut head = Vec::with_capacity(8);
    {
        use std::io::Read;
        let file = std::fs::File::open(path).map_err(|source| MeshError::Unreadable { path: path.into(), source })?;
        file.take(8).read_to_end(&mut head).map_err(|source| MeshError::Unreadable { path: path.into(), source })?;
    }
    // A binary STL's 80-byte header is free text: one of the right length is an STL whatever it
    // starts with.
    let binary_stl = ext == "stl" && meta.len() >= 84 && (meta.len() - 84) % 50 == 0;
    if let Some(format) = compression(&head).filter(|_| !binary_stl) {
        return Err(MeshError::Compressed { path: path.into(), format });
    }
    let RawMesh { vertices, faces, warnings } = match ext.as_str() {
        "obj" => read_obj(path)?,
        "ply" => read_ply(path, ply)?,
        "stl" => read_stl(path)?,
        "gltf" | "glb" => gltf_mesh::read_gltf(path)?,
        _ => return Err(MeshError::UnknownFormat { path: path.into(), ext }),
    };
    let invalid = |problem| MeshError::Invalid { path: path.into(), problem };
    validate::check_indices(&faces, vertices.len()).map_err(invalid)?;
    let raw = Mesh::new(vertices, faces.iter().map(|f| f.map(|i| i as u32)).collect());
    validate::check(&raw).map_err(invalid)?;
    Ok((raw, warnings))
}

/// An OBJ file's statements, each with the number of the line it starts on: a line ending in
/// `\` goes on on the next (the OBJ specification's continuation lines).
struct Statements<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
}

impl<'a> Iterator for Statements<'a> {
    type Item = (usize, std::borrow::Cow<'a, str>);
    fn next(&mut self) -> Option<Self::Item> {
        let (n, line) = self.lines.next()?;
        let Some(first) = line.trim_end().strip_suffix('\\') else { return Some((n + 1, line.into())) };
        let mut joined = first.to_string();
        for (_, next) in self.lines.by_ref() {
            joined.push(' ');
            match next.trim_end().strip_suffix('\\') {
                Some(body) => joined.push_str(body),
                None => {
                    joined.push_str(next);
                    break;
                }
            }
        }
        Some((n + 1, joined.into()))
    }
}

fn statements(text: &str) -> Statements<'_> {
    Statements { lines: text.lines().enumerate() }
}

/// OBJ positions and faces exactly as the file numbers them (tobj renumbers vertices in the
/// order faces first use them, which breaks data indexed by the file's vertex numbers).
/// Reads `v` and `f` lines (`f a/b/c ...`, negative indices, polygons fanned); ignores the rest.
fn read_obj_in_order(path: &Path) -> Result<RawMesh, MeshError> {
    let text = crate::text::read_text(path).map_err(|source| MeshError::Unreadable { path: path.into(), source })?;
    parse_obj_in_order(path, &text)
}

/// [`read_obj_in_order`] of the file's text (`path` names it in errors). Also checks that `vt`
/// and `vn` records hold numbers, so that it finds the line of any error tobj reports.
fn parse_obj_in_order(path: &Path, text: &str) -> Result<RawMesh, MeshError> {
    let (mut vertices, mut faces, mut short) = (Vec::new(), Vec::new(), ShortFaces::default());
    let total = statements(text).filter(|(_, s)| s.split_whitespace().next() == Some("v")).count();
    for (line, statement) in statements(text) {
        let bad = |what: &str| parse_error(path, "OBJ", format!("line {line}: {what}"));
        let mut words = statement.split_whitespace();
        match words.next() {
            Some("v") => {
                let c: Vec<f64> = words
                    .take(3)
                    .map(|w| w.parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| bad("a vertex coordinate is not a number"))?;
                if c.len() != 3 {
                    return Err(bad("a vertex needs x, y and z"));
                }
                vertices.push(Point3::new(c[0], c[1], c[2]));
            }
            Some(kind @ ("vt" | "vn")) if words.any(|w| w.parse::<f64>().is_err()) => {
                return Err(bad(&format!("a '{kind}' value is not a number")));
            }
            Some("vt" | "vn") => {}
            Some("f") => {
                let idx: Vec<u64> = words
                    .map(|w| {
                        let mut parts = w.split('/');
                        let i: i64 = parts.next().unwrap_or("").parse().map_err(|e: std::num::ParseIntError| {
                            use std::num::IntErrorKind::{NegOverflow, PosOverflow};
                            match e.kind() {
                                PosOverflow | NegOverflow => bad(&format!("the face index {w} is too large")),
                                _ => bad("a face index is not a number"),
                            }
                        })?;
                        if parts.any(|p| !p.is_empty() && p.parse::<i64>().is_err()) {
                            return Err(bad(&format!("'{w}': a face's texture or normal index is not a number")));
                        }
                        let resolved = if i < 0 { vertices.len() as i64 + i } else { i - 1 };
                        let resolved =
                            u64::try_from(resolved).map_err(|_| bad("a face index is 0 or before the first vertex"))?;
                        if resolved < total as u64 {
                            Ok(resolved)
                        } else {
                            Err(bad(&format!("the face index {i} is beyond the file's {total} vertices")))
                        }
                    })
                    .collect::<Result<_, _>>()?;
                if idx.len() < 3 {
                    short.add(line);
                }
                for j in 1..idx.len().saturating_sub(1) {
                    faces.push([idx[0], idx[j], idx[j + 1]]);
                }
            }
            _ => {}
        }
    }
    short.checked(path, vertices.len(), 0, faces.is_empty())?;
    Ok(RawMesh { vertices, faces, warnings: short.warning().into_iter().collect() })
}

/// The first `v` record of an OBJ text with a NaN or infinite coordinate, as an error.
fn non_finite_vertex(path: &Path, text: &str) -> Option<MeshError> {
    let mut vertex = 0;
    for (line, statement) in statements(text) {
        let mut words = statement.split_whitespace();
        if words.next() != Some("v") {
            continue;
        }
        vertex += 1;
        if words.take(3).any(|w| w.parse::<f64>().is_ok_and(|x| !x.is_finite())) {
            return Some(parse_error(
                path,
                "OBJ",
                format!("line {line}: vertex {vertex} has a NaN or infinite coordinate; fix or remove it"),
            ));
        }
    }
    None
}

/// The OBJ `f` records with fewer than 3 vertices (no surface), which are dropped.
#[derive(Default)]
struct ShortFaces {
    count: usize,
    first_line: usize,
}

impl ShortFaces {
    fn add(&mut self, line: usize) {
        if self.count == 0 {
            self.first_line = line;
        }
        self.count += 1;
    }

    fn warning(&self) -> Option<MeshWarning> {
        (self.count > 0).then_some(MeshWarning::ShortFaces { count: self.count, first_line: self.first_line })
    }

    /// A file without a face is refused for what it holds instead: vertices, polylines, short faces.
    fn checked(&self, path: &Path, vertices: usize, lines: usize, no_faces: bool) -> Result<(), MeshError> {
        if !no_faces {
            return Ok(());
        }
        let problem = match self.count {
            0 => MeshProblem::NoFaces { vertices, lines },
            _ => MeshProblem::OnlyShortFaces { vertices, count: self.count, first_line: self.first_line },
        };
        Err(MeshError::Invalid { path: path.into(), problem })
    }
}

/// Loads, checks and cleans a mesh file: vertices closer than `weld_tolerance` merged, collapsed
/// and zero-area faces dropped (with a warning).
pub fn load_mesh(path: &Path, weld_tolerance: f64) -> Result<LoadedMesh, MeshError> {
    load_mesh_with(path, weld_tolerance, MeshReader::Fast)
}

/// The OBJ and PLY readers of [`load_mesh_with`]. Both give the same mesh and the same errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshReader {
    /// dina's own readers of the OBJ records and the PLY files scans and exporters write,
    /// handing any other file to tobj or ply-rs ([`load_mesh`] uses them).
    Fast,
    /// tobj and ply-rs for every file: the general readers, for comparing in tests and
    /// benchmarks.
    General,
}

/// [`load_mesh`] with the readers `reader`.
pub fn load_mesh_with(path: &Path, weld_tolerance: f64, reader: MeshReader) -> Result<LoadedMesh, MeshError> {
    let read_obj = match reader {
        MeshReader::Fast => read_obj_fast,
        MeshReader::General => read_obj,
    };
    let (raw, mut read) = read_checked(path, read_obj, reader)?;
    let mut loaded = cleaned(path, raw, weld_tolerance)?;
    read.append(&mut loaded.warnings);
    loaded.warnings = read;
    Ok(loaded)
}

/// Checks and cleans a mesh given in memory exactly as [`load_mesh`] does a file's (`name`
/// stands for the file in messages): indices in range, coordinates finite, then welded and
/// cleaned. Indices are checked on `u32` triangles by the caller's conversion.
pub fn load_given(name: &Path, raw: Mesh, weld_tolerance: f64) -> Result<LoadedMesh, MeshError> {
    let invalid = |problem| MeshError::Invalid { path: name.into(), problem };
    let faces: Vec<[u64; 3]> = raw.triangles.iter().map(|t| t.map(u64::from)).collect();
    validate::check_indices(&faces, raw.vertices.len()).map_err(invalid)?;
    validate::check(&raw).map_err(invalid)?;
    cleaned(name, raw, weld_tolerance)
}

/// Welds and cleans a checked mesh (warnings for what was dropped).
fn cleaned(path: &Path, raw: Mesh, weld_tolerance: f64) -> Result<LoadedMesh, MeshError> {
    let invalid = |problem| MeshError::Invalid { path: path.into(), problem };
    let faces = raw.triangles.len();
    let (welded, collapsed) = raw.welded(weld_tolerance);
    if welded.triangles.is_empty() {
        // Faces with an area that the weld collapsed: the tolerance, not the file, is the cause.
        let extent = raw.bounds().map_or(0.0, |(lo, hi)| (hi - lo).max());
        if (0..faces).any(|t| raw.triangle_area(t) > 0.0) {
            return Err(invalid(MeshProblem::WeldedAway { faces, extent, tolerance: weld_tolerance }));
        }
        return Err(invalid(MeshProblem::AllDegenerate { faces }));
    }
    let (mesh, mut warnings) = validate::clean_and_warn(welded);
    if collapsed > 0 {
        match warnings.iter_mut().find(|w| matches!(w, MeshWarning::DegenerateFaces(_))) {
            Some(MeshWarning::DegenerateFaces(n)) => *n += collapsed,
            _ => warnings.insert(0, MeshWarning::DegenerateFaces(collapsed)),
        }
    }
    if mesh.triangles.is_empty() {
        return Err(invalid(MeshProblem::AllDegenerate { faces }));
    }
    Ok(LoadedMesh { path: path.into(), mesh, warnings })
}

/// A file's mesh as read: positions, triangles (indices not yet checked) and what the reader
/// dropped.
struct RawMesh {
    vertices: Vec<Point3<f64>>,
    faces: Vec<[u64; 3]>,
    warnings: Vec<MeshWarning>,
}

impl From<(Vec<Point3<f64>>, Vec<[u64; 3]>)> for RawMesh {
    fn from((vertices, faces): (Vec<Point3<f64>>, Vec<[u64; 3]>)) -> Self {
        RawMesh { vertices, faces, warnings: Vec::new() }
    }
}

fn parse_error(path: &Path, format: &'static str, detail: impl std::fmt::Display) -> MeshError {
    MeshError::Parse { path: path.into(), format, detail: detail.to_string() }
}

/// An OBJ file through dina's own reader, or through tobj ([`read_obj_text`]) when the file holds
/// records that reader leaves to it.
fn read_obj_fast(path: &Path) -> Result<RawMesh, MeshError> {
    let text = crate::text::read_text(path).map_err(|source| MeshError::Unreadable { path: path.into(), source })?;
    match obj::parse(&text) {
        Some(read) => Ok(read.into()),
        None => read_obj_text(path, &text),
    }
}

/// An OBJ file through tobj.
fn read_obj(path: &Path) -> Result<RawMesh, MeshError> {
    let text = crate::text::read_text(path).map_err(|source| MeshError::Unreadable { path: path.into(), source })?;
    read_obj_text(path, &text)
}

/// An OBJ file's text (`path` names it in errors) through tobj.
fn read_obj_text(path: &Path, text: &str) -> Result<RawMesh, MeshError> {
    let options = tobj::LoadOptions { triangulate: true, single_index: false, ignore_points: true, ignore_lines: true };
    // What tobj reads: continuation lines joined, without polylines (`l`: not faces, whatever
    // their length; tobj fans long ones into triangles) or faces of fewer than 3 vertices.
    let (mut kept, mut lines, mut short, mut vertex_records) =
        (String::with_capacity(text.len()), 0, ShortFaces::default(), 0);
    for (line, statement) in statements(text) {
        let mut words = statement.split_whitespace();
        match words.next() {
            Some("l") => {
                lines += 1;
                continue;
            }
            Some("f") if words.count() < 3 => {
                short.add(line);
                continue;
            }
            Some("v") => vertex_records += 1,
            _ => {}
        }
        kept.push_str(&statement);
        kept.push('\n');
    }
    let (models, _materials) =
        tobj::load_obj_buf(&mut kept.as_bytes(), &options, |_| Err(tobj::LoadError::OpenFileFailed)).map_err(|e| {
            // tobj does not say where: the same text read line by line does.
            match parse_obj_in_order(path, text) {
                Err(located @ MeshError::Parse { .. }) => located,
                _ => parse_error(path, "OBJ", e),
            }
        })?;
    let no_faces = models.iter().all(|m| m.mesh.indices.is_empty());
    // tobj numbers vertices its own way: a NaN is told by its line in the file.
    let finite = |c: &[f64]| c.iter().all(|x| x.is_finite());
    if models.iter().any(|m| !finite(&m.mesh.positions)) {
        if let Some(e) = non_finite_vertex(path, text) {
            return Err(e);
        }
    }
    short.checked(path, vertex_records, lines, no_faces)?;
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for model in models {
        let offset = vertices.len() as u64;
        vertices.extend(model.mesh.positions.chunks_exact(3).map(|c| Point3::new(c[0], c[1], c[2])));
        faces.extend(
            model
                .mesh
                .indices
                .chunks_exact(3)
                .map(|c| [c[0] as u64 + offset, c[1] as u64 + offset, c[2] as u64 + offset]),
        );
    }
    Ok(RawMesh { vertices, faces, warnings: short.warning().into_iter().collect() })
}

fn read_ply(path: &Path, reader: MeshReader) -> Result<RawMesh, MeshError> {
    let bytes = std::fs::read(path).map_err(|source| MeshError::Unreadable { path: path.into(), source })?;
    let bytes = crate::text::strip_bom_bytes(&bytes);
    match ply::parse(bytes).filter(|_| reader == MeshReader::Fast) {
        Some(read) => Ok(read.into()),
        None => read_ply_rs(path, bytes),
    }
}

/// A PLY file's bytes read by ply-rs: every file it reads, and its errors.
fn read_ply_rs(path: &Path, bytes: &[u8]) -> Result<RawMesh, MeshError> {
    use ply_rs_bw::{parser::Parser, ply::DefaultElement, ply::Property};
    let mut reader = std::io::Cursor::new(bytes);
    let ply = Parser::<DefaultElement>::new().read_ply(&mut reader).map_err(|e| parse_error(path, "PLY", e))?;
    let scalar = |p: &Property| -> Option<f64> {
        Some(match *p {
            Property::Float(v) => v as f64,
            Property::Double(v) => v,
            Property::Char(v) => v as f64,
            Property::UChar(v) => v as f64,
            Property::Short(v) => v as f64,
            Property::UShort(v) => v as f64,
            Property::Int(v) => v as f64,
            Property::UInt(v) => v as f64,
            _ => return None,
        })
    };
    let list = |p: &Property| -> Option<Vec<i64>> {
        Some(match p {
            Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
            _ => return None,
        })
    };
    let mut vertices = Vec::new();
    for (k, v) in ply.payload.get("vertex").map(|v| v.as_slice()).unwrap_or(&[]).iter().enumerate() {
        let coord = |name: &str| {
            v.get(name)
                .and_then(scalar)
                .ok_or_else(|| parse_error(path, "PLY", format!("vertex {} has no numeric '{name}' property", k + 1)))
        };
        vertices.push(Point3::new(coord("x")?, coord("y")?, coord("z")?));
    }
    let mut faces = Vec::new();
    for (k, f) in ply.payload.get("face").map(|v| v.as_slice()).unwrap_or(&[]).iter().enumerate() {
        let idx = f
            .get("vertex_indices")
            .or_else(|| f.get("vertex_index"))
            .and_then(list)
            .ok_or_else(|| parse_error(path, "PLY", format!("face {} has no 'vertex_indices' list", k + 1)))?;
        if let Some(&neg) = idx.iter().find(|&&i| i < 0) {
            return Err(parse_error(path, "PLY", format!("face {} has a negative vertex index {neg}", k + 1)));
        }
        // Polygons are fanned into triangles (PLY allows any vertex count per face).
        for j in 1..idx.len().saturating_sub(1) {
            faces.push([idx[0] as u64, idx[j] as u64, idx[j + 1] as u64]);
        }
    }
    Ok((vertices, faces).into())
}

fn read_stl(path: &Path) -> Result<RawMesh, MeshError> {
    let bytes = std::fs::read(path).map_err(|source| MeshError::Unreadable { path: path.into(), source })?;
    // An ASCII STL may start with a byte-order mark; a binary one of the right length keeps its
    // header as it is.
    let bytes = match crate::text::strip_bom_bytes(&bytes) {
        stripped if stripped.starts_with(b"solid") => stripped.to_vec(),
        _ => bytes,
    };
    // A binary STL is an 80-byte header, a triangle count and 50 bytes per triangle: a file of
    // another length was cut short or damaged (an ASCII STL starts with "solid").
    if !bytes.starts_with(b"solid") {
        if bytes.len() < 84 {
            return Err(parse_error(
                path,
                "STL",
                format!("only {} bytes, shorter than a binary STL's 84-byte header", bytes.len()),
            ));
        }
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        let expected = 84 + 50 * n;
        if bytes.len() as u64 != expected {
            return Err(parse_error(
                path,
                "STL",
                format!(
                    "the binary STL header says {n} triangles ({expected} bytes) but the file has {} bytes: it was cut short or is damaged",
                    bytes.len()
                ),
            ));
        }
    }
    let stl = stl_io::read_stl(&mut std::io::Cursor::new(bytes)).map_err(|e| parse_error(path, "STL", e))?;
    let vertices = stl.vertices.iter().map(|v| Point3::new(v[0] as f64, v[1] as f64, v[2] as f64)).collect();
    let faces = stl.faces.iter().map(|f| f.vertices.map(|i| i as u64)).collect();
    Ok((vertices, faces).into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `mesh` as a binary PLY with more properties than it needs: a normal's x and a colour per
    /// vertex, a flag per face.
    fn binary_ply(mesh: &Mesh, little: bool) -> Vec<u8> {
        let order = if little { "binary_little_endian" } else { "binary_big_endian" };
        let mut b = format!(
            "ply\nformat {order} 1.0\ncomment test\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty uchar red\nelement face {}\nproperty uchar flags\nproperty list uchar int vertex_indices\nend_header\n",
            mesh.vertices.len(),
            mesh.triangles.len()
        )
        .into_bytes();
        let f32s = |x: f64| if little { (x as f32).to_le_bytes() } else { (x as f32).to_be_bytes() };
        for p in &mesh.vertices {
            for x in [p.x, p.y, p.z, 0.5] {
                b.extend(f32s(x));
            }
            b.push(200);
        }
        let i32s = |x: u32| if little { (x as i32).to_le_bytes() } else { (x as i32).to_be_bytes() };
        for t in &mesh.triangles {
            b.extend([1, 3]);
            for &v in t {
                b.extend(i32s(v));
            }
        }
        b
    }

    #[test]
    fn dinas_ply_reader_gives_what_ply_rs_gives_and_gives_up_where_it_fails() {
        let path = Path::new("test.ply");
        let mut files: Vec<Vec<u8>> = Vec::new();
        for name in crate::builtin::NAMES {
            let mesh = crate::builtin::by_name(name).unwrap();
            files.push(crate::mesh::write::ply_text(&mesh, name).into_bytes());
            files.push(binary_ply(&mesh, true));
            files.push(binary_ply(&mesh, false));
        }
        let mut cases = 0;
        for file in &files {
            let fast = ply::parse(file).expect("a file of the common kind");
            let general = read_ply_rs(path, file).expect("ply-rs reads it");
            assert_eq!((fast.0, fast.1), (general.vertices, general.faces));
            // Damaged copies: cut short, a byte changed in the header or the body.
            let n = file.len();
            for k in [n / 3, n / 2, n - 1, n - 7] {
                let mut cut = file[..k].to_vec();
                let mut changed = file.clone();
                changed[k] = if changed[k] == b'1' { b'x' } else { b'1' };
                for damaged in [std::mem::take(&mut cut), changed] {
                    cases += 1;
                    if let Some((v, f)) = ply::parse(&damaged) {
                        let general = read_ply_rs(path, &damaged).expect("ply-rs reads what dina's reader reads");
                        assert_eq!((v, f), (general.vertices, general.faces));
                    }
                }
            }
        }
        assert!(cases > 20);
    }
}
