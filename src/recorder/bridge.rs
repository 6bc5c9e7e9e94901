//! Follows a running analogy into a recording: the optimiser (in a worker thread) reports through
//! an [`Observer`] that forwards its events over a bounded channel; this thread turns them into
//! recorder messages, computes the per-iteration IBS on the rayon pool (off the optimiser's own
//! work), and shows progress. The optimiser waits when the recorder is behind: nothing is dropped.

use super::paths;
use super::scene::RinaView;
use super::{Level, Message, Recorder};
use crate::analogy::{AnalogySetup, HandSetup};
use crate::cancel::Cancel;
use crate::distance::SurfaceDistance;
use crate::geometry::order::{evenly_strided, evenly_strided_indices};
use crate::geometry::pose::RigidPose;
use crate::geometry::{Point3, Vector3};
use crate::interface::compute_ibs;
use crate::objective::articulated::{on_surface, SurfacePoint};
use crate::optimise::{DinaSnapshot, Observer, RestartResult, Snapshot};
use crate::pipeline::{Analogy, Outcome};
use crossbeam::channel::{bounded, Receiver, Sender};
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::{Arc, Mutex};

/// What the recording shows besides the optimiser's steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RecordOptions {
    /// The IBS of the current interaction every K-th iteration (0: never).
    pub ibs_every: usize,
    /// Samples per object of that IBS.
    pub ibs_samples: usize,
    /// Record every K-th iteration (1: all).
    pub record_every: usize,
}

impl Default for RecordOptions {
    fn default() -> Self {
        Self { ibs_every: 20, ibs_samples: 1200, record_every: 1 }
    }
}

/// How often a run shows its progress as a line when stderr is not a terminal.
const PLAIN_PROGRESS_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

/// One loss value as recorded: entity (absolute path), step, value.
pub type LossSample = (String, i64, f64);

/// The optimiser's events, as they cross to the bridge.
enum Event {
    Begin(usize, RigidPose),
    Iteration(Snapshot),
    End(RestartResult),
    Dina(DinaSnapshot),
}

/// The observer the optimiser sees: forwards everything, stops on an interrupt or when the
/// recording has failed (a full disk), rather than work on for nothing.
struct Forward<'a> {
    tx: Sender<Event>,
    interrupted: &'a Cancel,
    recorder_failure: Option<Arc<Mutex<Option<String>>>>,
}

impl Observer for Forward<'_> {
    fn should_stop(&self) -> bool {
        self.interrupted.is_cancelled()
            || self.recorder_failure.as_ref().is_some_and(|f| f.lock().map(|f| f.is_some()).unwrap_or(true))
    }
    fn restart_begins(&self, restart: usize, pose: &RigidPose) {
        let _ = self.tx.send(Event::Begin(restart, *pose));
    }
    fn rina_iteration(&self, snapshot: Snapshot) {
        let _ = self.tx.send(Event::Iteration(snapshot));
    }
    fn restart_ends(&self, result: &RestartResult) {
        let _ = self.tx.send(Event::End(result.clone()));
    }
    fn dina_iteration(&self, snapshot: DinaSnapshot) {
        let _ = self.tx.send(Event::Dina(snapshot));
    }
}

/// How the analogy is shown (the ITF points L_ITF uses, the timeline's layout).
pub fn view_of(analogy: &Analogy) -> RinaView {
    let setup = &analogy.setup;
    let (points, demo) = setup.itf_points();
    RinaView {
        itf_points: points.to_vec(),
        itf_demo: demo.to_vec(),
        dina_itf_demo: setup.dina_itf_points().1.to_vec(),
        steps_per_restart: analogy.demo.rina.iterations,
        restarts: analogy.demo.rina.restarts,
        hand_triangles: analogy.hand.as_ref().map(|h| Arc::new(h.model.rest.triangles.clone())),
        radius: (setup.anchor.bounds().map(|(l, h)| (h - l).norm()).unwrap_or(0.1) * 0.004) as f32,
    }
}

/// A run's recording: where it goes and what it shows.
pub struct RunRecording<'a> {
    pub recorder: Option<&'a Recorder>,
    pub view: Arc<RinaView>,
    pub options: RecordOptions,
    /// The thread pool the optimisers run on (`None`: rayon's global pool).
    pub pool: Option<&'a rayon::ThreadPool>,
}

/// What [`run`] brings back.
pub struct Recorded {
    /// `None` when the optimiser thread failed (the error is in the recording's log).
    pub outcome: Result<Outcome, String>,
    /// Every loss value with the entity path and step the recording uses.
    pub losses: Vec<LossSample>,
    /// The last step reached.
    pub last_step: i64,
}

