//! glTF 2.0 meshes (`.gltf` JSON with its buffers, `.glb` binary): every triangle primitive that
//! the default scene places, in its world coordinates (the node transforms composed from the
//! root to the mesh), in metres as glTF specifies, merged into one mesh.
//!
//! The `gltf` crate's JSON model is read as data: every index is looked up with a check, and
//! accessors are read here with checked bounds, so that a damaged or hostile file is an error
//! that says where, never a panic. Materials, textures, images, animations, skins and cameras
//! are not read (a skinned or morphed mesh gives its stored rest positions).

use super::{MeshError, RawMesh};
use crate::geometry::{Matrix4, Point3, Vector3};
use gltf::json;
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::Path;

/// The parts of a glTF file that do not shape the geometry: left out before the JSON is read,
/// so that a quirk in a material or an animation cannot refuse a usable mesh.
const NOT_GEOMETRY: [&str; 7] = ["materials", "textures", "images", "samplers", "animations", "skins", "cameras"];

/// Required extensions that change how geometry is stored or placed, which dina does not read.
const GEOMETRY_EXTENSIONS: [(&str, &str); 5] = [
    ("KHR_draco_mesh_compression", "compresses the geometry (Draco)"),
    ("EXT_meshopt_compression", "compresses the buffers (meshopt)"),
    ("KHR_meshopt_compression", "compresses the buffers (meshopt)"),
    ("KHR_mesh_quantization", "stores positions as integers"),
    ("EXT_mesh_gpu_instancing", "places meshes by GPU instancing"),
];

/// Prefixes of extensions about appearance only (materials, textures, lights, metadata): a file
/// that requires one is read for its geometry as if it did not.
const APPEARANCE_EXTENSIONS: [&str; 7] = [
    "KHR_materials_",
    "KHR_texture_",
    "EXT_texture_",
    "MSFT_texture_",
    "KHR_lights_",
    "KHR_xmp",
    "KHR_animation_pointer",
];

/// The most vertices, and triangles, the scene may place: far beyond any scanned object (YCB's
/// have 16 000 triangles, HOT3D's some 100 000), and about 3 GB once read and cleaned. Nodes may
/// place one mesh many times, so a small file could otherwise ask for any amount of memory.
const MAX_PLACED: usize = 1 << 25;

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// Reads a `.gltf` or `.glb` file (told apart by its first bytes).
pub(super) fn read_gltf(path: &Path) -> Result<RawMesh, MeshError> {
    let bytes = std::fs::read(path).map_err(|source| MeshError::Unreadable { path: path.into(), source })?;
    read_gltf_bytes(path, &bytes)
}

/// [`read_gltf`] of a file's bytes: `path` names it in messages, and its folder is where
/// buffers given by a relative URI are read from.
pub(super) fn read_gltf_bytes(path: &Path, bytes: &[u8]) -> Result<RawMesh, MeshError> {
    read_gltf_placing(path, bytes, MAX_PLACED)
}

/// [`read_gltf_bytes`] with at most `max_placed` vertices and triangles placed.
fn read_gltf_placing(path: &Path, bytes: &[u8], max_placed: usize) -> Result<RawMesh, MeshError> {
    let (text, bin) = if bytes.starts_with(GLB_MAGIC) {
        split_glb(path, bytes)?
    } else {
        let text = crate::text::strip_bom_bytes(bytes);
        let first = text.iter().find(|b| !b.is_ascii_whitespace());
        if first != Some(&b'{') {
            let head: Vec<String> = bytes.iter().take(4).map(|b| format!("{b:02x}")).collect();
            return Err(parse_error(
                path,
                format!(
                    "it is neither a binary glTF (a .glb starts with the bytes 'glTF') nor glTF JSON (which starts with '{{'); it starts with the bytes {}",
                    head.join(" ")
                ),
            ));
        }
        (text, None)
    };
    let root = document(path, text)?;
    required_extensions(path, &root)?;
    let placed = scene_meshes(path, &root)?;
    if placed.is_empty() {
        let meshes = root.meshes.len();
        return Err(unusable(
            path,
            format!(
                "its scene places no mesh (the file has {meshes} meshes and {} nodes): dina needs a triangulated surface; export the object's mesh within the scene",
                root.nodes.len()
            ),
        ));
    }
    let mut buffers = Buffers { path, root: &root, bin, loaded: vec![None; root.buffers.len()] };
    // Each mesh is read once, however many nodes place it, and the placed total is known
    // before any of it is made.
    let mut meshes: BTreeMap<usize, Vec<Part>> = BTreeMap::new();
    for &(m, _) in &placed {
        if let std::collections::btree_map::Entry::Vacant(e) = meshes.entry(m) {
            e.insert(read_mesh(path, &root, &mut buffers, m)?);
        }
    }
    within_placed(path, &placed, &meshes, max_placed)?;
    let mut raw = RawMesh { vertices: Vec::new(), faces: Vec::new(), warnings: Vec::new() };
    for (m, world) in &placed {
        place(path, &meshes[m], world, &mut raw)?;
    }
    Ok(raw)
}

/// Checks that the scene's placements of `meshes` add up to at most `max` vertices and
/// triangles, so that the memory the placed mesh takes is bounded whatever the nodes ask.
fn within_placed(
    path: &Path,
    placed: &[(usize, Matrix4<f64>)],
    meshes: &BTreeMap<usize, Vec<Part>>,
    max: usize,
) -> Result<(), MeshError> {
    let sum = |count: fn(&Part) -> usize| {
        placed.iter().flat_map(|(m, _)| &meshes[m]).map(count).fold(0usize, usize::saturating_add)
    };
    let (vertices, triangles) = (sum(|p| p.positions.len()), sum(|p| p.triangles.len()));
    if vertices <= max && triangles <= max {
        return Ok(());
    }
    Err(unusable(
        path,
        format!(
            "its scene places {vertices} vertices and {triangles} triangles ({} placements of its {} meshes), more than dina reads (at most {max} of each); export the object alone, each mesh placed once",
            placed.len(),
            meshes.len()
        ),
    ))
}

