//! The layering `src/lib.rs` states is true: a module of the library uses only modules of its
//! own layer or of the layers above it (named as `crate::NAME` in its code, tests excluded), and
//! modules of one layer do not use each other in a circle.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers of `src/lib.rs`, in order; a module may use its own layer's modules and earlier
/// layers'.
const LAYERS: &[&[&str]] = &[
    &["geometry", "text", "parallel", "cancel", "colormap", "cpu"],
    &["mesh", "builtin", "distance", "sampling"],
    &["hand", "interface", "metrics"],
    &["settings", "demo", "grasp", "capture"],
    &["objective", "analogy", "optimise", "evaluate"],
    &["pipeline", "eval", "recorder", "export", "plots", "outputs"],
];

/// Every `.rs` file under `dir`, in no particular order.
fn rust_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let (mut out, mut stack) = (Vec::new(), vec![dir.to_path_buf()]);
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    out
}

/// Every `crate::NAME` a library module's code (before its `#[cfg(test)]` part) names, by module.
fn uses(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for path in rust_files(src) {
        let rel = path.strip_prefix(src).unwrap();
        let top = rel.components().next().unwrap().as_os_str().to_string_lossy().trim_end_matches(".rs").to_string();
        if ["lib", "main", "cli"].contains(&top.as_str()) {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        let code: String = code.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n");
        let set = out.entry(top.clone()).or_default();
        for (i, _) in code.match_indices("crate::") {
            let name: String = code[i + 7..]
                .chars()
                .take_while(|c| c.is_ascii_lowercase() || *c == '_' || c.is_ascii_digit())
                .collect();
            if name != top && !name.is_empty() {
                set.insert(name);
            }
        }
    }
    out
}

fn layer_of(module: &str) -> usize {
    LAYERS
        .iter()
        .position(|l| l.contains(&module))
        .unwrap_or_else(|| panic!("module {module} is in no layer of LAYERS"))
}

#[test]
fn every_module_uses_only_its_layer_and_the_layers_above() {
    let uses = uses(&common::root().join("src"));
    let mut wrong = Vec::new();
    for (module, used) in &uses {
        for u in used {
            if layer_of(u) > layer_of(module) {
                wrong.push(format!("{module} (layer {}) uses {u} (layer {})", layer_of(module) + 1, layer_of(u) + 1));
            }
        }
    }
    assert!(wrong.is_empty(), "against the layering of src/lib.rs:\n{}", wrong.join("\n"));
    // No circle: a module used by another of its layer does not use that one back, directly or
    // through others.
    let reaches = |from: &str, to: &str| {
        let (mut seen, mut todo) = (BTreeSet::new(), vec![from.to_string()]);
        while let Some(m) = todo.pop() {
            for u in uses.get(&m).into_iter().flatten() {
                if u == to {
                    return true;
                }
                if seen.insert(u.clone()) {
                    todo.push(u.clone());
                }
            }
        }
        false
    };
    for (module, used) in &uses {
        for u in used {
            assert!(!reaches(u, module), "{module} uses {u}, which uses {module} back");
        }
    }
}

#[test]
fn the_check_sees_a_use_against_the_layering() {
    // A module of layer 2 naming one of layer 5 is what the first test refuses.
    assert!(layer_of("objective") > layer_of("mesh"));
    let dir = std::env::temp_dir().join(format!("dina-layering-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("mesh")).unwrap();
    std::fs::write(dir.join("mesh/mod.rs"), "use crate::objective::LossTerms;\n#[cfg(test)]\nuse crate::pipeline;")
        .unwrap();
    let found = uses(&dir);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(found["mesh"], BTreeSet::from(["objective".to_string()]));
}

/// The functions of the Rust files under `dir` with their length in lines (from `fn` to the
/// closing brace at the same indentation, as rustfmt lays them out), longest first.
fn function_lengths(dir: &Path) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for path in rust_files(dir) {
        let text = std::fs::read_to_string(&path).unwrap();
        out.extend(lengths_in(&text).into_iter().map(|(n, name)| (n, format!("{}: {name}", path.display()))));
    }
    out.sort_unstable_by(|a, b| b.cmp(a));
    out
}

/// Each function of one rustfmt-formatted file, with its length in lines.
fn lengths_in(text: &str) -> Vec<(usize, String)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let body = line.trim_start();
        let indent = line.len() - body.len();
        let head = ["pub fn ", "fn ", "pub(crate) fn ", "pub(super) fn ", "const fn ", "pub const fn "]
            .iter()
            .find_map(|p| body.strip_prefix(p));
        let Some(rest) = head else { continue };
        if body.ends_with(';') {
            continue;
        }
        let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
        let close = format!("{}}}", " ".repeat(indent));
        if let Some(k) = lines[i + 1..].iter().position(|l| l.starts_with(&close) && !l[indent..].starts_with("} else"))
        {
            out.push((k + 2, name));
        }
    }
    out
}

#[test]
fn no_function_of_the_library_or_the_cli_reaches_120_lines() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lengths = function_lengths(&src);
    assert!(lengths.len() > 500, "found only {} functions", lengths.len());
    let long: Vec<_> = lengths.iter().filter(|(n, _)| *n >= 120).collect();
    assert!(long.is_empty(), "functions of 120 lines or more (split them): {long:?}");
}

#[test]
fn the_length_count_sees_a_long_function() {
    let body = "    let x = 1;\n".repeat(130);
    let text = format!("fn short() {{\n}}\n\npub fn long() {{\n{body}    if x {{\n    }} else {{\n    }}\n}}\n");
    assert_eq!(lengths_in(&text), vec![(2, "short".to_string()), (135, "long".to_string())]);
}
