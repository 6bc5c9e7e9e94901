//! Checks of a mesh's content: errors (the mesh cannot be used) and warnings (it can, but the
//! user should know). Pure functions over [`Mesh`]; the loader attaches the file name.

use super::Mesh;

/// Why a mesh cannot be used.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshProblem {
    /// No faces; `lines` counts the OBJ polyline (`l`) records, which are not faces.
    NoFaces {
        vertices: usize,
        lines: usize,
    },
    /// Every vertex at the same place.
    OnePoint {
        vertices: usize,
    },
    /// Faces, but none with an area.
    AllDegenerate {
        faces: usize,
    },
    /// OBJ `f` records, but none with 3 vertices or more (`first_line` the first of them).
    OnlyShortFaces {
        vertices: usize,
        count: usize,
        first_line: usize,
    },
    /// Faces with an area, all collapsed by merging vertices closer than the weld tolerance: the
    /// mesh is smaller than it.
    WeldedAway {
        faces: usize,
        extent: f64,
        tolerance: f64,
    },
    /// The coordinates are so large against the mesh's size that f64 no longer separates them.
    PrecisionLost {
        magnitude: f64,
        extent: f64,
    },
    NonFinite {
        vertex: usize,
    },
    IndexOutOfRange {
        face: usize,
        index: u64,
        vertices: usize,
    },
}

impl std::fmt::Display for MeshProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshProblem::NoFaces { vertices, lines: 0 } => write!(
                f,
                "the mesh has no faces ({vertices} vertices): dina needs a triangulated surface; export the faces too, not only the points"
            ),
            MeshProblem::NoFaces { vertices, lines } => write!(
                f,
                "the mesh has no faces ({vertices} vertices and {lines} polyline 'l' records, which are lines, not faces): dina needs a triangulated surface (OBJ 'f' records)"
            ),
            MeshProblem::AllDegenerate { faces } => write!(
                f,
                "all {faces} faces have zero area (their corners are collinear or repeated): the mesh has no surface to sample"
            ),
            MeshProblem::OnePoint { vertices } => write!(
                f,
                "all its {vertices} vertices are at one point: the mesh has no surface; check the file's vertex records"
            ),
            MeshProblem::OnlyShortFaces { vertices, count, first_line } => write!(
                f,
                "the file has {vertices} vertices but no face with 3 or more: its {count} 'f' records (the first at line {first_line}) have fewer than 3 vertices, which is a line or a point, not a surface"
            ),
            MeshProblem::WeldedAway { faces, extent, tolerance } => write!(
                f,
                "the weld tolerance ({tolerance:e}) merged its vertices: the mesh is only {extent:e} across, so all its {faces} faces collapsed; give a smaller --weld-tolerance (0 merges only identical vertices), or check the units (dina reads metres)"
            ),
            MeshProblem::PrecisionLost { magnitude, extent } => write!(
                f,
                "its coordinates reach {magnitude:e} while it is only {extent:e} across: at that distance from the origin floating point cannot tell its vertices apart; move it near the origin (and check the units: dina reads metres)"
            ),
            MeshProblem::NonFinite { vertex } => write!(
                f,
                "vertex {} (1-based) has a NaN or infinite coordinate; fix or remove it in the file",
                vertex + 1
            ),
            MeshProblem::IndexOutOfRange { face, index, vertices } => write!(
                f,
                "face {} (1-based) refers to vertex {} (1-based) but the file has only {vertices} vertices; the file is truncated or corrupt",
                face + 1,
                index + 1
            ),
        }
    }
}

/// Something odd that does not stop the computation.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshWarning {
    BoundaryEdges(usize),
    NonManifoldEdges(usize),
    DegenerateFaces(usize),
    /// OBJ `f` records with fewer than 3 vertices, dropped (`first_line` the first of them).
    ShortFaces {
        count: usize,
        first_line: usize,
    },
    LooksLikeMillimetres {
        extent: f64,
    },
    /// Far larger than millimetres would explain.
    Huge {
        extent: f64,
    },
    /// A closed mesh whose faces were wound inward (negative volume); they were flipped.
    InsideOut {
        volume: f64,
    },
}