fn parse_error(path: &Path, detail: impl std::fmt::Display) -> MeshError {
    super::parse_error(path, "glTF", detail)
}

fn unusable(path: &Path, detail: impl std::fmt::Display) -> MeshError {
    MeshError::Unusable { path: path.into(), detail: detail.to_string() }
}

fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(bytes.get(at..at.checked_add(4)?)?.try_into().ok()?))
}

/// A GLB file's JSON chunk and binary chunk (if any), with its lengths checked.
fn split_glb<'a>(path: &Path, bytes: &'a [u8]) -> Result<(&'a [u8], Option<&'a [u8]>), MeshError> {
    let cut = |what: String| parse_error(path, format!("{what}: the file was cut short or is damaged"));
    let (Some(version), Some(length)) = (le_u32(bytes, 4), le_u32(bytes, 8)) else {
        return Err(cut(format!("only {} bytes, shorter than a GLB's 12-byte header", bytes.len())));
    };
    if version != 2 {
        return Err(parse_error(
            path,
            format!("a binary glTF of version {version}: dina reads glTF 2.0; convert the file to glTF 2.0"),
        ));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(cut(format!("the GLB header says {length} bytes but the file has {}", bytes.len())));
    }
    if length < 20 {
        return Err(cut(format!("the GLB header says {length} bytes, too few for a header and a JSON chunk")));
    }
    let body = &bytes[..length];
    let mut at = 12;
    let (mut json, mut bin) = (None, None);
    let mut chunk = 0;
    while at < body.len() {
        let (Some(len), Some(kind)) = (le_u32(body, at), le_u32(body, at + 4)) else {
            return Err(cut(format!("chunk {chunk} (at byte {at}) has no complete 8-byte header")));
        };
        let start = at + 8;
        let end = start.checked_add(len as usize).filter(|&e| e <= body.len());
        let Some(end) = end else {
            return Err(cut(format!(
                "chunk {chunk} (at byte {at}) says {len} bytes but only {} follow it",
                body.len() - start
            )));
        };
        match (chunk, kind) {
            (0, CHUNK_JSON) => json = Some(&body[start..end]),
            (0, _) => {
                return Err(parse_error(
                    path,
                    format!("its first chunk is not JSON (type {kind:#010x}); the file is damaged"),
                ))
            }
            (1, CHUNK_BIN) => bin = Some(&body[start..end]),
            // Chunks of other types are to be ignored (the GLB specification).
            _ => {}
        }
        chunk += 1;
        // Chunks are padded to 4 bytes; a length that is not is read as it is.
        at = end;
    }
    let json = json.ok_or_else(|| cut("it has no JSON chunk".to_string()))?;
    Ok((json, bin))
}

/// The glTF JSON, without what does not shape the geometry, as the `gltf` crate's model.
fn document(path: &Path, text: &[u8]) -> Result<json::Root, MeshError> {
    let mut value: serde_json::Value =
        serde_json::from_slice(text).map_err(|e| parse_error(path, format!("its JSON does not parse ({e})")))?;
    let Some(object) = value.as_object_mut() else {
        return Err(parse_error(path, "its JSON is not an object"));
    };
    let version = object.get("asset").and_then(|a| a.get("version")).and_then(|v| v.as_str());
    match version {
        None => return Err(parse_error(path, "it has no 'asset.version' (every glTF file says its version)")),
        Some(v) if v.split('.').next() != Some("2") => {
            return Err(parse_error(
                path,
                format!("it is glTF version {v}: dina reads glTF 2.0; convert the file to glTF 2.0"),
            ));
        }
        Some(_) => {}
    }
    for key in NOT_GEOMETRY {
        object.remove(key);
    }
    serde_json::from_value(value).map_err(|e| parse_error(path, format!("its JSON is not glTF 2.0 ({e})")))
}

/// Refuses a file that requires an extension changing its geometry, or one dina does not know.
fn required_extensions(path: &Path, root: &json::Root) -> Result<(), MeshError> {
    for name in &root.extensions_required {
        if APPEARANCE_EXTENSIONS.iter().any(|p| name.starts_with(p)) {
            continue;
        }
        let detail = match GEOMETRY_EXTENSIONS.iter().find(|(n, _)| n == name) {
            Some((_, what)) => format!(
                "it requires the glTF extension {name}, which {what}; dina reads plain float geometry: export the file without it (no mesh compression or quantization)"
            ),
            None => format!(
                "it requires the glTF extension {name}, which dina does not know (it reads core glTF 2.0 geometry and ignores material, texture and light extensions); export the file without it"
            ),
        };
        return Err(unusable(path, detail));
    }
    Ok(())
}

/// How a mesh or node is named in messages: its index, and its name if it has one.
fn named(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) if !n.is_empty() => format!("{kind} {index} ('{n}')"),
        _ => format!("{kind} {index}"),
    }
}

/// The meshes that the scene places, each with its world transform: the default scene, else
/// scene 0, else (no scenes) every node that is no node's child.
fn scene_meshes(path: &Path, root: &json::Root) -> Result<Vec<(usize, Matrix4<f64>)>, MeshError> {
    let nodes = root.nodes.len();
    let (roots, whose): (Vec<usize>, String) =
        match root.scene.map(|s| s.value()).or((!root.scenes.is_empty()).then_some(0)) {
            Some(s) => {
                let scene = root.scenes.get(s).ok_or_else(|| {
                    parse_error(
                        path,
                        format!("its default scene is scene {s} but the file has {} scenes", root.scenes.len()),
                    )
                })?;
                (scene.nodes.iter().map(|n| n.value()).collect(), format!("scene {s}"))
            }
            None => {
                let mut child = vec![false; nodes];
                for c in root.nodes.iter().flat_map(|n| n.children.iter().flatten()) {
                    if let Some(flag) = child.get_mut(c.value()) {
                        *flag = true;
                    }
                }
                ((0..nodes).filter(|&n| !child[n]).collect(), "the node list".to_string())
            }
        };
    let mut placed = Vec::new();
    let mut reached = vec![false; nodes];
    // Depth first, children in their order, without recursion (a hostile file can nest deeply).
    let mut stack: Vec<(usize, String, Matrix4<f64>)> =
        roots.into_iter().rev().map(|n| (n, whose.clone(), Matrix4::identity())).collect();
    while let Some((n, from, parent)) = stack.pop() {
        let Some(node) = root.nodes.get(n) else {
            return Err(parse_error(path, format!("{from} refers to node {n} but the file has {nodes} nodes")));
        };
        if std::mem::replace(&mut reached[n], true) {
            return Err(parse_error(
                path,
                format!("node {n} is reached twice in the node hierarchy (from {from}): glTF nodes form trees; the file is damaged"),
            ));
        }
        let this = named("node", n, node.name.as_deref());
        let world = parent * local_transform(path, &this, node)?;
        if let Some(m) = node.mesh {
            let m = m.value();
            if m >= root.meshes.len() {
                return Err(parse_error(
                    path,
                    format!("{this} refers to mesh {m} but the file has {} meshes", root.meshes.len()),
                ));
            }
            placed.push((m, world));
        }
        for c in node.children.iter().flatten().rev() {
            stack.push((c.value(), this.clone(), world));
        }
    }
    Ok(placed)
}

