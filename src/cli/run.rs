//! `dina run`: the analogy of a demo on a target (RINA, then DINA for a hand), optionally
//! recorded. The flags become checked [`RunSettings`] once; [`execute`] runs the library
//! pipeline and reports.

use super::inputs;
use super::interrupted;
use super::outputs::Files;
use anyhow::{anyhow, bail, Context};
use clap::Args;
use dina::demo::{Demo, MeshSource, Object, BUILTIN_DEMO};
use dina::evaluate::{ScoreLevel, Scores};
use dina::geometry::{Matrix4, Vector3};
use dina::interface::cache::{default_folder, InterfaceCache};
use dina::mesh::load::DEFAULT_WELD_TOLERANCE;
use dina::mesh::write::write_mesh;
use dina::pipeline::report::Report;
use dina::pipeline::{Analogy, Options, Outcome};
use dina::recorder::bridge::{LossSample, RecordOptions};
use dina::recorder::session::Session;
use dina::recorder::Sink;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Demo file (TOML, see docs/commands.md). Omit it for the built-in demo (the built-in hand
    /// grasping a can).
    pub(super) demo: Option<PathBuf>,
    /// A library of demos instead of one: a folder (its .toml files) or a comma-separated list
    /// of demo files. The analogy runs from every demo on --target, and the results are ranked
    /// (see docs/hands.md); --output, --output-mesh and --record then hold the winner and the ranking.
    #[arg(long, conflicts_with = "demo")]
    pub(super) demos: Option<String>,
    /// With --demos: write every demo's result (its JSON and its final mesh) into this folder.
    #[arg(long, requires = "demos")]
    pub(super) output_all: Option<PathBuf>,
    /// Target mesh (.obj, .ply, .stl, .gltf, .glb) or `builtin:NAME`. Default with the built-in demo:
    /// builtin:slim_can, turned and moved away.
    #[arg(long)]
    pub(super) target: Option<String>,
    /// Target's world transform: 16 numbers, row-major, or a file holding them.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) target_transform: Option<String>,
    /// Write a Rerun recording (.rrd).
    #[arg(long)]
    pub(super) record: Option<PathBuf>,
    /// Stream live to a Rerun viewer started from PATH (with --record, both).
    #[arg(long)]
    pub(super) spawn: bool,
    /// Stream live to a Rerun viewer (or server) already running, at its gRPC URL, e.g.
    /// rerun+http://127.0.0.1:9876/proxy (what `rerun` prints when it starts).
    #[arg(long)]
    pub(super) connect: Option<String>,
    /// Write the result as JSON: the anchor's final world transform, every restart's loss terms,
    /// the chosen restart, the hand's final parameters, scores, timings.
    #[arg(long)]
    pub(super) output: Option<PathBuf>,
    /// Write the final anchor (posed and, for a hand, deformed), world coordinates (.obj, .ply).
    #[arg(long)]
    pub(super) output_mesh: Option<PathBuf>,
    /// Write the anchor where RINA put it, world coordinates (.obj, .ply).
    #[arg(long)]
    pub(super) output_mesh_rina: Option<PathBuf>,
    /// Write the target, world coordinates (.obj, .ply).
    #[arg(long)]
    pub(super) output_target: Option<PathBuf>,
    /// Score the results against the demo: none, fast (contact and penetration) or all (also
    /// the IBS difference).
    #[arg(long, default_value = "all")]
    pub(super) score: ScoreLevel,
    /// Compute the demo's interface (IBS and ITF) even when the interface cache holds it. The
    /// cache is the folder $DINA_CACHE_DIR (default ~/.cache/dina/interfaces); the result is
    /// the same either way.
    #[arg(long)]
    pub(super) no_cache: bool,
    /// The method's settings: `paper` runs it as the paper did (L_ITF over every ITF point, 10
    /// independent restarts, no screening, pruning or merging), overriding the demo file's;
    /// `ours` is dina's defaults.
    #[arg(long)]
    pub(super) preset: Option<dina::demo::preset::Preset>,
    /// The variant of the method, as `dina eval` names them (`dina`, `rina`, `contact`,
    /// `one_step@0.1`, `dina@dina.starts=3`, ...; see docs/commands.md).
    #[arg(long, default_value = "dina")]
    pub(super) variant: String,
    /// Vertices closer than this (mesh units) are merged when the demo's and the target's mesh
    /// files are loaded (default 1e-6; 0 merges only identical vertices).
    #[arg(long, allow_hyphen_values = true, value_parser = super::inputs::weld_tolerance)]
    pub(super) weld_tolerance: Option<f64>,
    /// Overrides the demo's seed.
    #[arg(long, allow_hyphen_values = true, value_parser = super::inputs::seed)]
    pub(super) seed: Option<u64>,
    /// Overrides the demo's rina.restarts (1 to 10000).
    #[arg(long)]
    pub(super) restarts: Option<usize>,
    /// Overrides the demo's rina.iterations (1 to 1000000).
    #[arg(long)]
    pub(super) iterations: Option<usize>,
    /// Record the IBS of the current interaction every K-th iteration of each restart and of
    /// DINA (0: never). Each costs about 10 ms against well under 1 ms for an optimiser
    /// iteration, and about 150 kB of recording, so the default is every 20th; it is computed
    /// off the optimiser's threads. At most 1000000.
    #[arg(long, default_value_t = 20)]
    pub(super) ibs_every: usize,
    /// Samples per object for the recorded per-iteration IBS (the demo's own IBS uses the demo's
    /// sample count), 50 to 10000000.
    #[arg(long, default_value_t = 1200)]
    pub(super) ibs_samples: usize,
    /// Record every K-th iteration of each restart and of DINA (the pose, ITF, deformed hand
    /// and losses), for long runs; 1 records every iteration. At most 1000000.
    #[arg(long, default_value_t = 1)]
    pub(super) record_every: usize,
}