impl RunRecording<'_> {
    /// The timeless context: the demo, the target, the anchor's mesh at step 0.
    pub fn setup(&self, analogy: &Analogy) {
        if let Some(r) = self.recorder {
            let s = &analogy.setup;
            for m in self.view.setup_messages(&s.anchor, &s.source, &s.target, &s.demo) {
                r.send(m);
            }
        }
    }

    pub fn event(&self, step_restart: usize, iteration: usize, level: Level, text: String) {
        if let Some(r) = self.recorder {
            r.send(self.view.event(step_restart, iteration, level, text));
        }
    }

    /// Runs the analogy in a worker thread while this thread records its steps; stops when
    /// `interrupted` is set.
    pub fn run(&self, analogy: &Analogy, interrupted: &Cancel) -> Recorded {
        let (tx, rx) = bounded::<Event>(256);
        let last_step = AtomicI64::new(0);
        let demo = &analogy.demo;
        let total =
            demo.rina.restarts.saturating_mul(demo.rina.iterations).saturating_add(analogy.deformable_iterations());
        let (outcome, losses) = std::thread::scope(|s| {
            let worker = std::thread::Builder::new().name("dina-optimiser".into()).spawn_scoped(s, {
                let (recorder_failure, pool) = (self.recorder.map(|r| r.failure_handle()), self.pool);
                move || {
                    let forward = Forward { tx, interrupted, recorder_failure };
                    match pool {
                        Some(p) => p.install(|| analogy.run(&forward)),
                        None => analogy.run(&forward),
                    }
                }
            });
            let worker = match worker {
                Ok(w) => w,
                Err(e) => return (Err(format!("cannot start the optimiser thread: {e}")), Vec::new()),
            };
            let losses = self.follow(rx, analogy, total, &last_step, interrupted);
            let outcome = worker.join().map_err(|panic| {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                self.event(demo.rina.restarts, 0, Level::Error, format!("the optimiser failed: {what}"));
                format!("the optimiser failed: {what}")
            });
            (outcome, losses)
        });
        Recorded { outcome, losses, last_step: last_step.load(Ordering::Relaxed) }
    }

    /// The main thread's loop while the optimiser runs.
    fn follow(
        &self,
        rx: Receiver<Event>,
        analogy: &Analogy,
        total: usize,
        last_step: &AtomicI64,
        interrupted: &Cancel,
    ) -> Vec<LossSample> {
        let (view, setup, hand, o) = (&self.view, &analogy.setup, analogy.hand.as_ref(), self.options);
        let mut losses = Vec::new();
        let mut keep = |entity: &dyn Fn(&str) -> String, step: i64, t: &crate::objective::LossTerms| {
            for (name, v) in paths::LOSS_TERMS.iter().zip([t.itf, t.pen, t.total]) {
                losses.push((paths::absolute(&entity(name)), step, v));
            }
        };
        let progress = indicatif::ProgressBar::new(total as u64).with_style(
            indicatif::ProgressStyle::with_template("{prefix} {bar:40} {pos}/{len} iterations {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        progress.set_prefix("RINA");
        // The bar is drawn on terminals only; elsewhere (a log file, a CI job) a line now and then.
        let plain = !std::io::IsTerminal::is_terminal(&std::io::stderr());
        let mut said = std::time::Instant::now();
        let mut tick = |phase: &str| {
            progress.inc(1);
            if plain && said.elapsed() >= PLAIN_PROGRESS_EVERY {
                said = std::time::Instant::now();
                let (at, of) = (progress.position(), total.max(1) as u64);
                eprintln!("{phase}: {at}/{of} iterations ({:.0} %)", 100.0 * at as f64 / of as f64);
            }
        };
        // IBS jobs go to the rayon pool; the wait group holds the recording open until they are done.
        let pending = crossbeam::sync::WaitGroup::new();
        let mut dina_begun = false;
        let ibs_job = |message: Box<dyn FnOnce() -> Option<Message> + Send>| {
            let Some(r) = self.recorder else { return };
            let (tx, done, interrupted) = (r.sender(), pending.clone(), interrupted.clone());
            rayon::spawn(move || {
                // After an interruption, pending IBS work is dropped, not waited for.
                if !interrupted.is_cancelled() {
                    if let Some(m) = message() {
                        let _ = tx.send(m);
                    }
                }
                drop(done);
            });
        };
        for event in rx {
            match event {
                Event::Begin(k, pose) => {
                    let axis = pose.rotation.axis().map(|a| a.into_inner()).unwrap_or_else(Vector3::x);
                    self.event(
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
                    );
                }
                Event::Iteration(s) => {
                    tick("RINA");
                    let step = view.step(s.restart, s.iteration);
                    last_step.fetch_max(step, Ordering::Relaxed);
                    keep(&|t| paths::restart_loss(s.restart, t), step, &s.terms);
                    let Some(r) = self.recorder.filter(|_| s.iteration % o.record_every == 0) else { continue };
                    r.send(view.iteration(&s));
                    if o.ibs_every > 0 && s.iteration % o.ibs_every == 0 {
                        let (view, clip) = (view.clone(), ibs_clip(setup));
                        let (a, b) = ibs_inputs(setup, &s.pose, o.ibs_samples);
                        ibs_job(Box::new(move || {
                            compute_ibs(&a, &b).ok().map(|ibs| view.ibs(s.restart, s.iteration, &ibs, &a, clip))
                        }));
                    }
                }
                Event::Dina(s) => {
                    tick("DINA");
                    progress.set_prefix("DINA");
                    let step = view.dina_step(s.iteration);
                    last_step.fetch_max(step, Ordering::Relaxed);
                    keep(&paths::dina_loss, step, &s.terms);
                    let (Some(r), Some(h)) = (self.recorder.filter(|_| s.iteration % o.record_every == 0), hand) else {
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
                    if o.ibs_every > 0 && s.iteration % o.ibs_every == 0 {
                        let (view, clip, iteration) = (view.clone(), ibs_clip(setup), s.iteration);
                        let (a, b) = dina_ibs_inputs(setup, h, &s.vertices, o.ibs_samples);
                        ibs_job(Box::new(move || {
                            compute_ibs(&a, &b).ok().map(|ibs| view.dina_ibs(iteration, &ibs, &a, clip))
                        }));
                    }
                }
                Event::End(result) => {
                    progress.set_message(format!("restart {} done: {:.4}", result.restart, result.terms.total));
                    self.event(
                        result.restart,
                        result.iterations.saturating_sub(1),
                        Level::Info,
                        format!(
                            "restart {} ends ({:?}): total {:.5} (L_ITF {:.5}, L_PEN {:.5}), best at iteration {}",
                            result.restart,
                            result.stopped,
                            result.terms.total,
                            result.terms.itf,
                            result.terms.pen,
                            result.best_iteration
                        ),
                    );
                }
            }
        }
        pending.wait();
        progress.finish_and_clear();
        losses
    }

    /// The results in the recording: RINA's chosen pose one step after the last restart, with
    /// its IBS; DINA's hand one step after its last iteration, with its IBS.
    pub fn results(&self, analogy: &Analogy, outcome: &Outcome) {
        let Some(r) = self.recorder else { return };
        let (view, setup, o) = (&self.view, &analogy.setup, self.options);
        let end = analogy.demo.rina.restarts;
        let best = outcome.rina.best();
        let objective = setup.objective();
        let itf_distance = objective.evaluate(&best.pose, &mut crate::objective::Hints::new(&objective)).itf_distance;
        r.send(view.result(&Snapshot { restart: end, iteration: 0, pose: best.pose, terms: best.terms, itf_distance }));
        // Contact at the result against the demo's (the contact metric's sets), and the scores.
        use crate::metrics::{contact_vertices, CONTACT_THRESHOLD};
        let radius = view.radius() * 0.8;
        let demo_contact =
            contact_vertices(&setup.anchor.vertices, &SurfaceDistance::new(&setup.source), CONTACT_THRESHOLD);
        r.send(Message::Batch(vec![
            Message::Clock(crate::recorder::Clock::Static),
            super::scene::contact_points(
                paths::DEMO_CONTACT,
                &setup.anchor.vertices,
                &demo_contact,
                &demo_contact,
                radius,
            ),
        ]));
        let rina_vertices = analogy.rina_mesh(&best.pose).vertices;
        let rina_contact = contact_vertices(&rina_vertices, &setup.target_surface, CONTACT_THRESHOLD);
        r.send(Message::Batch(vec![
            view.clock_at(end, 0),
            super::scene::contact_points(paths::CONTACT, &rina_vertices, &rina_contact, &demo_contact, radius),
        ]));
        r.send(document(paths::SCORES, scores_markdown(outcome)));
        // The cameras: the demo's on its hand and source, the analogy's on the result.
        let demo_eye = super::scene::camera(&setup.anchor.vertices, &setup.source.vertices);
        let final_vertices = analogy.final_mesh(outcome).vertices;
        let world_eye = super::scene::camera(&final_vertices, &setup.target.vertices);
        r.send(Message::Cameras(vec![(paths::DEMO, demo_eye), (paths::WORLD, world_eye)]));
        // The winner, marked where it reached its best in the per-restart plot.
        r.send(Message::Batch(vec![
            Message::Clock(crate::recorder::Clock::Static),
            Message::MarkerSeries { entity: paths::CHOSEN.into(), name: format!("chosen: restart {}", best.restart) },
            view.clock_at(best.restart, best.best_iteration),
            Message::Scalar { entity: paths::CHOSEN.into(), value: best.terms.total },
        ]));
        // Every restart's final total, one bar each (a restart that never ran: 0).
        let finals: Vec<f64> =
            outcome.rina.restarts.iter().map(|x| if x.terms.total.is_finite() { x.terms.total } else { 0.0 }).collect();
        r.send(Message::Batch(vec![
            view.clock_at(end, 0),
            Message::Bars { entity: paths::RINA_FINAL.into(), values: finals },
        ]));
        r.send(view.event(
            end,
            0,
            Level::Info,
            format!(
                "best restart chosen: {} (total {:.5}, L_ITF {:.5}, L_PEN {:.5})",
                best.restart, best.terms.total, best.terms.itf, best.terms.pen
            ),
        ));
        if o.ibs_every > 0 {
            let (a, b) = ibs_inputs(setup, &best.pose, o.ibs_samples);
            if let Ok(ibs) = compute_ibs(&a, &b) {
                r.send(view.result_ibs(None, &ibs, &a, ibs_clip(setup)));
            }
        }
        let (Some(hand), Some(d)) = (&analogy.hand, &outcome.dina) else { return };
        let objective = analogy.dina_objective(hand);
        let eval = objective.evaluate(&d.pose, &mut crate::objective::articulated::ArticulatedHints::new(&objective));
        let itf_world: Vec<_> = hand.itf.iter().map(|p| on_surface(&hand.model.rest, &eval.vertices, p)).collect();
        let snapshot = DinaSnapshot {
            iteration: d.iterations,
            pose: d.pose.clone(),
            terms: eval.terms,
            itf_distance: eval.itf_distance,
            vertices: eval.vertices,
        };
        r.send(view.dina_result(&snapshot, &itf_world));
        let dina_contact = contact_vertices(&snapshot.vertices, &setup.target_surface, CONTACT_THRESHOLD);
        r.send(Message::Batch(vec![
            view.dina_clock_at(d.iterations),
            super::scene::contact_points(paths::CONTACT, &snapshot.vertices, &dina_contact, &demo_contact, radius),
        ]));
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
        if o.ibs_every > 0 {
            let (a, b) = dina_ibs_inputs(setup, hand, &snapshot.vertices, o.ibs_samples);
            if let Ok(ibs) = compute_ibs(&a, &b) {
                r.send(view.result_ibs(Some(d.iterations), &ibs, &a, ibs_clip(setup)));
            }
        }
    }
}

/// The scores of RINA's and DINA's results (markdown), with the contact colours' legend.
fn scores_markdown(outcome: &Outcome) -> String {
    let line = |name: &str, s: &Option<crate::evaluate::Scores>| match s {
        None => format!("| {name} | not scored | | | | | |\n"),
        Some(s) => {
            let f = |x: Option<f64>| x.map_or("undefined".to_string(), |v| format!("{v:.3}"));
            format!(
                "| {name} | {} | {} | {} | {:.2} | {} | {} |\n",
                f(s.f1),
                f(s.precision),
                f(s.recall),
                s.penetration_cm3,
                s.ibs_difference.map_or("not computed".to_string(), |v| format!("{v:.4}")),
                s.ibs_zhao.map_or("not computed".to_string(), |v| format!("{v:.4}"))
            )
        }
    };
    let mut md = String::from("# Scores against the demo\n\n| result | contact F1 | precision | recall | V (cm^3) | IBS difference | IBS difference [15] |\n|---|---|---|---|---|---|---|\n");
    md += &line("RINA", &outcome.rina_scores);
    if outcome.dina.is_some() {
        md += &line("DINA", &outcome.dina_scores);
    }
    md += "\n";
    md += &super::scene::contact_legend();
    md
}

/// How far from the objects the recorded IBS reaches: a quarter of the target's size.
fn ibs_clip(setup: &AnalogySetup) -> f64 {
    0.25 * setup.target.bounds().map(|(l, h)| (h - l).norm()).unwrap_or(0.1)
}

/// The anchor's samples moved by `pose`, and the target's samples, for an IBS of the current
/// interaction.
fn ibs_inputs(setup: &AnalogySetup, pose: &RigidPose, n: usize) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
    let a = evenly_strided(&setup.demo.anchor_samples.points, n).iter().map(|p| pose.apply(p)).collect();
    (a, evenly_strided(&setup.target_samples, n))
}

/// The anchor's samples on the deformed hand (`vertices`, world), and the target's samples.
fn dina_ibs_inputs(
    setup: &AnalogySetup,
    hand: &HandSetup,
    vertices: &[Point3<f64>],
    n: usize,
) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
    let samples = &setup.demo.anchor_samples;
    let a = evenly_strided_indices(samples.points.len(), n)
        .into_iter()
        .map(|i| {
            let p = SurfacePoint { triangle: samples.triangle[i], barycentric: samples.barycentric[i] };
            on_surface(&hand.model.rest, vertices, &p)
        })
        .collect();
    (a, evenly_strided(&setup.target_samples, n))
}

