//! The paper preset: `dina run --preset paper` sums L_ITF over every ITF point and runs the
//! paper's plain restarts; the eval variant `paper` runs from a manifest and has its row in the
//! table.

mod common;

use common::binary::dina;

/// `dina run` of the built-in rigid demo on the tall mug (30 iterations, no scores) with
/// `extra` flags: its JSON output.
fn run_json(dir: &std::path::Path, name: &str, extra: &[&str]) -> serde_json::Value {
    let json = dir.join(format!("{name}.json"));
    let base = ["run", DEMO, "--target", "builtin:tall_mug", "--iterations", "30", "--score", "none", "--output"];
    let out = dina(&[&base[..], &[json.to_str().unwrap()], extra].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

const DEMO: &str = "tests/demos/builtin_mug_on_rack.toml";

#[test]
fn the_paper_preset_uses_every_itf_point_and_plain_restarts() {
    let dir = std::env::temp_dir().join(format!("dina-preset-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let v = run_json(&dir, "paper", &["--preset", "paper"]);
    let (size, used) = (v["itf_size"].as_u64().unwrap(), v["itf_used"].as_u64().unwrap());
    assert!(size > 200, "an ITF larger than the default's 200 points: {size}");
    assert_eq!(size, used, "L_ITF sums over every ITF point");
    let restarts = v["restarts"].as_array().unwrap();
    assert_eq!(restarts.len(), 10);
    // No pruning and no merging: every restart runs until it converges or ends.
    assert!(restarts.iter().all(|r| r["stopped"] == "finished" || r["stopped"] == "converged"), "{restarts:?}");
    // Our defaults stride L_ITF down to 200 points.
    assert_eq!(run_json(&dir, "ours", &[])["itf_used"], 200);

    // The eval variant, from a manifest.
    let root = std::env::current_dir().unwrap();
    let manifest = dir.join("m.toml");
    std::fs::write(
        &manifest,
        format!(
            "variants = [\"paper\", \"dina\"]\n[[pair]]\ndemo = \"{}\"\ntarget = \"builtin:tall_mug\"\n",
            root.join(DEMO).display()
        ),
    )
    .unwrap();
    let out = dina(&["eval", manifest.to_str().unwrap(), "--out", dir.join("eval").to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = std::fs::read_to_string(dir.join("eval/table.md")).unwrap();
    assert!(table.contains("| paper | 1 | 0 |") && table.contains("| dina | 1 | 0 |"), "{table}");
    std::fs::remove_dir_all(&dir).ok();
}
