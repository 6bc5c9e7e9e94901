//! Hostile input, second round: counts and numbers a user sets (demo files, flags, variant
//! specs), thread counts and sizes, each case through the binary as a user would meet it.

mod common;

use common::binary::{bin, dina, dina_within, fails, text, write};
use common::scratch;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

/// The built-in rigid demo (the mug on the rack) at 1000 samples, with `rina` and `objective`
/// lines added to their sections.
fn demo(dir: &Path, name: &str, rina: &str, objective: &str) -> String {
    let base = include_str!("demos/builtin_mug_on_rack.toml");
    write(dir, name, &format!("{base}\n[interface]\nsamples = 1000\n\n[rina]\n{rina}\n\n[objective]\n{objective}\n"))
}

#[test]
fn counts_beyond_their_bounds_are_refused_with_the_settings_name() {
    let d = scratch("counts");
    let ok = demo(&d, "ok.toml", "", "");
    let m = "builtin:mug";
    let base = ["run", ok.as_str(), "--target", m];
    let run = |extra: &[&'static str]| [&base[..], extra].concat();
    // Once a capacity overflow, then an allocation abort.
    for n in ["9223372036854775807", "1000000000000", "10001"] {
        fails(&run(&["--restarts", n]), &["--restarts", "rina.restarts", "at most 10000"]);
    }
    fails(&run(&["--restarts", "0"]), &["--restarts", "rina.restarts", "at least 1"]);
    fails(&run(&["--iterations", "1000000000"]), &["--iterations", "rina.iterations", "at most 1000000"]);
    for (name, rina, objective, says) in [
        ("screen.toml", "screen = 1000000000", "", "rina.screen"),
        ("pen.toml", "", "pen_target_samples = 4000000000", "objective.pen_target_samples"),
        ("iterations.toml", "iterations = 9223372036854775807", "", "rina.iterations"),
        ("round.toml", "round = 0", "", "rina.round"),
        ("caps.toml", "", "max_itf_points = 9999999999999", "objective.max_itf_points"),
    ] {
        let file = demo(&d, name, rina, objective);
        fails(&["run", &file, "--target", m], &[name, says]);
    }
    fails(&run(&["--variant", "dina@rina.restarts=100000"]), &["--variant", "rina.restarts", "at most 10000"]);
    fails(&run(&["--variant", "dina@dina.iterations=1000000000"]), &["dina.iterations", "at most 1000000"]);
    fails(&run(&["--ibs-every", "10000000000"]), &["--ibs-every", "1000000"]);
    fails(&run(&["--record-every", "0"]), &["--record-every", "from 1"]);
    fails(&run(&["--landscape", "2"]), &["--landscape 2", "3 to 101"]);
    fails(&run(&["--landscape", "102"]), &["--landscape 102", "3 to 101"]);
    fails(&run(&["--landscape", "0", "--open-on", "landscape"]), &["--open-on landscape", "--landscape 0"]);
    fails(&run(&["--ibs-samples", "100000000"]), &["--ibs-samples", "at most 10000000"]);
    fails(&["itf", "--samples", "18446744073709551615"], &["--samples", "at most 10000000"]);
    fails(&["itf", "--anchor-samples", "20000000"], &["--anchor-samples", "at most"]);
    fails(&["--threads", "0", "itf"], &["--threads 0", "at least 1"]);
}

#[test]
fn numbers_outside_their_sense_are_refused() {
    let d = scratch("reals");
    let m = "builtin:mug";
    for (name, rina, objective, says) in [
        ("std.toml", "translation_std = 1e308", "", "rina.translation_std = 1e308"),
        ("nan.toml", "lr_rotation = nan", "", "rina.lr_rotation = NaN"),
        ("inf.toml", "", "lambda = inf", "objective.lambda = inf"),
        ("negative.toml", "", "itf = -1", "objective.itf = -1"),
        ("prune.toml", "prune_ratio = 0.5", "", "prunes itself"),
        ("angle.toml", "merge_rotation_deg = 1000", "", "rina.merge_rotation_deg"),
        ("fraction.toml", "lr_final_fraction = 2", "", "rina.lr_final_fraction"),
    ] {
        let file = demo(&d, name, rina, objective);
        fails(&["run", &file, "--target", m], &[name, says]);
    }
    let ok = demo(&d, "ok.toml", "", "");
    fails(&["run", &ok, "--target", m, "--variant", "dina@rina.translation_std=1e308"], &["rina.translation_std"]);
    fails(&["run", &ok, "--target", m, "--variant", "one_step@1e300"], &["one_step@1e300", "L1 weight"]);
}

#[test]
fn settings_that_need_too_much_memory_are_refused_before_the_work() {
    let d = scratch("memory");
    let m = "builtin:mug";
    // 10 000 restarts of a million penetration samples: 360 GB, over the stated bound anywhere.
    let file = demo(&d, "huge.toml", "restarts = 10000", "pen_target_samples = 1000000");
    fails(&["run", &file, "--target", m], &["huge.toml", "rina.restarts", "GB of memory", "bound"]);
    // Within the bound but beyond this machine's memory: refused with what is available.
    let available = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines().find(|l| l.starts_with("MemAvailable:"))?.split_whitespace().nth(1)?.parse::<u64>().ok()
        })
        .map(|kb| kb * 1024);
    if available.is_some_and(|a| a < 50_000_000_000) {
        let file = demo(&d, "big.toml", "restarts = 10000", "pen_target_samples = 150000");
        fails(&["run", &file, "--target", m], &["big.toml", "rina.restarts", "is available", "lower rina.restarts"]);
        let ok = demo(&d, "ok.toml", "", "pen_target_samples = 150000");
        fails(&["run", &ok, "--target", m, "--restarts", "10000"], &["rina.restarts", "is available"]);
    }
}