/// A document message.
pub fn document(entity: &str, markdown: String) -> Message {
    Message::Document { entity: entity.into(), markdown }
}

/// A demo library's results (`dina run --demos`): the target with the winner's result, every
/// demo's result in its own entity beside the same target, the ranking and the scores (mm) as
/// bars in rank order. All timeless: a library run has no iterations to scrub.
pub fn library_messages(library: &crate::pipeline::library::Library, target: &crate::mesh::Mesh) -> Message {
    use super::scene::{mesh_message, ANCHOR_COLOR, SOURCE_COLOR};
    const TARGET_COLOR: [u8; 4] = [SOURCE_COLOR[0], SOURCE_COLOR[1], SOURCE_COLOR[2], 160];
    let mut batch = vec![
        Message::Clock(super::Clock::Static),
        mesh_message(paths::LIBRARY_WINNER_TARGET, target, SOURCE_COLOR),
        mesh_message(paths::LIBRARY_TARGET, target, TARGET_COLOR),
    ];
    let mut scores = Vec::new();
    for (rank, &k) in library.ranking.iter().enumerate() {
        let entry = &library.entries[k];
        let Ok((analogy, outcome)) = &entry.result else { continue };
        let mesh = analogy.final_mesh(outcome);
        let winner = rank == 0;
        let color = if winner { ANCHOR_COLOR } else { [ANCHOR_COLOR[0], ANCHOR_COLOR[1], ANCHOR_COLOR[2], 110] };
        batch.push(mesh_message(&paths::library_demo(rank + 1, &demo_name(&entry.path)), &mesh, color));
        if winner {
            batch.push(mesh_message(paths::LIBRARY_WINNER_ANCHOR, &mesh, ANCHOR_COLOR));
        }
        scores.push(entry.score.unwrap_or(f64::NAN) * 1000.0);
    }
    batch.push(Message::Bars { entity: paths::LIBRARY_SCORES.into(), values: scores });
    batch.push(document(paths::LIBRARY_RANKING, library_ranking_markdown(library)));
    Message::Batch(batch)
}