/// Where the built-in target goes by default: turned 50 degrees and moved 30 cm, so that the
/// analogy has work to do.
fn default_target_transform() -> Matrix4<f64> {
    let axis = nalgebra::Unit::new_normalize(Vector3::new(1.0, 2.0, 0.5));
    nalgebra::Isometry3::from_parts(
        Vector3::new(0.3, 0.1, 0.05).into(),
        nalgebra::UnitQuaternion::from_axis_angle(&axis, 50f64.to_radians()),
    )
    .to_homogeneous()
}

/// The error a command ends with when interrupted (the binary exits with 130): where it stopped
/// and what it kept.
#[derive(Debug, thiserror::Error)]
#[error("interrupted{}; {what}", .step.map(|s| format!(" at step {s}")).unwrap_or_default())]
pub struct Interrupted {
    pub step: Option<i64>,
    pub what: String,
}

/// Where a run's results go.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    pub json: Option<PathBuf>,
    pub mesh: Option<PathBuf>,
    pub mesh_rina: Option<PathBuf>,
    pub target: Option<PathBuf>,
}

/// A run's checked settings: the demo with its overrides applied, the target, and where the
/// results and the recording go.
pub struct RunSettings {
    pub demo: Demo,
    /// `None` when a demo file was given without `--target` (an error once the demo's own
    /// meshes have been checked).
    pub target: Option<Object>,
    pub target_name: String,
    pub sinks: Vec<Sink>,
    pub record: RecordOptions,
    pub options: Options,
    pub outputs: Outputs,
    /// Where the demo's interface is kept between runs (`None`: computed every run).
    pub cache_folder: Option<PathBuf>,
}

/// `--preset`, `--seed`, `--restarts` and `--iterations` on top of a demo file's settings,
/// checked as the demo file's own (their bounds: [`dina::demo::limits`]).
pub(super) fn apply_method_flags(args: &RunArgs, demo: &mut Demo) -> anyhow::Result<()> {
    if let Some(preset) = args.preset {
        dina::demo::preset::apply(preset, demo);
    }
    if let Some(seed) = args.seed {
        demo.interface.seed = seed;
    }
    for (flag, value, key) in
        [("--restarts", args.restarts, "rina.restarts"), ("--iterations", args.iterations, "rina.iterations")]
    {
        let Some(n) = value else { continue };
        let mut set = demo.clone();
        match key {
            "rina.restarts" => set.rina.restarts = n,
            _ => set.rina.iterations = n,
        }
        dina::demo::limits::check(&set).map_err(|e| anyhow!("{flag} {n}: {e}"))?;
        *demo = set;
    }
    Ok(())
}

