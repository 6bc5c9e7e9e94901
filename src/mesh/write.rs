//! Writing meshes: OBJ or PLY (ASCII), chosen by the file's extension. Coordinates are written
//! in Rust's shortest round-trip form, so reading the file back gives the same f64 values.

use super::Mesh;
use std::io::Write;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("{}: unknown mesh format '{ext}'; dina writes .obj and .ply files", .path.display())]
    UnknownFormat { path: std::path::PathBuf, ext: String },
    #[error("{}: cannot write the mesh ({source}); check that the folder exists and is writable", .path.display())]
    Io { path: std::path::PathBuf, source: std::io::Error },
}

/// Whether `path` names a format [`write_mesh`] writes (checked before a run, not after it).
pub fn check_format(path: &Path) -> Result<(), WriteError> {
    match extension(path).as_str() {
        "obj" | "ply" => Ok(()),
        ext => Err(WriteError::UnknownFormat { path: path.into(), ext: ext.into() }),
    }
}

fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default()
}

/// The mesh as OBJ text (`comment` on the first line).
pub fn obj_text(mesh: &Mesh, comment: &str) -> String {
    let mut s = String::with_capacity(mesh.vertices.len() * 60 + mesh.triangles.len() * 24);
    for line in comment.lines() {
        s += &format!("# {line}\n");
    }
    for v in &mesh.vertices {
        s += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in &mesh.triangles {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

/// The mesh as ASCII PLY text.
pub fn ply_text(mesh: &Mesh, comment: &str) -> String {
    let mut s = String::from("ply\nformat ascii 1.0\n");
    for line in comment.lines() {
        s += &format!("comment {line}\n");
    }
    s += &format!(
        "element vertex {}\nproperty double x\nproperty double y\nproperty double z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.vertices.len(),
        mesh.triangles.len()
    );
    for v in &mesh.vertices {
        s += &format!("{} {} {}\n", v.x, v.y, v.z);
    }
    for t in &mesh.triangles {
        s += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
    }
    s
}

/// Writes `mesh` to `path` (.obj or .ply).
pub fn write_mesh(path: &Path, mesh: &Mesh, comment: &str) -> Result<(), WriteError> {
    check_format(path)?;
    let text = if extension(path) == "ply" { ply_text(mesh, comment) } else { obj_text(mesh, comment) };
    let io = |source| WriteError::Io { path: path.into(), source };
    let mut f = std::fs::File::create(path).map_err(io)?;
    f.write_all(text.as_bytes()).map_err(io)?;
    f.sync_all().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_meshes_read_back_exactly() {
        let mesh = crate::builtin::by_name("mug").unwrap().transformed(&nalgebra::Matrix4::new_scaling(1.0 / 3.0));
        let dir = std::env::temp_dir().join(format!("dina-write-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for ext in ["obj", "ply"] {
            let path = dir.join(format!("m.{ext}"));
            write_mesh(&path, &mesh, "a test\nof two lines").unwrap();
            let back = crate::mesh::load::load_raw(&path).unwrap();
            assert_eq!(back.vertices, mesh.vertices, "{ext}");
            assert_eq!(back.triangles, mesh.triangles, "{ext}");
        }
        assert!(matches!(write_mesh(&dir.join("m.stl"), &mesh, ""), Err(WriteError::UnknownFormat { .. })));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
