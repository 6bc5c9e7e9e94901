//! `dina run`: RINA on a target, from a demo file (or the built-in demo), optionally recorded.

use super::inputs;
use super::INTERRUPTED;
use anyhow::{anyhow, bail, Context};
use clap::Args;
use crossbeam::channel::{bounded, Receiver, Sender};
use dina::analogy::{evenly_strided, evenly_strided_indices, AnalogySetup, HandSetup};
use dina::builtin;
use dina::demo::{Demo, MeshSource, Object, BUILTIN_DEMO};
use dina::geometry::pose::RigidPose;
use dina::geometry::{Matrix4, Vector3};
use dina::interface::{compute_ibs, InterfaceSettings};
use dina::mesh::load::DEFAULT_WELD_TOLERANCE;
use dina::mesh::Mesh;
use dina::objective::articulated::{on_surface, HandPose};
use dina::optimise::dina::{run_dina, DinaObserver, DinaResult, DinaSnapshot};
use dina::optimise::rina::{run_rina, Observer, RestartResult, RinaResult, Snapshot};
use dina::recorder::{scene::RinaView, Layout, Level, Recorder, Sink};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI64, Ordering};
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Demo file (TOML, see the README). Omit it for the built-in demo (the built-in hand
    /// grasping a can).
    demo: Option<PathBuf>,
    /// Target mesh (.obj, .ply, .stl) or `builtin:NAME`. Default with the built-in demo:
    /// builtin:slim_can, turned and moved away.
    #[arg(long)]
    target: Option<String>,
    /// Target's world transform: 16 numbers, row-major, or a file holding them.
    #[arg(long, allow_hyphen_values = true)]
    target_transform: Option<String>,
    /// Write a Rerun recording (.rrd).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Stream live to a Rerun viewer started from PATH (with --record, both).
    #[arg(long)]
    spawn: bool,
    /// Write the result as JSON: the anchor's final world transform, every restart's loss terms,
    /// the chosen restart, timings.
    #[arg(long)]
    output: Option<PathBuf>,
    /// Overrides the demo's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Overrides the demo's rina.restarts.
    #[arg(long)]
    restarts: Option<usize>,
    /// Overrides the demo's rina.iterations.
    #[arg(long)]
    iterations: Option<usize>,
    /// Record the IBS of the current interaction every K-th iteration of each restart and of
    /// DINA (0: never). Each costs about 10 ms against well under 1 ms for an optimiser
    /// iteration, and about 150 kB of recording, so the default is every 20th; it is computed
    /// off the optimiser's threads.
    #[arg(long, default_value_t = 20)]
    ibs_every: usize,
    /// Samples per object for the recorded per-iteration IBS (the demo's own IBS uses the demo's
    /// sample count).
    #[arg(long, default_value_t = 1200)]
    ibs_samples: usize,
    /// Record every K-th iteration of each restart and of DINA (the pose, ITF, deformed hand
    /// and losses), for long runs; 1 records every iteration.
    #[arg(long, default_value_t = 1)]
    record_every: usize,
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

fn mesh_of(role: &str, object: &Object) -> anyhow::Result<Mesh> {
    match &object.mesh {
        MeshSource::Builtin(name) => Ok(builtin::by_name(name)
            .ok_or_else(|| anyhow!("{role}: no built-in '{name}'"))?
            .transformed(&object.transform)),
        MeshSource::File(path) => inputs::mesh(role, path, &object.transform, DEFAULT_WELD_TOLERANCE),
    }
}

enum Event {
    Begin(usize, RigidPose),
    Iteration(Snapshot),
    End(RestartResult),
    Dina(DinaSnapshot),
}

/// The error a run ends with when interrupted (the binary exits with 130).
#[derive(Debug, thiserror::Error)]
#[error("interrupted at step {step}; the recording and outputs hold everything up to there")]
pub struct Interrupted {
    pub step: i64,
}

/// Forwards the optimiser's progress to the main thread; the bounded channel makes the optimiser
/// wait when the recorder is behind (nothing is dropped).
struct Forward {
    tx: Sender<Event>,
    /// The recorder's failure (a full disk): the work stops rather than go on for nothing.
    recorder_failure: Option<std::sync::Arc<std::sync::Mutex<Option<String>>>>,
}

impl Forward {
    fn stop(&self) -> bool {
        INTERRUPTED.load(Ordering::Relaxed)
            || self.recorder_failure.as_ref().is_some_and(|f| f.lock().map(|f| f.is_some()).unwrap_or(true))
    }
}

impl Observer for Forward {
    fn should_stop(&self) -> bool {
        self.stop()
    }
    fn restart_begins(&self, restart: usize, pose: &RigidPose) {
        let _ = self.tx.send(Event::Begin(restart, *pose));
    }
    fn iteration(&self, snapshot: Snapshot) {
        let _ = self.tx.send(Event::Iteration(snapshot));
    }
    fn restart_ends(&self, result: &RestartResult) {
        let _ = self.tx.send(Event::End(result.clone()));
    }
}

impl DinaObserver for Forward {
    fn should_stop(&self) -> bool {
        self.stop()
    }
    fn iteration(&self, snapshot: DinaSnapshot) {
        let _ = self.tx.send(Event::Dina(snapshot));
    }
}

#[derive(Serialize)]
struct Output {
    dina_version: &'static str,
    demo: String,
    target: String,
    seed: u64,
    /// The anchor's final world transform (row-major 4x4): the demo anchor's transform composed
    /// with the rigid analogy T.
    anchor_transform: [[f64; 4]; 4],
    /// T itself: the rigid map applied to the anchor as placed in the demo.
    rigid_transform: [[f64; 4]; 4],
    chosen_restart: usize,
    restarts: Vec<RestartResult>,
    /// The deformable step (hand anchors): its loss terms before and after, the joint angles.
    #[serde(skip_serializing_if = "Option::is_none")]
    dina: Option<DinaOutput>,
    /// The paper's metrics (section 4.1) of RINA's result and of DINA's, against the demo.
    scores: ScoresOutput,
    timings_ms: Timings,
}

#[derive(Serialize)]
struct ScoresOutput {
    rina: dina::evaluate::Scores,
    #[serde(skip_serializing_if = "Option::is_none")]
    dina: Option<dina::evaluate::Scores>,
}

#[derive(Serialize)]
struct DinaOutput {
    #[serde(flatten)]
    result: DinaResult,
    /// The hand model's final world placement (row-major 4x4): T composed with the demo's.
    hand_transform: [[f64; 4]; 4],
    /// Final joint angles, degrees, by dof name (a MANO hand's PCA coefficients as they are).
    pose_degrees: std::collections::BTreeMap<String, f64>,
}

#[derive(Serialize, Default)]
struct Timings {
    load: f64,
    itf: f64,
    rina: f64,
    dina: f64,
    /// The metrics of `scores`.
    score: f64,
    total: f64,
}

fn rows(m: &Matrix4<f64>) -> [[f64; 4]; 4] {
    [0, 1, 2, 3].map(|r| [0, 1, 2, 3].map(|c| m[(r, c)]))
}

impl RunArgs {
    /// The default flags for runs made by other commands (replay, eval): no demo file or target
    /// (the caller prepares them), recording to `record` when given, the IBS only when recording.
    pub fn defaults(record: Option<PathBuf>) -> Self {
        Self {
            demo: None,
            target: None,
            target_transform: None,
            ibs_every: if record.is_some() { 20 } else { 0 },
            record,
            spawn: false,
            output: None,
            seed: None,
            restarts: None,
            iterations: None,
            ibs_samples: 1200,
            record_every: 1,
        }
    }
}

/// What a run works on: the demo with its overrides applied, and the target.
pub struct Prepared {
    pub demo: Demo,
    /// `None` when a demo file was given without `--target` (an error once the demo's own
    /// meshes have been checked).
    pub target: Option<Object>,
    pub target_name: String,
}

/// One loss value as recorded: entity, step, value.
pub type LossSample = (String, i64, f64);

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let prepared = prepare(&args)?;
    execute(&args, prepared).map(|_| ())
}