/// The pipeline's options from the flags (`dina run` and `dina run --demos` alike).
pub(super) fn options(args: &RunArgs, variant: dina::pipeline::Variant) -> Options {
    let mut options = Options { score: args.score, variant, ..Options::default() };
    options.weld_tolerance = args.weld_tolerance.unwrap_or(DEFAULT_WELD_TOLERANCE);
    options
}

/// Every output of `dina run` (one analogy or a library), to check against `files`' inputs.
pub(super) fn add_outputs(args: &RunArgs, files: &mut Files) {
    files
        .output("--output", args.output.as_deref())
        .mesh_output("--output-mesh", args.output_mesh.as_deref())
        .mesh_output("--output-mesh-rina", args.output_mesh_rina.as_deref())
        .mesh_output("--output-target", args.output_target.as_deref())
        .output("--record", args.record.as_deref());
}

/// The demo as `variant` runs it, checked before any work: its settings (a variant's setting
/// may not contradict a flag: `--restarts 5 --variant dina@rina.restarts=2`), and the memory
/// they need against what the machine has.
pub(super) fn check_as_run(args: &RunArgs, demo: &Demo, variant: &dina::pipeline::Variant) -> anyhow::Result<()> {
    for (flag, given, key) in [
        ("--restarts", args.restarts.is_some(), "rina.restarts"),
        ("--iterations", args.iterations.is_some(), "rina.iterations"),
    ] {
        anyhow::ensure!(
            !(given && variant.sets(key)),
            "{flag} and --variant {}: both set {key}; give it once",
            args.variant
        );
    }
    let mut run = demo.clone();
    variant.apply(&mut run).map_err(|e| anyhow!("--variant {}: {}: {e}", args.variant, demo.path.display()))?;
    inputs::check_settings_memory(&run)
}

impl RunSettings {
    /// The flags, checked.
    pub fn from_args(args: RunArgs) -> anyhow::Result<Self> {
        let most = dina::demo::limits::MAX_ITERATIONS;
        for (flag, every, least) in [("--record-every", args.record_every, 1), ("--ibs-every", args.ibs_every, 0)] {
            anyhow::ensure!(
                (least..=most).contains(&every),
                "{flag} {every}: must be from {least} to {most} (the most iterations a run has)"
            );
        }
        if let Some(problem) = dina::demo::limits::samples_problem(args.ibs_samples).filter(|_| args.ibs_every > 0) {
            bail!("--ibs-samples {}: the recorded IBS: {problem} (or --ibs-every 0 for none)", args.ibs_samples);
        }
        let mut demo = match &args.demo {
            Some(path) => Demo::load(path)?,
            None => Demo::parse(BUILTIN_DEMO, Path::new("builtin:demo"))?,
        };
        apply_method_flags(&args, &mut demo)?;
        let variant = dina::pipeline::variant(&args.variant).map_err(|e| anyhow!("--variant: {e}"))?;
        check_as_run(&args, &demo, &variant)?;
        let options = options(&args, variant);
        let target = match (&args.target, &args.demo) {
            (Some(t), _) => {
                Some((t.clone(), inputs::transform("--target-transform", args.target_transform.as_deref())?))
            }
            (None, None) => Some((
                "builtin:slim_can".to_string(),
                match &args.target_transform {
                    Some(_) => inputs::transform("--target-transform", args.target_transform.as_deref())?,
                    None => default_target_transform(),
                },
            )),
            (None, Some(_)) => None,
        };
        let (target, target_name) = match target {
            Some((name, transform)) => {
                // The target is an object like the demo's, named on the command line.
                let mesh = MeshSource::parse(&name, Path::new("")).map_err(|e| anyhow!("--target: {e}"))?;
                (Some(Object { mesh, transform }), name)
            }
            None => (None, String::new()),
        };
        let mut files = Files::default();
        files.demo(&demo).transform("--target-transform", args.target_transform.as_deref());
        if let Some(t) = &target {
            files.object("--target", t);
        }
        add_outputs(&args, &mut files);
        files.check()?;
        if let Some(url) = &args.connect {
            dina::recorder::check_viewer_url(url)?;
        }
        let outputs = Outputs {
            json: args.output,
            mesh: args.output_mesh,
            mesh_rina: args.output_mesh_rina,
            target: args.output_target,
        };
        let mut sinks = Vec::new();
        if let Some(p) = args.record {
            sinks.push(Sink::File(p));
        }
        if args.spawn {
            sinks.push(Sink::Viewer);
        }
        if let Some(url) = args.connect {
            sinks.push(Sink::Connect(url));
        }
        Ok(Self {
            demo,
            target,
            target_name,
            sinks,
            record: RecordOptions {
                ibs_every: args.ibs_every,
                ibs_samples: args.ibs_samples,
                record_every: args.record_every,
            },
            options,
            outputs,
            cache_folder: if args.no_cache { None } else { default_folder() },
        })
    }

