//! Helpers shared by the tests and benchmarks that read `../shared/data`.
#![allow(dead_code)]

use std::path::PathBuf;

/// The repository's root, found at run time (cargo runs tests and benches from it), so that a
/// build reused from another checkout still reads this checkout's `../shared`.
pub fn root() -> PathBuf {
    std::env::current_dir().expect("current directory")
}

/// `../shared/data`, or `None` (saying so) when it is absent. With `DINA_REQUIRE_DATA=1` (CI
/// sets it) an absent folder is a failure, not a skip.
pub fn shared_data() -> Option<PathBuf> {
    let dir = root().join("../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("DINA_REQUIRE_DATA").is_some() {
        panic!("{} is absent and DINA_REQUIRE_DATA is set", dir.display());
    }
    eprintln!("SKIPPED: {} is absent; this test needs the shared data beside the repository", dir.display());
    None
}