/// The demo (a file or the built-in one, with `--seed`, `--restarts`, `--iterations` applied) and
/// the target (`--target`, `--target-transform`).
pub fn prepare(args: &RunArgs) -> anyhow::Result<Prepared> {
    anyhow::ensure!(args.record_every >= 1, "--record-every must be at least 1");
    let mut demo = match &args.demo {
        Some(path) => Demo::load(path)?,
        None => Demo::parse(BUILTIN_DEMO, Path::new("builtin:demo"))?,
    };
    if let Some(seed) = args.seed {
        demo.interface.seed = seed;
    }
    if let Some(r) = args.restarts {
        anyhow::ensure!(r >= 1, "--restarts must be at least 1");
        demo.rina.restarts = r;
    }
    if let Some(i) = args.iterations {
        anyhow::ensure!(i >= 1, "--iterations must be at least 1");
        demo.rina.iterations = i;
    }
    let (target_name, target_transform) = match (&args.target, &args.demo) {
        (Some(t), _) => (t.clone(), inputs::transform("--target-transform", args.target_transform.as_deref())?),
        (None, None) => (
            "builtin:slim_can".to_string(),
            match &args.target_transform {
                Some(_) => inputs::transform("--target-transform", args.target_transform.as_deref())?,
                None => default_target_transform(),
            },
        ),
        (None, Some(_)) => return Ok(Prepared { demo, target: None, target_name: String::new() }),
    };
    // The target is an object like the demo's, named on the command line.
    let target = Object {
        mesh: MeshSource::parse(&target_name, Path::new("")).map_err(|e| anyhow!("--target: {e}"))?,
        transform: target_transform,
    };
    Ok(Prepared { demo, target: Some(target), target_name })
}