impl std::fmt::Display for MeshWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshWarning::BoundaryEdges(n) => write!(f, "{n} boundary edges (the surface has holes); inside tests near them are less reliable"),
            MeshWarning::NonManifoldEdges(n) => write!(f, "{n} non-manifold edges (shared by more than two faces)"),
            MeshWarning::DegenerateFaces(n) => write!(f, "{n} degenerate faces (repeated or collinear corners) were dropped"),
            MeshWarning::ShortFaces { count, first_line } => write!(
                f,
                "{count} 'f' records with fewer than 3 vertices (the first at line {first_line}) were dropped: they have no surface"
            ),
            MeshWarning::LooksLikeMillimetres { extent } => write!(
                f,
                "the mesh is {extent:.1} units across: dina works in metres and this looks like millimetres; scale it by 0.001 with a transform"
            ),
            MeshWarning::Huge { extent } => write!(
                f,
                "the mesh is {extent:e} m across, far more than a hand or a household object: dina reads metres; check the file's units"
            ),
            MeshWarning::InsideOut { volume } => write!(
                f,
                "the mesh is inside out (its faces are wound inward: signed volume {:.2} cm^3); dina flipped them so that inside and outside are right",
                volume * 1e6
            ),
        }
    }
}

/// Raw indices are checked before they become `u32` triangles.
pub fn check_indices(faces: &[[u64; 3]], vertices: usize) -> Result<(), MeshProblem> {
    for (face, tri) in faces.iter().enumerate() {
        if let Some(&index) = tri.iter().find(|&&i| i >= vertices as u64) {
            return Err(MeshProblem::IndexOutOfRange { face, index, vertices });
        }
    }
    Ok(())
}

/// Errors that make the mesh unusable.
pub fn check(mesh: &Mesh) -> Result<(), MeshProblem> {
    if let Some(vertex) = mesh.vertices.iter().position(|p| !p.coords.iter().all(|c| c.is_finite())) {
        return Err(MeshProblem::NonFinite { vertex });
    }
    if mesh.triangles.is_empty() {
        return Err(MeshProblem::NoFaces { vertices: mesh.vertices.len(), lines: 0 });
    }
    let (lo, hi) = mesh.bounds().unwrap_or_default();
    let magnitude = lo.coords.abs().max().max(hi.coords.abs().max());
    let extent = (hi - lo).max();
    if extent == 0.0 {
        return Err(MeshProblem::OnePoint { vertices: mesh.vertices.len() });
    }
    // f64 carries about 16 digits; below 1e-9 relative, vertices merge or lose their shape.
    if magnitude > 0.0 && extent < 1e-9 * magnitude {
        return Err(MeshProblem::PrecisionLost { magnitude, extent });
    }
    Ok(())
}

/// Six times the signed volume enclosed by the triangles (positive when they face outward).
pub fn signed_volume(mesh: &Mesh) -> f64 {
    (0..mesh.triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            a.coords.dot(&b.coords.cross(&c.coords))
        })
        .sum::<f64>()
        / 6.0
}

/// Drops zero-area faces (they carry no surface) and reports what the mesh looks like.
pub fn clean_and_warn(mesh: Mesh) -> (Mesh, Vec<MeshWarning>) {
    let mut warnings = Vec::new();
    let (lo, hi) = mesh.bounds().unwrap_or_default();
    let extent = (hi - lo).max();
    // Relative to the size of the mesh, so that the test means the same in any unit.
    let area_eps = 1e-14 * extent * extent;
    let before = mesh.triangles.len();
    let triangles: Vec<[u32; 3]> =
        (0..mesh.triangles.len()).filter(|&t| mesh.triangle_area(t) > area_eps).map(|t| mesh.triangles[t]).collect();
    let degenerate = before - triangles.len();
    let mesh = Mesh { vertices: mesh.vertices, triangles };
    if degenerate > 0 {
        warnings.push(MeshWarning::DegenerateFaces(degenerate));
    }
    let (boundary, non_manifold) = edge_counts(&mesh);
    // Closed (or nearly: a scan with a few holes) and wound inward: flip every face, or every
    // inside test (and so L_PEN and the penetration volume) would be the wrong way round.
    let mut mesh = mesh;
    if boundary * 100 <= mesh.triangles.len() {
        let volume = signed_volume(&mesh);
        if volume < 0.0 {
            mesh.triangles.iter_mut().for_each(|t| t.swap(1, 2));
            warnings.push(MeshWarning::InsideOut { volume });
        }
    }
    if boundary > 0 {
        warnings.push(MeshWarning::BoundaryEdges(boundary));
    }
    if non_manifold > 0 {
        warnings.push(MeshWarning::NonManifoldEdges(non_manifold));
    }
    // A hand or a household object is under 3 m across; in millimetres it is tens to hundreds.
    if extent > 5000.0 {
        warnings.push(MeshWarning::Huge { extent });
    } else if extent > 5.0 {
        warnings.push(MeshWarning::LooksLikeMillimetres { extent });
    }
    (mesh, warnings)
}