/// A node's transform: its matrix (column-major), or translation * rotation * scale.
fn local_transform(path: &Path, this: &str, node: &json::Node) -> Result<Matrix4<f64>, MeshError> {
    let non_finite = |what: &str| parse_error(path, format!("{this}'s {what} has a NaN or infinite value"));
    if let Some(m) = node.matrix {
        if m.iter().any(|x| !x.is_finite()) {
            return Err(non_finite("matrix"));
        }
        let m = Matrix4::from_column_slice(&m.map(f64::from));
        let last = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)]];
        if last.iter().zip([0.0, 0.0, 0.0, 1.0]).any(|(a, b)| (a - b).abs() > 1e-6) {
            return Err(parse_error(
                path,
                format!(
                    "{this}'s matrix is not an affine transform: its last row is {} {} {} {}, not 0 0 0 1",
                    last[0], last[1], last[2], last[3]
                ),
            ));
        }
        return Ok(m);
    }
    let t = node.translation.unwrap_or([0.0; 3]).map(f64::from);
    let [x, y, z, w] = node.rotation.map_or([0.0, 0.0, 0.0, 1.0], |q| q.0).map(f64::from);
    let s = node.scale.unwrap_or([1.0; 3]).map(f64::from);
    for (what, v) in [("translation", &t[..]), ("rotation", &[x, y, z, w][..]), ("scale", &s[..])] {
        if v.iter().any(|c| !c.is_finite()) {
            return Err(non_finite(what));
        }
    }
    let q = nalgebra::Quaternion::new(w, x, y, z);
    if q.norm() < 1e-6 {
        return Err(parse_error(path, format!("{this}'s rotation ({x}, {y}, {z}, {w}) is not a unit quaternion")));
    }
    // A quaternion a little off unit length (f32 rounding) is normalised.
    let r = nalgebra::UnitQuaternion::from_quaternion(q).to_homogeneous();
    Ok(Matrix4::new_translation(&Vector3::from(t)) * r * Matrix4::new_nonuniform_scaling(&Vector3::from(s)))
}

/// A primitive of a mesh as stored: where it is (for messages), its positions and its
/// triangles (indices into its positions, checked).
struct Part {
    at: String,
    positions: Vec<[f32; 3]>,
    triangles: Vec<[u64; 3]>,
}

/// The triangle primitives of mesh `m`, read and checked.
fn read_mesh(path: &Path, root: &json::Root, buffers: &mut Buffers, m: usize) -> Result<Vec<Part>, MeshError> {
    let mesh = &root.meshes[m];
    let mut parts = Vec::with_capacity(mesh.primitives.len());
    for (p, primitive) in mesh.primitives.iter().enumerate() {
        let at = format!("{} primitive {p}", named("mesh", m, mesh.name.as_deref()));
        let mode = match primitive.mode {
            Checked::Valid(mode) => mode,
            Checked::Invalid => {
                return Err(parse_error(path, format!("{at} has an unknown mode (glTF modes are 0 to 6)")))
            }
        };
        if let Some(kind) = match mode {
            Mode::Points => Some("points (mode 0, POINTS)"),
            Mode::Lines => Some("lines (mode 1, LINES)"),
            Mode::LineLoop => Some("a line loop (mode 2, LINE_LOOP)"),
            Mode::LineStrip => Some("a line strip (mode 3, LINE_STRIP)"),
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => None,
        } {
            return Err(unusable(
                path,
                format!(
                    "{at} is {kind}, not triangles: dina needs a triangulated surface; export the mesh as triangles (or leave this primitive out of the scene)"
                ),
            ));
        }
        let Some(&positions) = primitive.attributes.get(&Checked::Valid(Semantic::Positions)) else {
            return Err(parse_error(path, format!("{at} has no POSITION attribute, so no vertices")));
        };
        let positions = buffers.positions(positions.value(), &at)?;
        let count = positions.len() as u64;
        let indices: Vec<u64> = match primitive.indices {
            Some(i) => buffers.indices(i.value(), &at)?,
            None => (0..count).collect(),
        };
        if let Some((k, &i)) = indices.iter().enumerate().find(|(_, &i)| i >= count) {
            return Err(parse_error(
                path,
                format!("{at}: index {k} (0-based) refers to vertex {i} but the primitive has {count} vertices; the file is damaged"),
            ));
        }
        let triangles = triangles(&indices, mode).map_err(|e| parse_error(path, format!("{at}: {e}")))?;
        parts.push(Part { at, positions, triangles });
    }
    Ok(parts)
}

