//! What ran, on what: written into every recording so that a recording attached to a bug
//! report says how to run it again.

use sha2::{Digest, Sha256};
use std::path::Path;

/// SHA-256 of a file, hex; `None` when it cannot be read (built-in objects have no file).
pub fn file_hash(path: &Path) -> Option<String> {
    Some(bytes_hash(&std::fs::read(path).ok()?))
}

/// SHA-256 of some bytes, hex.
pub fn bytes_hash(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The inputs a provenance [`document`] lists with a SHA-256: (role, name, hash), in order.
/// Built-in and unreadable inputs, which have none, are left out.
pub fn recorded_hashes(document: &str) -> Vec<(String, String, String)> {
    document
        .lines()
        .filter_map(|line| {
            let (role, rest) = line.strip_prefix("- ")?.split_once(": `")?;
            let (name, rest) = rest.rsplit_once("` (sha256 ")?;
            let hash = rest.strip_suffix(')')?;
            let hex = hash.len() == 64 && hash.bytes().all(|b| b.is_ascii_hexdigit());
            hex.then(|| (role.to_string(), name.to_string(), hash.to_string()))
        })
        .collect()
}

/// A markdown document: dina's version and commit, the command line, the inputs with their
/// hashes, and the resolved settings (as JSON).
pub fn document(inputs: &[(&str, String)], settings: &serde_json::Value) -> String {
    let args: Vec<String> = std::env::args().map(|a| if a.contains(' ') { format!("'{a}'") } else { a }).collect();
    let mut s = format!(
        "# provenance\n- dina {} (commit {})\n- command: `{}`\n- working directory: `{}`\n",
        env!("CARGO_PKG_VERSION"),
        env!("DINA_GIT_COMMIT"),
        args.join(" "),
        std::env::current_dir().map(|d| d.display().to_string()).unwrap_or_default()
    );
    for (role, name) in inputs {
        let hash = if name.starts_with("builtin:") {
            "built-in".to_string()
        } else {
            file_hash(Path::new(name)).unwrap_or_else(|| "unreadable".into())
        };
        s += &format!("- {role}: `{name}` (sha256 {hash})\n");
    }
    s += &format!("\n## settings\n```json\n{}\n```\n", serde_json::to_string_pretty(settings).unwrap_or_default());
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hashes_a_document_lists_read_back() {
        let dir = std::env::temp_dir().join(format!("dina-provenance-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("a mesh.obj");
        std::fs::write(&file, "v 0 0 0\n").unwrap();
        let name = file.display().to_string();
        let doc = document(
            &[("target", name.clone()), ("source", "builtin:mug".into()), ("anchor", "/no/such/file.obj".into())],
            &serde_json::json!({}),
        );
        // Only the file that was read has a hash; it is the hash of its bytes.
        assert_eq!(recorded_hashes(&doc), vec![("target".to_string(), name, bytes_hash(b"v 0 0 0\n"))]);
        assert_eq!(bytes_hash(b"").len(), 64);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