/// Runs RINA (and DINA for a hand) on prepared inputs; returns every loss value in the order
/// and with the entity paths and steps the recording uses.
pub fn execute(args: &RunArgs, prepared: Prepared) -> anyhow::Result<Vec<LossSample>> {
    let t0 = Instant::now();
    let Prepared { demo, target: target_object, target_name } = prepared;
    let loaded =
        demo.anchor.load(DEFAULT_WELD_TOLERANCE).with_context(|| format!("{}: anchor", demo.path.display()))?;
    for w in &loaded.warnings {
        eprintln!("warning: {}: {w}", demo.anchor.name());
    }
    let (anchor, hand) = (loaded.mesh, loaded.hand);
    let source = mesh_of("source", &demo.source).with_context(|| format!("{}: source", demo.path.display()))?;
    let Some(target_object) = target_object else {
        bail!("--target: give the target mesh (a file, or builtin:NAME) for this demo")
    };
    let target_transform = target_object.transform;
    let target = mesh_of("target", &target_object)?;
    let load_time = t0.elapsed();

    // Sinks first, so that an unwritable path or a missing viewer fails before the work.
    let mut sinks = Vec::new();
    if let Some(p) = &args.record {
        sinks.push(Sink::File(p.clone()));
    }
    if args.spawn {
        sinks.push(Sink::Viewer);
    }
    let recorder = if sinks.is_empty() { None } else { Some(Recorder::start(&sinks, "dina", Layout::Analogy)?) };

    let t1 = Instant::now();
    let interface = InterfaceSettings {
        anchor_samples: demo.interface.samples,
        source_samples: demo.interface.samples,
        seed: demo.interface.seed,
    };
    let setup = AnalogySetup::new(anchor, source, target, &interface, &demo.objective)?;
    let hand: Option<HandSetup> = hand.map(|h| setup.hand(h));
    let itf_time = t1.elapsed();
    let view = std::sync::Arc::new(RinaView {
        itf_points: setup.itf_used.iter().map(|&i| setup.demo.itf.points[i]).collect(),
        itf_demo: setup.itf_used.iter().map(|&i| setup.demo.itf.distance[i]).collect(),
        steps_per_restart: demo.rina.iterations,
        restarts: demo.rina.restarts,
        hand_triangles: hand.as_ref().map(|h| std::sync::Arc::new(h.model.rest.triangles.clone())),
        radius: (setup.anchor.bounds().map(|(l, h)| (h - l).norm()).unwrap_or(0.1) * 0.004) as f32,
    });
    if let Some(r) = &recorder {
        for m in view.setup_messages(&setup.anchor, &setup.source, &setup.target, &setup.demo) {
            r.send(m);
        }
        let settings = serde_json::json!({
            "seed": demo.interface.seed,
            "interface": { "samples": demo.interface.samples },
            "objective": &demo.objective,
            "rina": &demo.rina,
            "dina": hand.as_ref().map(|_| &demo.dina),
            "anchor_transform": rows(demo.anchor.transform()),
            "source_transform": rows(&demo.source.transform),
            "target_transform": rows(&target_transform),
            "ibs_every": args.ibs_every,
            "ibs_samples": args.ibs_samples,
            "record_every": args.record_every,
        });
        let inputs = [
            ("demo", demo.path.display().to_string()),
            ("anchor", demo.anchor.name()),
            ("source", demo.source.mesh.name()),
            ("target", target_name.clone()),
        ];
        r.send(dina::recorder::Message::Document {
            entity: "provenance".into(),
            markdown: super::provenance::document(&inputs, &settings),
        });
        // Everything `dina replay` needs to run this again: the resolved settings and the input
        // files themselves.
        r.send(dina::recorder::Message::Document {
            entity: "inputs/replay".into(),
            markdown: super::replay::plan(&demo, &target_object, &target_name)?,
        });
    }
    eprintln!(
        "RINA: {} restarts x {} iterations; ITF {} points ({} used), demo IBS {:.0} ms",
        demo.rina.restarts,
        demo.rina.iterations,
        setup.demo.itf.len(),
        setup.itf_used.len(),
        itf_time.as_secs_f64() * 1000.0
    );

    let t2 = Instant::now();
    let (tx, rx) = bounded::<Event>(256);
    let objective = setup.objective();
    let last_step = AtomicI64::new(0);
    let dina_started = std::sync::Mutex::new(None::<Instant>);
    let mut losses = Vec::new();
    let (result, dina_result) = std::thread::scope(|s| -> anyhow::Result<(RinaResult, Option<DinaResult>)> {
        let worker = std::thread::Builder::new().name("dina-optimiser".into()).spawn_scoped(s, {
            let (objective, setup, demo, hand, dina_started) = (&objective, &setup, &demo, &hand, &dina_started);
            let recorder_failure = recorder.as_ref().map(|r| r.failure_handle());
            move || {
                let observer = Forward { tx, recorder_failure };
                let rina = run_rina(objective, &setup.frame, &demo.rina, demo.interface.seed, &observer);
                // DINA: from RINA's best rigid pose and the demo's articulation.
                let dina = hand.as_ref().filter(|_| !observer.stop()).map(|h| {
                    *dina_started.lock().unwrap_or_else(|e| e.into_inner()) = Some(Instant::now());
                    let objective = setup.articulated_objective(h, demo.dina.regulariser);
                    let start = HandPose { rigid: rina.best().pose, articulation: h.demo_articulation.clone() };
                    run_dina(&objective, start, &demo.dina, &observer)
                });
                (rina, dina)
            }
        })?;
        let total = demo.rina.restarts * demo.rina.iterations + hand.as_ref().map_or(0, |_| demo.dina.iterations);
        let scene = Scene { view: &view, setup: &setup, hand: hand.as_ref() };
        losses = bridge(rx, recorder.as_ref(), scene, args, total, &last_step);
        match worker.join() {
            Ok(r) => Ok(r),
            Err(panic) => {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                if let Some(r) = &recorder {
                    r.send(view.event(demo.rina.restarts, 0, Level::Error, format!("the optimiser failed: {what}")));
                }
                Err(anyhow!("the optimiser failed: {what}"))
            }
        }
    })?;
    let dina_start = dina_started.into_inner().unwrap_or_else(|e| e.into_inner());
    let rina_time = dina_start.map_or(t2.elapsed(), |d| d - t2);
    let dina_time = dina_start.map_or(Duration::ZERO, |d| d.elapsed());
    if let Some(failure) = recorder.as_ref().and_then(|r| r.failure()) {
        // Closing may fail too; the disk's state is the news.
        if let Some(r) = recorder {
            let _ = r.finish();
        }
        bail!("{failure}; the optimisation stopped at step {}", last_step.load(Ordering::Relaxed));
    }
    let interrupted =
        INTERRUPTED.load(Ordering::Relaxed).then(|| Interrupted { step: last_step.load(Ordering::Relaxed) });
    if let (Some(i), Some(r)) = (&interrupted, &recorder) {
        r.send(view.event(demo.rina.restarts, 0, Level::Warn, format!("interrupted at step {}", i.step)));
    }

    let best = result.best();
    let t = best.pose.matrix();
    let anchor_world = t * demo.anchor.transform();
    if let Some(r) = &recorder {
        let end = demo.rina.restarts;
        let mut final_snapshot =
            Snapshot { restart: end, iteration: 0, pose: best.pose, terms: best.terms, itf_distance: Vec::new() };
        final_snapshot.itf_distance =
            objective.evaluate(&best.pose, &mut dina::objective::Hints::new(&objective)).itf_distance;
        r.send(view.result(&final_snapshot));
        r.send(view.event(
            end,
            0,
            Level::Info,
            format!(
                "best restart chosen: {} (total {:.5}, L_ITF {:.5}, L_PEN {:.5})",
                best.restart, best.terms.total, best.terms.itf, best.terms.pen
            ),
        ));
        if args.ibs_every > 0 {
            let (a, b) = ibs_inputs(&setup, &best.pose, args.ibs_samples);
            if let Ok(ibs) = compute_ibs(&a, &b) {
                r.send(view.ibs(end, 0, &ibs, &a, ibs_clip(&setup)));
            }
        }
    }
    let dina_out = match (&hand, &dina_result) {
        (Some(h), Some(d)) => {
            if let Some(r) = &recorder {
                log_dina_result(r, &view, &setup, h, d, &demo, args);
            }
            let hand_transform = d.pose.rigid.matrix() * demo.anchor.transform();
            let pose_degrees = h
                .model
                .dofs
                .iter()
                .zip(&d.pose.articulation)
                .map(|(dof, a)| (dof.name.clone(), if dof.angular { a.to_degrees() } else { *a }))
                .collect();
            Some(DinaOutput { result: d.clone(), hand_transform: rows(&hand_transform), pose_degrees })
        }
        _ => None,
    };
    let t3 = Instant::now();
    let up = demo.anchor.transform().fixed_view::<3, 3>(0, 0) * Vector3::z();
    let scorer = dina::evaluate::Scorer::new(&setup, &up, demo.interface.seed);
    let rina_scores = scorer.rigid(&best.pose);
    let dina_scores = hand.as_ref().zip(dina_result.as_ref()).map(|(h, d)| scorer.deformed(h, &d.pose));
    let scores = ScoresOutput { rina: rina_scores, dina: dina_scores };
    let score_time = t3.elapsed();
    let timings = Timings {
        score: ms(score_time),
        load: ms(load_time),
        itf: ms(itf_time),
        rina: ms(rina_time),
        dina: ms(dina_time),
        total: ms(t0.elapsed()),
    };
    say!("# dina run\n- demo: {}\n- target: {target_name}", demo.path.display());
    for r in &result.restarts {
        say!(
            "- restart {}: total {:.5} (L_ITF {:.5}, L_PEN {:.5}) after {} iterations{}",
            r.restart,
            r.terms.total,
            r.terms.itf,
            r.terms.pen,
            r.iterations,
            if r.restart == result.best { "  <- chosen" } else { "" }
        );
    }
    say!("- anchor world transform (row-major): {:?}", rows(&anchor_world));
    if let Some(d) = &dina_out {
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
    let show = |name: &str, s: &dina::evaluate::Scores| {
        say!(
            "- {name} vs the demo: contact F1 {:.3} (precision {:.3}, recall {:.3}), penetration {:.2} cm^3 (|dV| {:.2}), IBS difference {:.4}",
            s.f1,
            s.precision,
            s.recall,
            s.penetration_cm3,
            s.dv_cm3,
            s.ibs_difference
        )
    };
    show("RINA", &scores.rina);
    if let Some(d) = &scores.dina {
        show("DINA", d);
    }
    say!(
        "- timings: load {:.0} ms, ITF {:.0} ms, RINA {:.0} ms, DINA {:.0} ms, total {:.0} ms",
        timings.load,
        timings.itf,
        timings.rina,
        timings.dina,
        timings.total
    );
    let out = Output {
        dina_version: env!("CARGO_PKG_VERSION"),
        demo: demo.path.display().to_string(),
        target: target_name.clone(),
        seed: demo.interface.seed,
        anchor_transform: rows(&anchor_world),
        rigid_transform: rows(&t),
        chosen_restart: result.best,
        restarts: result.restarts.clone(),
        dina: dina_out,
        scores,
        timings_ms: timings,
    };
    let json = serde_json::to_string_pretty(&out)?;
    if let Some(path) = &args.output {
        std::fs::write(path, &json).with_context(|| format!("{}: cannot write the output", path.display()))?;
        say!("output: {}", path.display());
    }
    if let Some(r) = &recorder {
        r.send(dina::recorder::Message::Document {
            entity: "result".into(),
            markdown: format!("# result\n```json\n{json}\n```\n"),
        });
    }
    if let Some(r) = recorder {
        r.finish()?;
        if let Some(p) = &args.record {
            say!("recording: {}", p.display());
        }
    }
    match interrupted {
        Some(i) => Err(i.into()),
        None => Ok(losses),
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

/// How far from the objects the recorded IBS reaches: a quarter of the target's size.
fn ibs_clip(setup: &AnalogySetup) -> f64 {
    0.25 * setup.target.bounds().map(|(l, h)| (h - l).norm()).unwrap_or(0.1)
}

/// The anchor's samples moved by `pose`, and the target's samples, for an IBS of the current
/// interaction.
fn ibs_inputs(
    setup: &AnalogySetup,
    pose: &RigidPose,
    n: usize,
) -> (Vec<dina::geometry::Point3<f64>>, Vec<dina::geometry::Point3<f64>>) {
    let a = evenly_strided(&setup.demo.anchor_samples.points, n).iter().map(|p| pose.apply(p)).collect();
    (a, evenly_strided(&setup.target_samples, n))
}

/// The anchor's samples on the deformed hand (`vertices`, world), and the target's samples.
fn dina_ibs_inputs(
    setup: &AnalogySetup,
    hand: &HandSetup,
    vertices: &[dina::geometry::Point3<f64>],
    n: usize,
) -> (Vec<dina::geometry::Point3<f64>>, Vec<dina::geometry::Point3<f64>>) {
    let samples = &setup.demo.anchor_samples;
    let a = evenly_strided_indices(samples.points.len(), n)
        .into_iter()
        .map(|i| {
            let p = dina::objective::articulated::SurfacePoint {
                triangle: samples.triangle[i],
                barycentric: samples.barycentric[i],
            };
            on_surface(&hand.model.rest, vertices, &p)
        })
        .collect();
    (a, evenly_strided(&setup.target_samples, n))
}

/// DINA's result in the recording: the best pose's hand one step after the last iteration, the
/// phase's end event and its IBS.
fn log_dina_result(
    r: &Recorder,
    view: &RinaView,
    setup: &AnalogySetup,
    hand: &HandSetup,
    d: &DinaResult,
    demo: &Demo,
    args: &RunArgs,
) {
    let objective = setup.articulated_objective(hand, demo.dina.regulariser);
    let eval = objective.evaluate(&d.pose, &mut dina::objective::articulated::ArticulatedHints::new(&objective));
    let itf_world: Vec<_> = hand.itf.iter().map(|p| on_surface(&hand.model.rest, &eval.vertices, p)).collect();
    let snapshot = DinaSnapshot {
        iteration: d.iterations,
        pose: d.pose.clone(),
        terms: eval.terms,
        itf_distance: eval.itf_distance,
        vertices: eval.vertices,
    };
    r.send(view.dina_result(&snapshot, &itf_world));
    r.send(view.dina_event(
        d.iterations,
        Level::Info,
        format!(
            "DINA ends: best at iteration {}, total {:.5} -> {:.5} (L_ITF {:.5} -> {:.5}, L_PEN {:.5} -> {:.5})",
            d.best_iteration,
            d.start_terms.total,
            d.terms.total,
            d.start_terms.itf,
            d.terms.itf,
            d.start_terms.pen,
            d.terms.pen
        ),
    ));
    if args.ibs_every > 0 {
        let (a, b) = dina_ibs_inputs(setup, hand, &snapshot.vertices, args.ibs_samples);
        if let Ok(ibs) = compute_ibs(&a, &b) {
            r.send(view.dina_ibs(d.iterations, &ibs, &a, ibs_clip(setup)));
        }
    }
}

/// The main thread's loop while the optimiser runs: progress, and recorder messages (the
/// per-iteration IBS computed on the rayon pool, off the optimiser's own work).
///
/// What the bridge shows the events against.
struct Scene<'a> {
    view: &'a std::sync::Arc<RinaView>,
    setup: &'a AnalogySetup,
    hand: Option<&'a HandSetup>,
}

fn bridge(
    rx: Receiver<Event>,
    recorder: Option<&Recorder>,
    scene: Scene,
    args: &RunArgs,
    total: usize,
    last_step: &AtomicI64,
) -> Vec<LossSample> {
    let Scene { view, setup, hand } = scene;
    let mut losses = Vec::new();
    let mut keep = |prefix: String, step: i64, t: &dina::objective::LossTerms| {
        for (name, v) in [("L_ITF", t.itf), ("L_PEN", t.pen), ("total", t.total)] {
            losses.push((format!("/loss/{prefix}/{name}"), step, v));
        }
    };
    let progress = indicatif::ProgressBar::new(total as u64).with_style(
        indicatif::ProgressStyle::with_template("{prefix} {bar:40} {pos}/{len} iterations {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    progress.set_prefix("RINA");
    // IBS jobs go to the rayon pool; the wait group holds the recording open until they are done.
    let pending = crossbeam::sync::WaitGroup::new();
    let mut dina_begun = false;
    for event in rx {
        match event {
            Event::Begin(k, pose) => {
                if let Some(r) = recorder {
                    let axis = pose.rotation.axis().map(|a| a.into_inner()).unwrap_or_else(Vector3::x);
                    r.send(view.event(
                        k,
                        0,
                        Level::Info,
                        format!(
                            "restart {k} begins: rotation {:.1} deg about [{:.2}, {:.2}, {:.2}]",
                            pose.rotation.angle().to_degrees(),
                            axis.x,
                            axis.y,
                            axis.z
                        ),
                    ));
                }
            }
            Event::Iteration(s) => {
                progress.inc(1);
                last_step.fetch_max(view.step(s.restart, s.iteration), Ordering::Relaxed);
                keep(format!("restart_{}", s.restart), view.step(s.restart, s.iteration), &s.terms);
                let Some(r) = recorder.filter(|_| s.iteration % args.record_every == 0) else { continue };
                r.send(view.iteration(&s));
                if args.ibs_every > 0 && s.iteration % args.ibs_every == 0 {
                    let (tx, view, done, clip) = (r.sender(), view.clone(), pending.clone(), ibs_clip(setup));
                    let (a, b) = ibs_inputs(setup, &s.pose, args.ibs_samples);
                    rayon::spawn(move || {
                        // After an interruption, pending IBS work is dropped, not waited for.
                        if !INTERRUPTED.load(Ordering::Relaxed) {
                            if let Ok(ibs) = compute_ibs(&a, &b) {
                                let _ = tx.send(view.ibs(s.restart, s.iteration, &ibs, &a, clip));
                            }
                        }
                        drop(done);
                    });
                }
            }
            Event::Dina(s) => {
                progress.inc(1);
                progress.set_prefix("DINA");
                last_step.fetch_max(view.dina_step(s.iteration), Ordering::Relaxed);
                keep("dina".into(), view.dina_step(s.iteration), &s.terms);
                let (Some(r), Some(h)) = (recorder.filter(|_| s.iteration % args.record_every == 0), hand) else {
                    continue;
                };
                if !dina_begun {
                    dina_begun = true;
                    r.send(view.dina_event(
                        s.iteration,
                        Level::Info,
                        format!(
                            "DINA begins from RINA's best pose: the hand's pose and joint angles are optimised together ({} joint angles)",
                            h.model.dofs.len()
                        ),
                    ));
                }
                let itf_world: Vec<_> = h.itf.iter().map(|p| on_surface(&h.model.rest, &s.vertices, p)).collect();
                r.send(view.dina_iteration(&s, &itf_world));
                if args.ibs_every > 0 && s.iteration % args.ibs_every == 0 {
                    let (tx, view, done, clip) = (r.sender(), view.clone(), pending.clone(), ibs_clip(setup));
                    let (a, b) = dina_ibs_inputs(setup, h, &s.vertices, args.ibs_samples);
                    let iteration = s.iteration;
                    rayon::spawn(move || {
                        if !INTERRUPTED.load(Ordering::Relaxed) {
                            if let Ok(ibs) = compute_ibs(&a, &b) {
                                let _ = tx.send(view.dina_ibs(iteration, &ibs, &a, clip));
                            }
                        }
                        drop(done);
                    });
                }
            }
            Event::End(result) => {
                progress.set_message(format!("restart {} done: {:.4}", result.restart, result.terms.total));
                if let Some(r) = recorder {
                    r.send(view.event(
                        result.restart,
                        result.iterations.saturating_sub(1),
                        Level::Info,
                        format!(
                            "restart {} ends: total {:.5} (L_ITF {:.5}, L_PEN {:.5}), best at iteration {}",
                            result.restart,
                            result.terms.total,
                            result.terms.itf,
                            result.terms.pen,
                            result.best_iteration
                        ),
                    ));
                }
            }
        }
    }
    pending.wait();
    progress.finish_and_clear();
    losses
}