/// Appends a mesh's `parts` under `world` to `raw` (its vertices after those already there;
/// winding flipped where `world` mirrors).
fn place(path: &Path, parts: &[Part], world: &Matrix4<f64>, raw: &mut RawMesh) -> Result<(), MeshError> {
    let mirrors = crate::geometry::transform::is_mirroring(world);
    for Part { at, positions, triangles } in parts {
        let offset = raw.vertices.len() as u64;
        for (k, q) in positions.iter().enumerate() {
            let p = crate::geometry::transform::apply(world, &Point3::from(q.map(f64::from)));
            if !p.coords.iter().all(|c| c.is_finite()) {
                let why =
                    if q.iter().all(|c| c.is_finite()) { "once placed by its nodes' transforms" } else { "as stored" };
                return Err(parse_error(path, format!("{at}: vertex {k} (0-based) is NaN or infinite {why}")));
            }
            raw.vertices.push(p);
        }
        raw.faces.extend(triangles.iter().map(|&[a, b, c]| {
            let [a, b, c] = [a + offset, b + offset, c + offset];
            if mirrors {
                [a, c, b]
            } else {
                [a, b, c]
            }
        }));
    }
    Ok(())
}

/// A triangle list whose vertex indices do not come in threes.
#[derive(Debug, thiserror::Error)]
#[error("its {indices} vertex indices are not a whole number of triangles (a multiple of 3); the file is damaged")]
struct PartTriangle {
    indices: usize,
}

/// The triangles of a primitive's vertex list in `mode` (lists, strips and fans as the glTF
/// specification orders their corners).
fn triangles(indices: &[u64], mode: Mode) -> Result<Vec<[u64; 3]>, PartTriangle> {
    let n = indices.len();
    Ok(match mode {
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [indices[i], indices[i + 1], indices[i + 2]]
                } else {
                    [indices[i], indices[i + 2], indices[i + 1]]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..n.saturating_sub(1)).map(|i| [indices[i], indices[i + 1], indices[0]]).collect(),
        _ if !n.is_multiple_of(3) => return Err(PartTriangle { indices: n }),
        _ => indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    })
}

/// The file's buffers, each read when first needed.
struct Buffers<'a> {
    path: &'a Path,
    root: &'a json::Root,
    /// A GLB's binary chunk.
    bin: Option<&'a [u8]>,
    loaded: Vec<Option<Cow<'a, [u8]>>>,
}

impl<'a> Buffers<'a> {
    fn error(&self, detail: String) -> MeshError {
        parse_error(self.path, detail)
    }