    /// A run made by another command (replay, eval): recorded to `record` when given, with the
    /// default recording options.
    pub fn of(demo: Demo, target: Object, target_name: String, record: Option<PathBuf>) -> Self {
        Self {
            demo,
            target: Some(target),
            target_name,
            sinks: record.into_iter().map(Sink::File).collect(),
            record: RecordOptions::default(),
            options: Options::default(),
            outputs: Outputs::default(),
            cache_folder: default_folder(),
        }
    }
}

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    if args.demos.is_some() {
        return super::library::run(args);
    }
    execute(&RunSettings::from_args(args)?).map(|_| ())
}

/// Runs the analogy; returns every loss value in the order and with the entity paths and steps
/// the recording uses.
pub fn execute(settings: &RunSettings) -> anyhow::Result<Vec<LossSample>> {
    let t0 = Instant::now();
    let demo = &settings.demo;
    let Some(target) = &settings.target else {
        // The demo's own meshes are checked first: their errors are the more useful news.
        demo.anchor
            .load(settings.options.weld_tolerance)
            .with_context(|| format!("{}: anchor", demo.path.display()))?;
        demo.source
            .mesh(settings.options.weld_tolerance)
            .with_context(|| format!("{}: source", demo.path.display()))?;
        bail!("--target: give the target mesh (a file, or builtin:NAME) for this demo")
    };
    let cache = InterfaceCache::new(1).with_folder_if(settings.cache_folder.clone()).with_stop(interrupted().clone());
    let analogy = prepare(settings, target, &cache)?;
    // The settings as run: the variant's applied.
    eprintln!(
        "RINA: {} restarts x {} iterations; ITF {} points ({} used), demo IBS {:.0} ms{}",
        analogy.demo.rina.restarts,
        analogy.demo.rina.iterations,
        analogy.setup.demo.itf.len(),
        analogy.setup.itf_points().0.len(),
        analogy.timings.itf,
        if cache.counts().1 > 0 { " (from the interface cache)" } else { "" }
    );
    let session = Session {
        target,
        target_name: &settings.target_name,
        sinks: &settings.sinks,
        record: settings.record,
        pool: None,
    };
    let (finished, losses) = dina::recorder::session::run(&analogy, &session, interrupted(), t0)?;
    for w in &finished.outcome.warnings {
        eprintln!("warning: {w}");
    }
    print_report(&finished.report);
    write_outputs(settings, &analogy, &finished.outcome, &finished.report_json)?;
    for sink in &settings.sinks {
        if let Sink::File(p) = sink {
            say!("recording: {}", p.display());
        }
    }
    match finished.interrupted_at {
        Some(step) => {
            let what = match (&settings.sinks.is_empty(), &settings.outputs.json) {
                (true, None) => "the results reached so far are printed above".to_string(),
                _ => "the recording and outputs hold everything up to there".to_string(),
            };
            Err(Interrupted { step: Some(step), what }.into())
        }
        None => Ok(losses),
    }
}

/// The demo and the target, prepared by the library pipeline; large files are announced first,
/// and an interrupted IBS is an interruption, not an error.
fn prepare(settings: &RunSettings, target: &Object, cache: &InterfaceCache) -> anyhow::Result<Analogy> {
    let demo = &settings.demo;
    let anchor_mesh = match &demo.anchor {
        dina::demo::Anchor::Rigid(a) => Some(&a.mesh),
        dina::demo::Anchor::Hand(_) => None,
    };
    for (role, mesh) in [("anchor", anchor_mesh), ("source", Some(&demo.source.mesh)), ("target", Some(&target.mesh))] {
        if let Some(MeshSource::File(p)) = mesh {
            inputs::announce_large(role, p);
        }
    }
    let analogy = match Analogy::prepare(demo, target, &settings.options, cache) {
        Err(dina::pipeline::PipelineError::Interface(dina::interface::IbsError::Stopped)) => {
            let what = "it stopped while building the demo's IBS; nothing was written".into();
            return Err(Interrupted { step: None, what }.into());
        }
        other => other?,
    };
    for w in analogy.warnings.iter().cloned().chain(cache.warnings()) {
        eprintln!("warning: {w}");
    }
    Ok(analogy)
}

