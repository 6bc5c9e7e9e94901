//! `dina run DEMO --target MESH`: one analogy, optionally recorded. The flags become checked
//! [`RunSettings`] once; [`execute`] runs the library pipeline and reports.

use super::flags::RunArgs;
use super::print::print_report;
use crate::cli::inputs;
use crate::cli::{interrupted, Interrupted};
use anyhow::{anyhow, bail, Context};
use dina::demo::{Demo, MeshSource, Object, BUILTIN_DEMO};
use dina::outputs::Files;

use dina::geometry::{Matrix4, Vector3};
use dina::interface::cache::{default_folder, InterfaceCache};

use dina::mesh::write::write_mesh;

use dina::pipeline::{Analogy, Options, Outcome};
use dina::recorder::bridge::{LossSample, RecordOptions};
use dina::recorder::session::Session;
use dina::recorder::Sink;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Whether the demo's meshes (its hand too, unless built in) or the target come from files,
/// which `--weld-tolerance` applies to.
fn has_mesh_file(demo: &Demo, target: Option<&Object>) -> bool {
    let file = |o: &Object| !matches!(o.mesh, MeshSource::Builtin(_));
    let anchor = match &demo.anchor {
        dina::demo::Anchor::Rigid(o) => file(o),
        dina::demo::Anchor::Hand(h) => !matches!(h.hand, dina::demo::HandSource::Builtin),
    };
    anchor || file(&demo.source) || target.is_some_and(file)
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

impl RunSettings {
    /// The flags, checked.
    pub fn from_args(args: RunArgs) -> anyhow::Result<Self> {
        let most = dina::demo::limits::MAX_ITERATIONS;
        for (flag, every, least) in [
            ("--record-every", args.recording.record_every, 1),
            ("--ibs-every", args.recording.ibs_every, 0),
            ("--forces-every", args.recording.forces_every, 0),
        ] {
            anyhow::ensure!(
                (least..=most).contains(&every),
                "{flag} {every}: must be from {least} to {most} (the most iterations a run has)"
            );
        }
        let opens_on_landscape = args.recording.open_on == super::flags::OpenOn::Landscape;
        let landscape = match args.recording.landscape {
            // The view asked for is recorded; a bare --landscape takes the usual samples.
            None if opens_on_landscape => dina::recorder::bridge::LANDSCAPE_SAMPLES,
            None => 0,
            Some(None) => dina::recorder::bridge::LANDSCAPE_SAMPLES,
            Some(Some(0)) if opens_on_landscape => {
                bail!("--open-on landscape with --landscape 0: there would be no landscape to open on")
            }
            Some(Some(n)) => n,
        };
        anyhow::ensure!(
            landscape == 0 || (3..=101).contains(&landscape),
            "--landscape {landscape}: must be 0 (none) or from 3 to 101 samples per side"
        );
        if let Some(problem) = dina::demo::limits::samples_problem(args.recording.ibs_samples) {
            bail!("--ibs-samples {}: the recorded IBS: {problem}", args.recording.ibs_samples);
        }
        let mut demo = match &args.demo {
            Some(path) => Demo::load(path)?,
            None => Demo::parse(BUILTIN_DEMO, Path::new("builtin:demo"))?,
        };
        args.method.apply(&mut demo)?;
        let variant = dina::pipeline::variant(&args.method.variant).map_err(|e| anyhow!("--variant: {e}"))?;
        args.method.check_as_run(&demo, &variant)?;
        let options = args.method.options(variant);
        let target = match (&args.target.target, &args.demo) {
            (Some(t), _) => {
                Some((t.clone(), inputs::transform("--target-transform", args.target.target_transform.as_deref())?))
            }
            (None, None) => Some((
                "builtin:slim_can".to_string(),
                match &args.target.target_transform {
                    Some(_) => inputs::transform("--target-transform", args.target.target_transform.as_deref())?,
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
        if args.method.weld_tolerance.is_some() && !has_mesh_file(&demo, target.as_ref()) {
            bail!("--weld-tolerance applies to mesh files; the demo and the target name none (give a demo or a --target with a mesh file)");
        }
        let mut files = Files::default();
        files.demo(&demo).transform("--target-transform", args.target.target_transform.as_deref());
        if let Some(t) = &target {
            files.object("--target", t);
        }
        args.add_outputs(&mut files);
        files.check()?;
        if let Some(url) = &args.recording.connect {
            dina::recorder::check_viewer_url(url)?;
        }
        let outputs = Outputs {
            json: args.outputs.output,
            mesh: args.outputs.output_mesh,
            mesh_rina: args.outputs.output_mesh_rina,
            target: args.outputs.output_target,
        };
        let mut sinks = Vec::new();
        if let Some(p) = args.recording.record {
            sinks.push(Sink::File(p));
        }
        if args.recording.spawn {
            sinks.push(Sink::Viewer);
        }
        if let Some(url) = args.recording.connect {
            sinks.push(Sink::Connect(url));
        }
        Ok(Self {
            demo,
            target,
            target_name,
            sinks,
            record: RecordOptions {
                ibs_every: args.recording.ibs_every,
                ibs_samples: args.recording.ibs_samples,
                record_every: args.recording.record_every,
                forces_every: args.recording.forces_every,
                landscape,
                first_view: args.recording.open_on.into(),
            },
            options,
            outputs,
            cache_folder: if args.method.no_cache { None } else { default_folder() },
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
    print_report(&finished.report, analogy.options.variant.articulated_name());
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
        Err(dina::pipeline::PipelineError::Stopped) => {
            let what = "it stopped while preparing the target; nothing was written".into();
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
