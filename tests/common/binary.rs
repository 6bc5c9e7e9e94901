//! Running the `dina` binary as a user would, for the tests that go through it. `DINA_TEST_BIN`
//! runs them against another `dina` binary (an older build, to see which cases it gets wrong).

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

pub fn bin() -> String {
    std::env::var("DINA_TEST_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_dina").to_string())
}

/// Runs dina; a run still going after `limit` is killed and counts as a failure of the case.
pub fn dina_within(args: &[&str], limit: u64) -> Output {
    let mut child = Command::new(bin()).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(limit) {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!("dina {args:?} still running after {limit} s: {}", String::from_utf8_lossy(&out.stderr));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

pub fn dina(args: &[&str]) -> Output {
    dina_within(args, 120)
}

pub fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

pub fn text(out: &Output) -> (String, String) {
    (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// A failure with a message holding every one of `expect`, and no panic.
pub fn fails(args: &[&str], expect: &[&str]) -> String {
    let out = dina(args);
    let (_, err) = text(&out);
    assert!(!out.status.success(), "should fail: {args:?}\n{err}");
    assert!(!err.contains("panicked"), "panicked: {err}");
    for e in expect {
        assert!(err.contains(e), "{args:?}: stderr should mention {e:?}:\n{err}");
    }
    err
}