/// A demo's short name: its file's name without the extension.
pub fn demo_name(path: &std::path::Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string())
}

/// The ranking as a markdown table: rank, demo, score (mean ITF error, mm), the final result's
/// contact F1 and penetration against its own demo, or the demo's error.
pub fn library_ranking_markdown(library: &crate::pipeline::library::Library) -> String {
    let mut md = String::from(
        "# demo library: ranking\n\nScore: the final objective per ITF point (the mean ITF distance error, with L_PEN at the optimiser's weight), mm; lower is better. F1 and V are each result's against its own demo.\n\n| rank | demo | score (mm) | F1 | V (cm^3) |\n|---|---|---|---|---|\n",
    );
    for (rank, &k) in library.ranking.iter().enumerate() {
        let e = &library.entries[k];
        let name = demo_name(&e.path);
        let mark = if rank == 0 && e.score.is_some() { " (winner)" } else { "" };
        match &e.result {
            Ok((_, outcome)) => {
                let s = outcome.final_scores();
                let f1 = s.and_then(|s| s.f1).map_or("n/a".into(), |f| format!("{f:.3}"));
                let v = s.map_or("n/a".into(), |s| format!("{:.2}", s.penetration_cm3));
                let score = e.score.map_or("n/a".into(), |s| format!("{:.3}", s * 1000.0));
                md += &format!("| {} | {name}{mark} | {score} | {f1} | {v} |\n", rank + 1);
            }
            Err(error) => md += &format!("| {} | {name} | failed: {} | | |\n", rank + 1, error.replace('|', "/")),
        }
    }
    md
}