/// The JSON report and the result meshes, where the flags asked for them.
fn write_outputs(settings: &RunSettings, analogy: &Analogy, outcome: &Outcome, json: &str) -> anyhow::Result<()> {
    let o = &settings.outputs;
    if let Some(path) = &o.json {
        std::fs::write(path, json).with_context(|| format!("{}: cannot write the output", path.display()))?;
        say!("output: {}", path.display());
    }
    let comment =
        format!("dina {}: {} on {}", env!("CARGO_PKG_VERSION"), settings.demo.path.display(), settings.target_name);
    // Each mesh is made only when asked for.
    if let Some(path) = &o.mesh {
        write_mesh(path, &analogy.final_mesh(outcome), &format!("{comment}: the final anchor (world)"))?;
        say!("mesh: {}", path.display());
    }
    if let Some(path) = &o.mesh_rina {
        write_mesh(path, &analogy.rina_mesh(outcome.rigid_pose()), &format!("{comment}: RINA's anchor (world)"))?;
        say!("RINA mesh: {}", path.display());
    }
    if let Some(path) = &o.target {
        write_mesh(path, &analogy.setup.target, &format!("{comment}: the target (world)"))?;
        say!("target mesh: {}", path.display());
    }
    Ok(())
}

pub(super) fn print_report(report: &Report) {
    say!("# dina run\n- demo: {}\n- target: {}", report.demo, report.target);
    for r in &report.restarts {
        if r.never_ran() {
            say!("- restart {}: never ran (interrupted)", r.restart);
            continue;
        }
        say!(
            "- restart {}: total {:.5} (L_ITF {:.5}, L_PEN {:.5}) after {} iterations ({:?}){}",
            r.restart,
            r.terms.total,
            r.terms.itf,
            r.terms.pen,
            r.iterations,
            r.stopped,
            if r.restart == report.chosen_restart { "  <- chosen" } else { "" }
        );
    }
    say!("- anchor world transform (row-major): {:?}", report.anchor_transform);
    if let Some(d) = &report.dina {
        say!(
            "- DINA: total {:.5} -> {:.5} (L_ITF {:.5} -> {:.5}, L_PEN {:.5} -> {:.5}) after {} iterations",
            d.result.start_terms.total,
            d.result.terms.total,
            d.result.start_terms.itf,
            d.result.terms.itf,
            d.result.start_terms.pen,
            d.result.terms.pen,
            d.result.iterations
        );
        say!("- hand world transform (row-major): {:?}", d.hand_transform);
    }
    let show = |name: &str, s: &Scores| {
        let ibs = match (s.ibs_difference, s.ibs_zhao) {
            (Some(d), Some(z)) => format!("{d:.4} (as in Zhao et al. 2014: {z:.4})"),
            (Some(d), None) => format!("{d:.4}"),
            _ => "not computed".to_string(),
        };
        let or_undefined = |x: Option<f64>| x.map_or("undefined".to_string(), |x| format!("{x:.3}"));
        say!(
            "- {name} vs the demo: contact F1 {} (precision {}, recall {}), penetration {:.2} cm^3 (|dV| {:.2}), IBS difference {ibs}",
            or_undefined(s.f1),
            or_undefined(s.precision),
            or_undefined(s.recall),
            s.penetration_cm3,
            s.dv_cm3,
        )
    };
    if let Some(s) = &report.scores.rina {
        show("RINA", s);
    }
    if let Some(s) = &report.scores.dina {
        show("DINA", s);
    }
    let t = &report.timings_ms;
    say!(
        "- timings: load {:.0} ms, ITF {:.0} ms, RINA {:.0} ms, DINA {:.0} ms, score {:.0} ms, total {:.0} ms",
        t.phases.load,
        t.phases.itf,
        t.phases.rina,
        t.phases.dina,
        t.phases.score,
        t.total
    );
}