    /// Buffer `b`'s bytes, `byteLength` of them.
    fn buffer(&mut self, b: usize, whose: &str) -> Result<&[u8], MeshError> {
        let Some(buffer) = self.root.buffers.get(b) else {
            return Err(self
                .error(format!("{whose} refers to buffer {b} but the file has {} buffers", self.root.buffers.len())));
        };
        if self.loaded[b].is_none() {
            let data: Cow<'a, [u8]> = match &buffer.uri {
                None => match self.bin {
                    Some(bin) if b == 0 => Cow::Borrowed(bin),
                    Some(_) => return Err(self.error(format!("buffer {b} has no uri, and only buffer 0 can be a .glb's binary chunk"))),
                    None => {
                        return Err(self.error(format!(
                            "buffer {b} has no uri, so it is a .glb's binary chunk, but the file has none; export the file again"
                        )))
                    }
                },
                Some(uri) => Cow::Owned(self.external(b, uri)?),
            };
            let declared = buffer.byte_length.0;
            if (data.len() as u64) < declared {
                return Err(self.error(format!(
                    "buffer {b} holds {} bytes but its byteLength is {declared}: it was cut short",
                    data.len()
                )));
            }
            self.loaded[b] = Some(match data {
                Cow::Borrowed(d) => Cow::Borrowed(&d[..declared as usize]),
                Cow::Owned(mut d) => {
                    d.truncate(declared as usize);
                    Cow::Owned(d)
                }
            });
        }
        Ok(self.loaded[b].as_deref().unwrap_or_default())
    }

    /// The bytes of a buffer given by a URI: a `data:` URI in base64, or a file beside this one.
    fn external(&self, b: usize, uri: &str) -> Result<Vec<u8>, MeshError> {
        if let Some(data) = uri.strip_prefix("data:") {
            let Some((meta, payload)) = data.split_once(',') else {
                return Err(self.error(format!("buffer {b}'s data: URI has no ',' before its data")));
            };
            if !meta.ends_with(";base64") {
                return Err(self.error(format!(
                    "buffer {b}'s data: URI is not base64 (dina reads ';base64,' data URIs); export the file as .glb"
                )));
            }
            use base64::Engine;
            let engines = [base64::engine::general_purpose::STANDARD, base64::engine::general_purpose::STANDARD_NO_PAD];
            return engines
                .iter()
                .find_map(|e| e.decode(payload.trim()).ok())
                .ok_or_else(|| self.error(format!("buffer {b}'s data: URI is not valid base64")));
        }
        if has_scheme(uri) {
            return Err(unusable(
                self.path,
                format!("buffer {b} is at '{uri}', not in a file beside it: dina reads buffers from relative paths and data: URIs; download the buffer beside the file and name it by its relative path, or export a .glb"),
            ));
        }
        let file = self.path.parent().unwrap_or(Path::new("")).join(percent_decoded(uri));
        std::fs::read(&file).map_err(|e| {
            let looked = if file.is_absolute() {
                file.clone()
            } else {
                std::env::current_dir().map(|d| d.join(&file)).unwrap_or_else(|_| file.clone())
            };
            let what = match e.kind() {
                std::io::ErrorKind::NotFound => "is missing".to_string(),
                _ => format!("cannot be read ({e})"),
            };
            unusable(
                self.path,
                format!(
                    "buffer {b}'s file '{uri}' {what}: looked for {} (a .gltf's buffer files are read from its folder); put it there, or export a .glb, which holds its buffers",
                    looked.display()
                ),
            )
        })
    }

    /// The bytes of accessor `a`'s elements, checked to lie in its buffer view and buffer: the
    /// data from its first element, the stride and the count.
    fn elements(
        &mut self,
        a: usize,
        accessor: &json::Accessor,
        what: &str,
        at: &str,
        element: usize,
    ) -> Result<(&[u8], usize, usize), MeshError> {
        let root = self.root;
        let whose = format!("{at}: its {what} (accessor {a})");
        if accessor.sparse.is_some() {
            return Err(unusable(
                self.path,
                format!(
                    "{whose} are a sparse accessor, which dina does not read; export the mesh without sparse accessors"
                ),
            ));
        }
        let Some(v) = accessor.buffer_view.map(|v| v.value()) else {
            return Err(self.error(format!("{whose} have no bufferView, so no data (compressed by an extension?)")));
        };
        let Some(view) = root.buffer_views.get(v) else {
            return Err(
                self.error(format!("{whose} refer to bufferView {v} but the file has {}", root.buffer_views.len()))
            );
        };
        let count = accessor.count.0;
        let stride = view.byte_stride.map_or(element as u64, |s| s.0 as u64);
        if stride < element as u64 {
            return Err(self.error(format!(
                "{whose}: bufferView {v}'s byteStride {stride} is smaller than one element ({element} bytes); the file is damaged"
            )));
        }
        let view_offset = view.byte_offset.map_or(0, |o| o.0);
        let view_length = view.byte_length.0;
        let offset = accessor.byte_offset.map_or(0, |o| o.0);
        let span = match count {
            0 => Some(offset),
            _ => (count - 1)
                .checked_mul(stride)
                .and_then(|s| s.checked_add(element as u64))
                .and_then(|s| s.checked_add(offset)),
        };
        if span.is_none_or(|s| s > view_length) {
            return Err(self.error(format!(
                "{whose}: {count} elements of {element} bytes (stride {stride}) from byte {offset} run past the end of bufferView {v} ({view_length} bytes); the file is damaged"
            )));
        }
        let b = view.buffer.value();
        let path = self.path;
        let data = self.buffer(b, &format!("bufferView {v}"))?;
        let end = view_offset.checked_add(view_length).filter(|&e| e <= data.len() as u64);
        let Some(end) = end else {
            return Err(parse_error(
                path,
                format!(
                    "bufferView {v} (bytes {view_offset} to {view_offset} + {view_length}) runs past the end of buffer {b} ({} bytes); the file is damaged",
                    data.len()
                ),
            ));
        };
        let bytes = &data[(view_offset + offset) as usize..end as usize];
        Ok((bytes, stride as usize, count as usize))
    }

    /// A primitive's vertex positions (float VEC3).
    fn positions(&mut self, a: usize, at: &str) -> Result<Vec<[f32; 3]>, MeshError> {
        let accessor = self.accessor(a, at, "positions")?;
        match (accessor.component_type, accessor.type_) {
            (Checked::Valid(json::accessor::GenericComponentType(ComponentType::F32)), Checked::Valid(Type::Vec3)) => {}
            (c, t) => {
                return Err(unusable(
                    self.path,
                    format!(
                        "{at}: its positions (accessor {a}) are {} {}, not FLOAT VEC3: dina reads float positions (quantized ones, KHR_mesh_quantization, are not read); export the mesh with float positions",
                        component_name(&c),
                        type_name(&t)
                    ),
                ));
            }
        }
        let (bytes, stride, count) = self.elements(a, accessor, "positions", at, 12)?;
        let f = |e: &[u8], k: usize| f32::from_le_bytes([e[4 * k], e[4 * k + 1], e[4 * k + 2], e[4 * k + 3]]);
        Ok((0..count).map(|i| &bytes[i * stride..i * stride + 12]).map(|e| [f(e, 0), f(e, 1), f(e, 2)]).collect())
    }

    /// A primitive's vertex indices (unsigned 8, 16 or 32-bit scalars).
    fn indices(&mut self, a: usize, at: &str) -> Result<Vec<u64>, MeshError> {
        let accessor = self.accessor(a, at, "indices")?;
        let size = match (accessor.component_type, accessor.type_) {
            (Checked::Valid(json::accessor::GenericComponentType(c)), Checked::Valid(Type::Scalar)) => match c {
                ComponentType::U8 => 1,
                ComponentType::U16 => 2,
                ComponentType::U32 => 4,
                _ => 0,
            },
            _ => 0,
        };
        if size == 0 {
            return Err(self.error(format!(
                "{at}: its indices (accessor {a}) are {} {}; glTF indices are UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT SCALAR",
                component_name(&accessor.component_type),
                type_name(&accessor.type_)
            )));
        }
        let (bytes, stride, count) = self.elements(a, accessor, "indices", at, size)?;
        Ok((0..count)
            .map(|i| {
                let e = &bytes[i * stride..i * stride + size];
                match size {
                    1 => e[0] as u64,
                    2 => u16::from_le_bytes([e[0], e[1]]) as u64,
                    _ => u32::from_le_bytes([e[0], e[1], e[2], e[3]]) as u64,
                }
            })
            .collect())
    }

    fn accessor(&self, a: usize, at: &str, what: &str) -> Result<&'a json::Accessor, MeshError> {
        self.root.accessors.get(a).ok_or_else(|| {
            self.error(format!(
                "{at}: its {what} refer to accessor {a} but the file has {} accessors",
                self.root.accessors.len()
            ))
        })
    }
}

fn component_name(c: &Checked<json::accessor::GenericComponentType>) -> &'static str {
    match c {
        Checked::Valid(json::accessor::GenericComponentType(c)) => match c {
            ComponentType::I8 => "BYTE",
            ComponentType::U8 => "UNSIGNED_BYTE",
            ComponentType::I16 => "SHORT",
            ComponentType::U16 => "UNSIGNED_SHORT",
            ComponentType::U32 => "UNSIGNED_INT",
            ComponentType::F32 => "FLOAT",
        },
        Checked::Invalid => "of an unknown component type",
    }
}

fn type_name(t: &Checked<Type>) -> &'static str {
    match t {
        Checked::Valid(t) => match t {
            Type::Scalar => "SCALAR",
            Type::Vec2 => "VEC2",
            Type::Vec3 => "VEC3",
            Type::Vec4 => "VEC4",
            Type::Mat2 => "MAT2",
            Type::Mat3 => "MAT3",
            Type::Mat4 => "MAT4",
        },
        Checked::Invalid => "(an unknown type)",
    }
}

