//! Records the git commit dina was built from (for the provenance written into recordings).
fn main() {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=DINA_GIT_COMMIT={commit}");
    println!("cargo:rerun-if-changed=build.rs");
    // The files that say which commit HEAD is: `.git/HEAD` and `.git/refs` in a clone; in a git
    // worktree (where `.git` is a file) its own HEAD and the main clone's refs. Only paths that
    // exist: cargo rebuilds the crate at every command for one that does not.
    let mut watched = Vec::new();
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        watched.push(std::path::Path::new(&dir).join("HEAD"));
    }
    if let Some(common) = git(&["rev-parse", "--git-common-dir"]) {
        watched.push(std::path::Path::new(&common).join("refs"));
        watched.push(std::path::Path::new(&common).join("packed-refs"));
    }
    for path in watched.iter().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", path.display());
    }
}