#[test]
fn variant_specs_that_contradict_themselves_the_flags_or_the_preset_are_refused() {
    let d = scratch("specs");
    let ok = demo(&d, "ok.toml", "", "");
    let m = "builtin:mug";
    let base = ["run", ok.as_str(), "--target", m];
    let run = |extra: &[&'static str]| [&base[..], extra].concat();
    fails(&run(&["--variant", "dina@rina.restarts=2,rina.restarts=3"]), &["rina.restarts", "twice"]);
    fails(&run(&["--variant", "paper@rina.screen=5"]), &["rina.screen", "paper preset", "remove one"]);
    fails(&run(&["--preset", "paper", "--variant", "dina@rina.screen=5"]), &["rina.screen", "preset"]);
    let paper = write(
        &d,
        "paper.toml",
        &format!("{}\n[method]\npreset = \"paper\"\n", include_str!("demos/builtin_mug_on_rack.toml")),
    );
    fails(
        &["run", &paper, "--target", m, "--variant", "dina@objective.max_itf_points=50"],
        &["max_itf_points", "preset"],
    );
    fails(&run(&["--restarts", "3", "--variant", "dina@rina.restarts=2"]), &["--restarts", "rina.restarts", "once"]);
}

#[test]
fn the_header_shows_the_settings_as_run() {
    let d = scratch("header");
    let ok = demo(&d, "ok.toml", "", "");
    let out = dina(&[
        "run",
        &ok,
        "--target",
        "builtin:mug",
        "--variant",
        "dina@rina.restarts=2,rina.iterations=5",
        "--score",
        "none",
    ]);
    let (stdout, err) = text(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("RINA: 2 restarts x 5 iterations"), "{err}");
    assert_eq!(stdout.matches("- restart ").count(), 2, "{stdout}");
}

#[test]
fn bps_on_a_hand_demo_says_it_runs_rina_alone() {
    let out = dina(&["run", "--variant", "bps", "--restarts", "1", "--iterations", "3", "--score", "none"]);
    let (stdout, err) = text(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("variant bps") && err.contains("DINA does not run"), "{err}");
    assert!(!stdout.contains("- DINA:"), "{stdout}");
}

#[test]
fn more_threads_than_cores_are_capped_and_said_so() {
    let out = dina(&["--threads", "100000", "itf", "--samples", "100"]);
    let (_, err) = text(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("--threads 100000") && err.contains("cores here: running"), "{err}");
}

#[test]
fn a_kilometre_target_is_scored_and_the_run_ends() {
    let d = scratch("kilometre");
    // A 1000 m cube: once 10^15 voxels of 5 mm in the penetration volume.
    let (h, mut obj) = (500.0, String::new());
    for i in 0..8 {
        let c = |bit: i32| if i & bit != 0 { h } else { -h };
        obj += &format!("v {} {} {}\n", c(1), c(2), c(4));
    }
    for f in ["1 3 4 2", "5 6 8 7", "1 2 6 5", "3 7 8 4", "1 5 7 3", "2 4 8 6"] {
        let v: Vec<&str> = f.split(' ').collect();
        obj += &format!("f {} {} {}\nf {} {} {}\n", v[0], v[1], v[2], v[0], v[2], v[3]);
    }
    let target = write(&d, "km.obj", &obj);
    let file = demo(&d, "ok.toml", "restarts = 1\niterations = 3", "");
    let json = d.join("r.json");
    let out =
        dina_within(&["run", &file, "--target", &target, "--score", "fast", "--output", json.to_str().unwrap()], 120);
    let (_, err) = text(&out);
    assert!(out.status.success(), "{err}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // The rack sits inside the cube: its whole volume penetrates, counted in 5 mm voxels.
    let cm3 = v["scores"]["rina"]["penetration_cm3"].as_f64().unwrap();
    assert!(cm3 > 0.0 && !err.contains("voxels of"), "{cm3} {err}");
}

#[test]
fn a_long_run_without_recording_shows_progress_and_stops_at_ctrl_c() {
    let d = scratch("long");
    // 10^4 restarts of 10^6 iterations (small penetration sets keep their setup light), no
    // recording, stderr not a terminal: a progress line comes, and Ctrl-C ends the run.
    let file = demo(
        &d,
        "long.toml",
        "restarts = 10000\niterations = 1000000\npatience = 1000000",
        "pen_anchor_points = 20\npen_target_samples = 20",
    );
    let mut child = Command::new(bin())
        .args(["run", &file, "--target", "builtin:mug", "--score", "none"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut seen = Vec::new();
    let progress = loop {
        match rx.recv_timeout(std::time::Duration::from_secs(90)) {
            Ok(line) if line.starts_with("RINA: ") && line.contains(" iterations (") => break line,
            Ok(line) => seen.push(line),
            Err(_) => {
                let _ = child.kill();
                panic!("no progress line: {seen:?}");
            }
        }
    };
    assert!(progress.contains("/10000000000 iterations"), "{progress}");
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let mut rest = Vec::new();
    while let Ok(line) = rx.recv_timeout(std::time::Duration::from_secs(90)) {
        rest.push(line);
    }
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{rest:?}");
    assert!(rest.iter().any(|l| l.contains("interrupted")), "{rest:?}");
}