/// (boundary edges, non-manifold edges): undirected edges used by one face, and by more than two.
/// Each edge is filed under its lower vertex and a vertex's few edges sorted side by side, so
/// that equal edges are counted without a hash map.
pub fn edge_counts(mesh: &Mesh) -> (usize, usize) {
    let edges = |&[a, b, c]: &[u32; 3]| [(a, b), (b, c), (c, a)].map(|(u, v)| (u.min(v) as usize, u.max(v)));
    let slots = mesh.vertices.len().max(mesh.triangles.iter().flatten().map(|&i| i as usize + 1).max().unwrap_or(0));
    let mut start = vec![0usize; slots + 1];
    for t in &mesh.triangles {
        for (lo, _) in edges(t) {
            start[lo + 1] += 1;
        }
    }
    for k in 1..start.len() {
        start[k] += start[k - 1];
    }
    let mut fill = start.clone();
    let mut upper = vec![0u32; start[slots]];
    for t in &mesh.triangles {
        for (lo, hi) in edges(t) {
            upper[fill[lo]] = hi;
            fill[lo] += 1;
        }
    }
    let (mut boundary, mut non_manifold) = (0, 0);
    for v in 0..slots {
        let ends = &mut upper[start[v]..start[v + 1]];
        ends.sort_unstable();
        for run in ends.chunk_by(|a, b| a == b) {
            match run.len() {
                1 => boundary += 1,
                2 => {}
                _ => non_manifold += 1,
            }
        }
    }
    (boundary, non_manifold)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use std::collections::HashMap;

    fn tetra() -> Mesh {
        Mesh::new(
            vec![Point3::new(0., 0., 0.), Point3::new(1., 0., 0.), Point3::new(0., 1., 0.), Point3::new(0., 0., 1.)],
            vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
        )
    }

    #[test]
    fn closed_mesh_has_no_warnings() {
        let (_, w) = clean_and_warn(tetra());
        assert!(w.is_empty(), "{w:?}");
    }

    #[test]
    fn open_and_degenerate_and_big_meshes_warn() {
        let mut m = tetra();
        m.triangles.pop();
        m.triangles.push([0, 1, 1]);
        let (m2, w) = clean_and_warn(m);
        assert_eq!(m2.triangles.len(), 3);
        assert!(w.contains(&MeshWarning::DegenerateFaces(1)));
        assert!(w.contains(&MeshWarning::BoundaryEdges(3)));
        let big = tetra().transformed(&nalgebra::Matrix4::new_scaling(100.0));
        assert!(clean_and_warn(big).1.iter().any(|w| matches!(w, MeshWarning::LooksLikeMillimetres { .. })));
    }

    #[test]
    fn edge_counts_agree_with_a_hash_map_of_edges() {
        let mut m = tetra();
        m.vertices.push(Point3::new(1., 1., -1.));
        m.triangles.extend([[0, 1, 4], [1, 0, 4], [4, 4, 2], [2, 3, 4], [6, 5, 0]]);
        let mut count: HashMap<(u32, u32), u32> = HashMap::new();
        for &[a, b, c] in &m.triangles {
            for (u, v) in [(a, b), (b, c), (c, a)] {
                *count.entry((u.min(v), u.max(v))).or_insert(0) += 1;
            }
        }
        let expected = (count.values().filter(|&&n| n == 1).count(), count.values().filter(|&&n| n > 2).count());
        assert_eq!(edge_counts(&m), expected);
        assert_eq!(edge_counts(&Mesh::default()), (0, 0));
    }

    #[test]
    fn non_manifold_edge_is_counted() {
        let mut m = tetra();
        m.vertices.push(Point3::new(1., 1., -1.));
        m.triangles.push([0, 1, 4]);
        assert_eq!(edge_counts(&m).1, 1);
    }

    #[test]
    fn errors() {
        let mut m = tetra();
        m.vertices[2].y = f64::NAN;
        assert_eq!(check(&m), Err(MeshProblem::NonFinite { vertex: 2 }));
        assert_eq!(check(&Mesh::new(tetra().vertices, vec![])), Err(MeshProblem::NoFaces { vertices: 4, lines: 0 }));
        let same = Mesh::new(vec![Point3::new(0.1, 0.2, 0.3); 3], vec![[0, 1, 2]]);
        assert_eq!(check(&same), Err(MeshProblem::OnePoint { vertices: 3 }));
        assert_eq!(
            check_indices(&[[0, 1, 7]], 4),
            Err(MeshProblem::IndexOutOfRange { face: 0, index: 7, vertices: 4 })
        );
    }
}