/// Whether a URI has a scheme (`http:`, `file:`, ...): it then names no file beside this one.
fn has_scheme(uri: &str) -> bool {
    uri.split_once(':').is_some_and(|(s, _)| !s.is_empty() && !s.contains('/'))
}

/// The buffer files a glTF file names by a relative URI (none for a file that cannot be read:
/// its load says why).
pub(super) fn buffer_files(path: &Path) -> Vec<std::path::PathBuf> {
    let Ok(bytes) = std::fs::read(path) else { return Vec::new() };
    let text = match bytes.starts_with(GLB_MAGIC) {
        true => match split_glb(path, &bytes) {
            Ok((json, _)) => json,
            Err(_) => return Vec::new(),
        },
        false => crate::text::strip_bom_bytes(&bytes),
    };
    let Ok(value) = serde_json::from_slice::<serde_json::Value>(text) else { return Vec::new() };
    let folder = path.parent().unwrap_or(Path::new(""));
    let buffers = value.get("buffers").and_then(|b| b.as_array()).map_or(&[][..], Vec::as_slice);
    buffers
        .iter()
        .filter_map(|b| b.get("uri")?.as_str())
        .filter(|uri| !has_scheme(uri))
        .map(|uri| folder.join(percent_decoded(uri)))
        .collect()
}

