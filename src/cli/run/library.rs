//! `dina run --demos DIR_OR_LIST --target MESH`: the analogy from every demo of a library on one
//! target, ranked ([`dina::pipeline::library`]); the winner's result is written as `dina run`
//! writes one, with the ranking beside it.

use super::flags::RunArgs;
use super::print::print_report;
use crate::cli::{interrupted, Interrupted};
use anyhow::{anyhow, bail, Context};
use dina::demo::{Demo, MeshSource, Object};
use dina::interface::cache::{default_folder, InterfaceCache};
use dina::mesh::write::write_mesh;
use dina::pipeline::library::{demo_files, run_library_listed, target_mesh, Library, Listed};
use dina::pipeline::report::Report;
use dina::recorder::bridge::{demo_name, library_messages, library_ranking_markdown};
use dina::recorder::{Layout, Recorder, Sink};
use std::path::{Path, PathBuf};

/// An observer that only stops on Ctrl-C.
struct StopOnInterrupt;
impl dina::optimise::Observer for StopOnInterrupt {
    fn should_stop(&self) -> bool {
        interrupted().is_cancelled()
    }
    fn wants_iterations(&self) -> bool {
        false
    }
}

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let spec = args.demos.as_deref().unwrap_or_default();
    // Every demo file is read and checked before any work starts. One that cannot be read is a
    // failed demo (ranked last with its error, as one whose mesh is missing); a flag that does
    // not apply fails the run.
    let mut demos: Vec<Listed> = Vec::new();
    for f in demo_files(spec).map_err(|e| anyhow!(e))? {
        match Demo::load(&f) {
            Ok(mut demo) => {
                args.method.apply(&mut demo)?;
                demos.push(Ok(demo));
            }
            Err(e) => {
                eprintln!("warning: {e} (this demo is ranked last)");
                demos.push(Err((f, e.to_string())));
            }
        }
    }
    anyhow::ensure!(demos.iter().any(|d| d.is_ok()), "--demos {spec}: no demo file could be read (their errors above)");
    let name = args
        .target
        .target
        .clone()
        .ok_or_else(|| anyhow!("--demos needs --target: the mesh to find the best analogy on"))?;
    let transform = crate::cli::inputs::transform("--target-transform", args.target.target_transform.as_deref())?;
    let mesh = MeshSource::parse(&name, Path::new("")).map_err(|e| anyhow!("--target: {e}"))?;
    check_files(&args, &demos, &mesh)?;
    if let Some(dir) = &args.output_all {
        std::fs::create_dir_all(dir).with_context(|| format!("--output-all {}: cannot create", dir.display()))?;
    }
    let variant = dina::pipeline::variant(&args.method.variant).map_err(|e| anyhow!("--variant: {e}"))?;
    for demo in demos.iter().flatten() {
        args.method.check_as_run(demo, &variant)?;
    }
    let options = args.method.options(variant);
    let (target, warnings) = target_mesh(&Object { mesh, transform }, options.weld_tolerance)?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    let folder = default_folder().filter(|_| !args.method.no_cache);
    let cache = InterfaceCache::new(demos.len()).with_folder_if(folder).with_stop(interrupted().clone());
    // Opened before the work, so that an unwritable path is refused before it.
    let recorder = match &args.recording.record {
        Some(path) => Some(Recorder::start(&[Sink::File(path.clone())], "dina", Layout::Library, 64 << 20)?),
        None => None,
    };
    eprintln!("dina run --demos: {} demos on {name}", demos.len());
    let progress = indicatif::ProgressBar::new(demos.len() as u64).with_style(
        indicatif::ProgressStyle::with_template("library {bar:40} {pos}/{len} demos, {eta} left")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let library = run_library_listed(&demos, &target, &options, &cache, &StopOnInterrupt, &|_| progress.inc(1));
    progress.finish_and_clear();
    let interrupted = interrupted().is_cancelled();
    say!("{}", library_ranking_markdown(&library));
    // Entries are in the demos' order; an unreadable file's error was printed before the work.
    for (e, _) in library.entries.iter().zip(&demos).filter(|(_, d)| d.is_ok()) {
        match &e.result {
            Ok((analogy, outcome)) => {
                for w in analogy.warnings.iter().chain(&outcome.warnings) {
                    eprintln!("warning: {w}");
                }
            }
            Err(error) => eprintln!("warning: {}: {error}", e.path.display()),
        }
    }
    for w in cache.warnings() {
        eprintln!("warning: {w}");
    }
    let total_ms = t0.elapsed().as_secs_f64() * 1000.0;
    write_outputs(&args, &library, &name, interrupted, total_ms)?;
    if let (Some(r), Some(path)) = (recorder, &args.recording.record) {
        r.send(library_messages(&library, &target));
        r.finish()?;
        say!("recording: {}", path.display());
    }
    if interrupted {
        return Err(Interrupted {
            step: None,
            what: "the ranking above and the outputs hold the results reached until then".into(),
        }
        .into());
    }
    match library.winner() {
        Some(_) => Ok(()),
        None => bail!("every demo of the library failed (their errors above)"),
    }
}

/// The outputs against every input (the demo files and the files they name, the target) and
/// each other, before the work. `--output-all` may write `RANK_NAME.json` and `.obj` for any
/// rank of any demo.
fn check_files(args: &RunArgs, demos: &[Listed], target: &MeshSource) -> anyhow::Result<()> {
    let mut files = dina::outputs::Files::default();
    for listed in demos {
        match listed {
            Ok(demo) => files.demo(demo),
            Err((path, _)) => files.input("--demos", path),
        };
    }
    files
        .object("--target", &Object { mesh: target.clone(), transform: dina::geometry::Matrix4::identity() })
        .transform("--target-transform", args.target.target_transform.as_deref());
    args.add_outputs(&mut files);
    if let Some(dir) = &args.output_all {
        let names = (1..=demos.len()).flat_map(|rank| {
            // Named as write_outputs names them.
            demos.iter().flat_map(move |d| {
                let path = match d {
                    Ok(demo) => &demo.path,
                    Err((path, _)) => path,
                };
                let stem = PathBuf::from(format!("{rank:02}_{}", demo_name(path)));
                ["json", "obj"].map(|x| stem.with_extension(x).display().to_string())
            })
        });
        files.folder_output("--output-all", dir, names)?;
    }
    files.check()
}

/// The ranking as JSON (each demo's score, its final scores and its error), then the winner's
/// outputs, as `dina run` writes them.
fn write_outputs(
    args: &RunArgs,
    library: &Library,
    target: &str,
    interrupted: bool,
    total_ms: f64,
) -> anyhow::Result<()> {
    let ranking: Vec<serde_json::Value> = library
        .ranking
        .iter()
        .enumerate()
        .map(|(rank, &k)| {
            let e = &library.entries[k];
            serde_json::json!({
                "rank": rank + 1,
                "demo": e.path.display().to_string(),
                "score_mm": e.score.map(|s| s * 1000.0),
                "scores": e.result.as_ref().ok().and_then(|(_, o)| o.final_scores().copied()),
                "error": e.result.as_ref().err().map(|e| e.to_string()),
            })
        })
        .collect();
    let winner = library.winner();
    if let Some(dir) = &args.output_all {
        for (rank, &k) in library.ranking.iter().enumerate() {
            let e = &library.entries[k];
            let Ok((analogy, outcome)) = &e.result else { continue };
            let stem = dir.join(format!("{:02}_{}", rank + 1, demo_name(&e.path)));
            let report = Report::new(analogy, outcome, target, interrupted, total_ms);
            std::fs::write(stem.with_extension("json"), report.to_json())
                .with_context(|| format!("{}: cannot write", stem.with_extension("json").display()))?;
            let comment = format!("dina {}: {} on {target}", env!("CARGO_PKG_VERSION"), e.path.display());
            write_mesh(&stem.with_extension("obj"), &analogy.final_mesh(outcome), &comment)?;
        }
        say!("every demo's result: {}", dir.display());
    }
    let Some(w) = winner else { return Ok(()) };
    let Ok((analogy, outcome)) = &w.result else { return Ok(()) };
    let report = Report::new(analogy, outcome, target, interrupted, total_ms);
    print_report(&report, analogy.options.variant.articulated_name());
    if let Some(path) = &args.outputs.output {
        let json = serde_json::json!({
            "target": target,
            "winner": w.path.display().to_string(),
            "score": "the final objective per ITF point of L_ITF, mm (lower is better)",
            "ranking": ranking,
            "result": serde_json::from_str::<serde_json::Value>(&report.to_json())?,
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("{}: cannot write the output", path.display()))?;
        say!("output: {}", path.display());
    }
    let comment =
        format!("dina {}: {} on {target} (the library's winner)", env!("CARGO_PKG_VERSION"), w.path.display());
    if let Some(path) = &args.outputs.output_mesh {
        write_mesh(path, &analogy.final_mesh(outcome), &format!("{comment}: the final anchor (world)"))?;
        say!("mesh: {}", path.display());
    }
    if let Some(path) = &args.outputs.output_mesh_rina {
        write_mesh(path, &analogy.rina_mesh(outcome.rigid_pose()), &format!("{comment}: RINA's anchor (world)"))?;
    }
    if let Some(path) = &args.outputs.output_target {
        write_mesh(path, &analogy.setup.target, &format!("{comment}: the target (world)"))?;
    }
    Ok(())
}