/// A relative URI's path: `%XX` escapes decoded (a malformed one is kept as it is).
fn percent_decoded(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .filter(|h| h.iter().all(u8::is_ascii_hexdigit))
            .and_then(|h| u8::from_str_radix(std::str::from_utf8(h).ok()?, 16).ok());
        match (bytes[i], hex) {
            (b'%', Some(byte)) => {
                out.push(byte);
                i += 3;
            }
            (byte, _) => {
                out.push(byte);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::{json, Value};

    /// A tetrahedron with outward faces, its indices, and the same faces as a triangle soup.
    const TETRA: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    const FACES: [u16; 12] = [0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2];

    /// The test file's buffer: tetra positions (bytes 0..48), u16 indices (48..72), the soup's
    /// positions (72..216), a line's two positions (216..240).
    fn bin() -> Vec<u8> {
        let floats = |points: &[[f32; 3]]| points.iter().flatten().flat_map(|c| c.to_le_bytes()).collect::<Vec<u8>>();
        let soup: Vec<[f32; 3]> = FACES.iter().map(|&i| TETRA[i as usize]).collect();
        let mut b = floats(&TETRA);
        b.extend(FACES.iter().flat_map(|i| i.to_le_bytes()));
        b.extend(floats(&soup));
        b.extend(floats(&[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]));
        assert_eq!(b.len(), 240);
        b
    }

    /// The test document: scene 1 (the default) is a root node turned 90 degrees about z, scaled
    /// by 2 and moved by (1, 2, 3), over a node moved by (0, 0, 1) with the indexed tetrahedron
    /// and a node mirrored in x (a matrix) and moved by (0, 0, -5) with the soup; scene 0 holds
    /// a line. `uri`: the buffer's, none for a .glb's binary chunk.
    fn document(uri: Option<&str>) -> Value {
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let position = |view: usize, count: usize| {
            json!({"bufferView": view, "componentType": 5126, "count": count, "type": "VEC3",
                   "min": [0, 0, 0], "max": [1, 1, 1]})
        };
        let mut buffer = json!({"byteLength": 240});
        if let Some(uri) = uri {
            buffer["uri"] = json!(uri);
        }
        json!({
            "asset": {"version": "2.0"},
            "scene": 1,
            "scenes": [{"nodes": [3]}, {"nodes": [0]}],
            "nodes": [
                {"name": "root", "translation": [1, 2, 3], "rotation": [0, 0, s, s], "scale": [2, 2, 2], "children": [1, 2]},
                {"translation": [0, 0, 1], "mesh": 0},
                {"matrix": [-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -5, 1], "mesh": 1},
                {"mesh": 2}
            ],
            "meshes": [
                {"name": "indexed", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]},
                {"name": "soup", "primitives": [{"attributes": {"POSITION": 2}}]},
                {"name": "cable", "primitives": [{"attributes": {"POSITION": 3}, "mode": 1}]}
            ],
            "accessors": [
                position(0, 4),
                {"bufferView": 1, "componentType": 5123, "count": 12, "type": "SCALAR"},
                position(2, 12),
                position(3, 2)
            ],
            "bufferViews": [
                {"buffer": 0, "byteOffset": 0, "byteLength": 48},
                {"buffer": 0, "byteOffset": 48, "byteLength": 24},
                {"buffer": 0, "byteOffset": 72, "byteLength": 144},
                {"buffer": 0, "byteOffset": 216, "byteLength": 24}
            ],
            "buffers": [buffer],
            "materials": [{"name": "ignored", "pbrMetallicRoughness": {"baseColorTexture": {"index": 7}}}]
        })
    }

    /// A binary glTF of `doc` and `bin`, chunks padded to 4 bytes.
    fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
        let mut json = serde_json::to_vec(doc).unwrap();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = bin.to_vec();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::new();
        out.extend(b"glTF");
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((json.len() as u32).to_le_bytes());
        out.extend(CHUNK_JSON.to_le_bytes());
        out.extend(json);
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(CHUNK_BIN.to_le_bytes());
        out.extend(bin);
        out
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("dina-gltf-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn read(doc: &Value) -> Result<RawMesh, MeshError> {
        read_gltf_bytes(Path::new("t.glb"), &glb(doc, &bin()))
    }

    fn err(doc: &Value) -> String {
        match read(doc) {
            Ok(_) => panic!("should be refused: {doc}"),
            Err(e) => e.to_string(),
        }
    }

    /// The expected world vertices, worked out by hand: the root maps (x, y, z) to
    /// (1 - 2y, 2 + 2x, 3 + 2z); node 1 adds (0, 0, 1) first; node 2 maps (x, y, z) to
    /// (-x, y, z - 5) first, so the soup's corners land at (1 - 2y, 2 - 2x, 2z - 7).
    fn expected_vertices() -> Vec<[f64; 3]> {
        let indexed = [[1.0, 2.0, 5.0], [1.0, 4.0, 5.0], [-1.0, 2.0, 5.0], [1.0, 2.0, 7.0]];
        let mirrored = [[1.0, 2.0, -7.0], [1.0, 0.0, -7.0], [-1.0, 2.0, -7.0], [1.0, 2.0, -5.0]];
        indexed.into_iter().chain(FACES.iter().map(|&i| mirrored[i as usize])).collect()
    }

    fn assert_expected(raw: &RawMesh) {
        let want = expected_vertices();
        assert_eq!(raw.vertices.len(), want.len());
        for (k, (got, want)) in raw.vertices.iter().zip(&want).enumerate() {
            assert!((got - Point3::from(*want)).norm() < 1e-6, "vertex {k}: {got} != {want:?}");
        }
        let mut faces: Vec<[u64; 3]> = FACES.chunks(3).map(|c| [c[0] as u64, c[1] as u64, c[2] as u64]).collect();
        // The soup follows, 4 vertices on, each triangle flipped (node 2 mirrors).
        faces.extend((0..4).map(|t| [4 + 3 * t, 4 + 3 * t + 2, 4 + 3 * t + 1]));
        assert_eq!(raw.faces, faces);
    }

    fn mesh_of(raw: &RawMesh, faces: std::ops::Range<usize>) -> crate::mesh::Mesh {
        let triangles = raw.faces[faces].iter().map(|f| f.map(|i| i as u32)).collect();
        crate::mesh::Mesh::new(raw.vertices.clone(), triangles)
    }

    #[test]
    fn gltf_with_a_bin_file_places_every_primitive_by_its_nodes() {
        let dir = scratch("bin");
        std::fs::write(dir.join("my buffer.bin"), bin()).unwrap();
        let path = dir.join("scene.gltf");
        std::fs::write(&path, serde_json::to_vec_pretty(&document(Some("my%20buffer.bin"))).unwrap()).unwrap();
        assert_expected(&read_gltf(&path).unwrap());
        assert_eq!(super::super::companion_files(&path), vec![dir.join("my buffer.bin")]);
        // Through the loader every format goes through.
        let mesh = super::super::load_raw(&path).unwrap();
        assert_eq!((mesh.vertices.len(), mesh.triangles.len()), (16, 8));
    }

    #[test]
    fn glb_and_data_uri_read_as_the_gltf_does() {
        assert_expected(&read(&document(None)).unwrap());
        use base64::Engine;
        let uri =
            format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(bin()));
        let text = serde_json::to_vec(&document(Some(&uri))).unwrap();
        assert_expected(&read_gltf_bytes(Path::new("t.gltf"), &text).unwrap());
        // Without scenes, every root node is placed: here the transformed meshes and the line.
        let mut no_scenes = document(None);
        no_scenes.as_object_mut().unwrap().remove("scenes");
        no_scenes.as_object_mut().unwrap().remove("scene");
        assert!(err(&no_scenes).contains("mesh 2 ('cable') primitive 0 is lines"));
        no_scenes["nodes"][3] = json!({});
        assert_expected(&read(&no_scenes).unwrap());
    }

    #[test]
    fn a_mirroring_node_keeps_faces_outward() {
        let raw = read(&document(None)).unwrap();
        let indexed = crate::mesh::validate::signed_volume(&mesh_of(&raw, 0..4));
        let mirrored = crate::mesh::validate::signed_volume(&mesh_of(&raw, 4..8));
        // The unit tetrahedron's 1/6, times 8 for the scale of 2, each way up.
        let want = 8.0 / 6.0;
        assert!((indexed - want).abs() < 1e-5 && (mirrored - want).abs() < 1e-5, "{indexed} {mirrored}");
        // Loaded, cleaned and checked as any mesh: the two tetrahedra are closed and outward (the
        // only warning is their size, 14 units across, which looks like millimetres).
        let path = scratch("mirror").join("m.glb");
        std::fs::write(&path, glb(&document(None), &bin())).unwrap();
        let loaded = super::super::load_mesh(&path, 1e-6).unwrap();
        let only_size = loaded
            .warnings
            .iter()
            .all(|w| matches!(w, crate::mesh::validate::MeshWarning::LooksLikeMillimetres { .. }));
        assert!(only_size, "{:?}", loaded.warnings);
        assert!(crate::mesh::validate::signed_volume(&loaded.mesh) > 0.0);
    }

    #[test]
    fn a_line_primitive_in_the_scene_is_refused_with_its_mesh_and_primitive() {
        let mut doc = document(None);
        doc["scene"] = json!(0);
        let e = err(&doc);
        for want in ["t.glb", "mesh 2 ('cable') primitive 0", "lines (mode 1, LINES)", "export the mesh as triangles"] {
            assert!(e.contains(want), "{want:?} not in: {e}");
        }
        for (mode, name) in [(0, "points"), (2, "line loop"), (3, "line strip")] {
            doc["meshes"][2]["primitives"][0]["mode"] = json!(mode);
            assert!(err(&doc).contains(name), "{}", err(&doc));
        }
    }

    #[test]
    fn strips_and_fans_become_triangles_in_the_specifications_order() {
        assert_eq!(triangles(&[0, 1, 2, 3, 4], Mode::TriangleStrip).unwrap(), vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]);
        assert_eq!(triangles(&[0, 1, 2, 3], Mode::TriangleFan).unwrap(), vec![[1, 2, 0], [2, 3, 0]]);
        assert!(triangles(&[0, 1], Mode::TriangleStrip).unwrap().is_empty());
        assert!(triangles(&[0, 1, 2, 3], Mode::Triangles).is_err());
        // A strip through the file: the first tetrahedron's indices read as one strip.
        let mut doc = document(None);
        doc["meshes"][0]["primitives"][0]["mode"] = json!(5);
        assert_eq!(read(&doc).unwrap().faces.len(), 10 + 4);
    }

    #[test]
    fn damaged_files_are_errors_that_say_what() {
        type Case = (&'static str, fn(&mut Value), &'static str);
        let cases: Vec<Case> = vec![
            ("index", |d| d["accessors"][1]["count"] = json!(13), "run past the end of bufferView 1"),
            ("huge count", |d| d["accessors"][0]["count"] = json!(u64::MAX / 2), "run past the end"),
            ("stride", |d| d["bufferViews"][0]["byteStride"] = json!(4), "smaller than one element"),
            (
                "sparse",
                |d| d["accessors"][0]["sparse"] = json!({"count": 1, "indices": {"bufferView": 1, "componentType": 5123}, "values": {"bufferView": 0}}),
                "sparse accessor",
            ),
            (
                "u16 positions",
                |d| d["accessors"][0]["componentType"] = json!(5123),
                "UNSIGNED_SHORT VEC3, not FLOAT VEC3",
            ),
            ("float indices", |d| d["accessors"][1]["componentType"] = json!(5126), "FLOAT SCALAR"),
            ("no position", |d| d["meshes"][0]["primitives"][0]["attributes"] = json!({"NORMAL": 0}), "no POSITION"),
            ("accessor", |d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99), "accessor 99"),
            (
                "no view",
                |d| {
                    d["accessors"][0].as_object_mut().unwrap().remove("bufferView");
                },
                "no bufferView",
            ),
            ("view", |d| d["bufferViews"][2]["byteOffset"] = json!(100), "runs past the end of buffer 0"),
            ("cycle", |d| d["nodes"][1]["children"] = json!([0]), "reached twice"),
            ("child", |d| d["nodes"][1]["children"] = json!([40]), "refers to node 40"),
            ("mesh", |d| d["nodes"][1]["mesh"] = json!(7), "refers to mesh 7"),
            ("scene", |d| d["scene"] = json!(5), "default scene is scene 5"),
            ("empty scene", |d| d["scenes"][1]["nodes"] = json!([]), "its scene places no mesh"),
            ("mode", |d| d["meshes"][0]["primitives"][0]["mode"] = json!(9), "unknown mode"),
            ("draco", |d| d["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]), "Draco"),
            ("unknown extension", |d| d["extensionsRequired"] = json!(["XYZ_warp"]), "XYZ_warp"),
            ("infinite", |d| d["nodes"][0]["scale"] = json!([1e39, 1, 1]), "NaN or infinite"),
            ("projective", |d| d["nodes"][2]["matrix"][3] = json!(1), "not an affine transform"),
            ("zero rotation", |d| d["nodes"][0]["rotation"] = json!([0, 0, 0, 0]), "unit quaternion"),
            ("version", |d| d["asset"]["version"] = json!("1.0"), "glTF version 1.0"),
            ("not glTF", |d| d["nodes"] = json!("many"), "not glTF 2.0"),
            ("byteLength", |d| d["buffers"][0]["byteLength"] = json!(400), "cut short"),
            ("url", |d| d["buffers"][0]["uri"] = json!("https://example.com/b.bin"), "relative paths"),
            ("missing file", |d| d["buffers"][0]["uri"] = json!("nowhere.bin"), "nowhere.bin' is missing"),
        ];
        for (name, change, want) in cases {
            let mut doc = document(None);
            change(&mut doc);
            let e = err(&doc);
            assert!(e.contains(want), "{name}: {want:?} not in: {e}");
            assert!(e.starts_with("t.glb: "), "{name}: {e}");
        }
        // A texture-only required extension changes nothing.
        let mut doc = document(None);
        doc["extensionsRequired"] = json!(["KHR_texture_transform", "KHR_materials_variants"]);
        assert_expected(&read(&doc).unwrap());
        // An index past the vertices.
        let mut bad = bin();
        bad[48..50].copy_from_slice(&9u16.to_le_bytes());
        let e = read_gltf_bytes(Path::new("t.glb"), &glb(&document(None), &bad)).err().unwrap().to_string();
        assert!(
            e.contains("mesh 0 ('indexed') primitive 0: index 0 (0-based) refers to vertex 9 but the primitive has 4"),
            "{e}"
        );
    }

    #[test]
    fn a_mesh_placed_by_many_nodes_is_refused_past_the_bound() {
        // The indexed tetrahedron placed by 1000 nodes: 4000 vertices from a file of a few kB.
        let mut doc = document(None);
        doc["nodes"] = json!((0..1000).map(|k| json!({"translation": [k, 0, 0], "mesh": 0})).collect::<Vec<_>>());
        doc["scenes"] = json!([{"nodes": (0..1000).collect::<Vec<_>>()}]);
        doc["scene"] = json!(0);
        let bytes = glb(&doc, &bin());
        let path = Path::new("many.glb");
        let all = read_gltf_placing(path, &bytes, 4000).unwrap();
        assert_eq!(all.vertices.len(), 4000);
        let Err(err) = read_gltf_placing(path, &bytes, 1000).map(|_| ()) else { panic!("should be refused") };
        let err = err.to_string();
        assert!(
            err.contains("many.glb")
                && err.contains("places 4000 vertices and 4000 triangles (1000 placements of its 1 meshes)")
                && err.contains("at most 1000 of each"),
            "{err}"
        );
    }

    #[test]
    fn cut_short_or_damaged_glb_bytes_never_panic() {
        let whole = glb(&document(None), &bin());
        for n in 0..whole.len() {
            let e = read_gltf_bytes(Path::new("t.glb"), &whole[..n]).err().unwrap().to_string();
            assert!(e.starts_with("t.glb: "), "{n}: {e}");
        }
        let e = read_gltf_bytes(Path::new("t.glb"), &whole[..whole.len() / 2]).err().unwrap().to_string();
        assert!(e.contains("the GLB header says") && e.contains("cut short"), "{e}");
        // Every byte in turn set to each of a few values: an answer, never a panic.
        for k in 0..whole.len() {
            for v in [0x00, 0x01, 0x7f, 0xff] {
                let mut d = whole.clone();
                d[k] = v;
                let _ = read_gltf_bytes(Path::new("t.glb"), &d);
            }
        }
        let e = read_gltf_bytes(Path::new("t.glb"), b"PLY? not a glb").err().unwrap().to_string();
        assert!(e.contains("neither a binary glTF"), "{e}");
    }
}
