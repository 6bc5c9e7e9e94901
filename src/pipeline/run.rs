//! One analogy run as `dina run`, `dina replay`, `dina eval --record-pairs` and the Python
//! package make it: the optimisers ([`Analogy::run`]) in a worker thread, every event they
//! report passed in order to [`Follower`]s on the calling thread (the Rerun recorder, the
//! progress bar, replay's loss log), one [`Cancel`] token honoured by all of it, and the
//! [`Report`] at the end. The followers only watch: a run's results are the same with any of
//! them or none.

use super::report::Report;
use super::{Analogy, Outcome};
use crate::cancel::Cancel;
use crate::geometry::pose::RigidPose;
use crate::optimise::dina::ArticulatedResult;
use crate::optimise::rina::RinaResult;
use crate::optimise::{DinaSnapshot, Observer, RestartResult, Snapshot};
use crossbeam::channel::{bounded, Sender};
use std::time::Instant;

/// What the optimisers report, in the order they report it.
#[derive(Clone, Debug)]
pub enum RunEvent {
    /// RINA's restart `restart` starts from `pose`.
    RestartBegins(usize, RigidPose),
    RinaIteration(Snapshot),
    RestartEnds(RestartResult),
    /// One iteration of the deformable step (of the start DINA keeps).
    DinaIteration(DinaSnapshot),
    /// Both phases are done and their results are being scored: the outcome so far, without
    /// scores, timings or warnings ([`Observer::optimised`]).
    Optimised(Box<Outcome>),
}

/// The run's one timeline, `step`: restart K owns steps K * iterations .. (K + 1) * iterations,
/// RINA's result is at restarts * iterations, DINA's iteration i one step after it plus i.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Timeline {
    pub restarts: usize,
    pub steps_per_restart: usize,
}

impl Timeline {
    pub fn of(analogy: &Analogy) -> Self {
        Self { restarts: analogy.demo.rina.restarts, steps_per_restart: analogy.demo.rina.iterations }
    }

    /// The step of RINA's restart `restart` at `iteration` (`restart = restarts`: the result).
    pub fn step(&self, restart: usize, iteration: usize) -> i64 {
        (restart * self.steps_per_restart + iteration) as i64
    }

    /// The step of DINA's `iteration`.
    pub fn dina_step(&self, iteration: usize) -> i64 {
        self.step(self.restarts, 1 + iteration)
    }

    /// The step an event happens at.
    pub fn event_step(&self, event: &RunEvent) -> Option<i64> {
        match event {
            RunEvent::RinaIteration(s) => Some(self.step(s.restart, s.iteration)),
            RunEvent::DinaIteration(s) => Some(self.dina_step(s.iteration)),
            RunEvent::RestartBegins(..) | RunEvent::RestartEnds(_) | RunEvent::Optimised(_) => None,
        }
    }
}

/// Why a follower could not begin or end: whatever error its own kind has (a follower is open
/// to any caller's type).
pub type FollowerError = Box<dyn std::error::Error + Send + Sync>;

/// Something that follows a run from the calling thread. Every method has a default that does
/// nothing, so a follower says only what it watches.
pub trait Follower {
    /// Before the optimisers start; an error ends the run before any work.
    fn begin(&mut self, _analogy: &Analogy) -> Result<(), FollowerError> {
        Ok(())
    }
    /// Each of the optimisers' events, in order. The optimiser waits while followers are busy.
    fn event(&mut self, _analogy: &Analogy, _event: &RunEvent) {}
    /// Why the run cannot go on (a recording that can no longer be written), asked after each
    /// event: the optimisers then stop at their next iteration and the run fails.
    fn failure(&self) -> Option<String> {
        None
    }
    /// The force arrows this follower shows: every K-th iteration's snapshot (of each restart
    /// and of DINA) then carries each point's pull and push, from the optimiser's own evaluation
    /// (0: none).
    fn forces_every(&self) -> usize {
        0
    }
    /// The optimisers have stopped (finished, interrupted or failed).
    fn optimiser_done(&mut self) {}
    /// The results, with the step the run was interrupted at (if it was), before the report is
    /// made: the report's total time includes what followers do here.
    fn results(&mut self, _analogy: &Analogy, _outcome: &Outcome, _interrupted_at: Option<i64>) {}
    /// The end: the report's JSON, or why the run failed. An error here fails the run.
    fn end(&mut self, _end: Result<&str, &RunError>) -> Result<(), FollowerError> {
        Ok(())
    }
}

/// Where a run takes place.
#[derive(Clone, Copy)]
pub struct RunContext<'a> {
    /// How the target is named in the report.
    pub target_name: &'a str,
    /// The thread pool the optimisers run on (`None`: rayon's global pool). The calling thread
    /// must not be one of its threads: it follows the optimisers while they run.
    pub pool: Option<&'a rayon::ThreadPool>,
    /// When the caller began (the report's total time).
    pub started: Instant,
}

/// A finished (or interrupted) run: the outcome and its report.
pub struct RunOutput {
    pub outcome: Outcome,
    /// The report, as the JSON of `dina run --output` and the recording's `result` document.
    pub report_json: String,
    pub report: Report,
    /// `Some(step)` when the run was cancelled: the results are the best reached until that step.
    pub interrupted_at: Option<i64>,
}

/// Why a run made no result.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A follower could not begin (a recording that cannot be opened or hold the inputs).
    #[error("{0}")]
    Begin(FollowerError),
    /// A follower failed while the optimisers ran; they stopped at `step`.
    #[error("{what}; the optimisation stopped at step {step}")]
    Follower { what: String, step: i64 },
    /// The optimiser's thread could not start, or panicked.
    #[error("{0}")]
    Optimiser(String),
    /// A follower could not end (a recording that cannot be closed).
    #[error("{0}")]
    End(FollowerError),
}

/// The observer the optimisers see: forwards every event to the calling thread, and stops them
/// when the run is cancelled or a follower has failed.
struct Forward<'a> {
    tx: Sender<RunEvent>,
    cancel: &'a Cancel,
    halt: &'a Cancel,
    /// Each follower's [`Follower::forces_every`] that is not 0.
    forces_every: &'a [usize],
}

impl Observer for Forward<'_> {
    fn should_stop(&self) -> bool {
        self.cancel.is_cancelled() || self.halt.is_cancelled()
    }
    fn wants_forces(&self, iteration: usize) -> bool {
        self.forces_every.iter().any(|&k| iteration.is_multiple_of(k))
    }
    fn restart_begins(&self, restart: usize, pose: &RigidPose) {
        let _ = self.tx.send(RunEvent::RestartBegins(restart, *pose));
    }
    fn rina_iteration(&self, snapshot: Snapshot) {
        let _ = self.tx.send(RunEvent::RinaIteration(snapshot));
    }
    fn restart_ends(&self, result: &RestartResult) {
        let _ = self.tx.send(RunEvent::RestartEnds(result.clone()));
    }
    fn dina_iteration(&self, snapshot: DinaSnapshot) {
        let _ = self.tx.send(RunEvent::DinaIteration(snapshot));
    }
    fn optimised(&self, rina: &RinaResult, deformed: Option<&ArticulatedResult>) {
        let _ = self.tx.send(RunEvent::Optimised(Box::new(Outcome {
            rina: rina.clone(),
            dina: deformed.cloned(),
            rina_scores: None,
            dina_scores: None,
            timings: Default::default(),
            warnings: Vec::new(),
        })));
    }
}

/// Runs `analogy` with `followers` watching; stops at the next iteration once `cancel` is set.
pub fn run(
    analogy: &Analogy,
    followers: &mut [&mut dyn Follower],
    cancel: &Cancel,
    context: RunContext,
) -> Result<RunOutput, RunError> {
    for f in followers.iter_mut() {
        f.begin(analogy).map_err(RunError::Begin)?;
    }
    let (outcome, last_step) = optimise(analogy, followers, cancel, context.pool);
    for f in followers.iter_mut() {
        f.optimiser_done();
    }
    let fail = |followers: &mut [&mut dyn Follower], error: RunError| {
        for f in followers.iter_mut() {
            // Closing may fail too; the first error is the news.
            let _ = f.end(Err(&error));
        }
        Err(error)
    };
    if let Some(what) = followers.iter().find_map(|f| f.failure()) {
        return fail(followers, RunError::Follower { what, step: last_step });
    }
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => return fail(followers, e),
    };
    let interrupted_at = cancel.is_cancelled().then_some(last_step);
    for f in followers.iter_mut() {
        f.results(analogy, &outcome, interrupted_at);
    }
    let total_ms = context.started.elapsed().as_secs_f64() * 1000.0;
    let report = Report::new(analogy, &outcome, context.target_name, interrupted_at.is_some(), total_ms);
    let report_json = report.to_json();
    for f in followers.iter_mut() {
        f.end(Ok(&report_json)).map_err(RunError::End)?;
    }
    Ok(RunOutput { outcome, report_json, report, interrupted_at })
}

/// The optimisers in a worker thread (on `pool`) while this thread passes their events to the
/// followers; the outcome (or why the worker failed) and the last step reached.
fn optimise(
    analogy: &Analogy,
    followers: &mut [&mut dyn Follower],
    cancel: &Cancel,
    pool: Option<&rayon::ThreadPool>,
) -> (Result<Outcome, RunError>, i64) {
    let (tx, rx) = bounded::<RunEvent>(EVENTS_IN_FLIGHT);
    let halt = Cancel::new();
    let timeline = Timeline::of(analogy);
    let mut last_step = 0;
    let forces_every: Vec<usize> = followers.iter().map(|f| f.forces_every()).filter(|&k| k > 0).collect();
    let outcome = std::thread::scope(|s| {
        let worker = std::thread::Builder::new().name("dina-optimiser".into()).spawn_scoped(s, {
            let (halt, forces_every) = (&halt, &forces_every);
            move || {
                let forward = Forward { tx, cancel, halt, forces_every };
                match pool {
                    Some(p) => p.install(|| analogy.run(&forward)),
                    None => analogy.run(&forward),
                }
            }
        });
        let worker = worker.map_err(|e| RunError::Optimiser(format!("cannot start the optimiser thread: {e}")))?;
        for event in rx {
            if let Some(step) = timeline.event_step(&event) {
                last_step = last_step.max(step);
            }
            for f in followers.iter_mut() {
                f.event(analogy, &event);
            }
            if !halt.is_cancelled() && followers.iter().any(|f| f.failure().is_some()) {
                halt.cancel();
            }
        }
        worker.join().map_err(|panic| {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            RunError::Optimiser(format!("the optimiser failed: {what}"))
        })
    });
    (outcome, last_step)
}

/// How many events may wait between the optimisers and the followers: the optimisers wait when
/// it is full, so a stop reaches them within this many events (and an iteration per restart).
pub const EVENTS_IN_FLIGHT: usize = 256;

/// How often a run shows its progress as a line when stderr is not a terminal.
const PLAIN_PROGRESS_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

/// The progress bar on stderr (a line now and then where stderr is not a terminal: a log file, a
/// CI job).
pub struct Progress {
    bar: indicatif::ProgressBar,
    total: usize,
    plain: bool,
    said: Instant,
}

impl Progress {
    pub fn new(analogy: &Analogy) -> Self {
        let demo = &analogy.demo;
        let total =
            demo.rina.restarts.saturating_mul(demo.rina.iterations).saturating_add(analogy.deformable_iterations());
        let bar = indicatif::ProgressBar::new(total as u64).with_style(
            indicatif::ProgressStyle::with_template("{prefix} {bar:40} {pos}/{len} iterations {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_prefix("RINA");
        let plain = !std::io::IsTerminal::is_terminal(&std::io::stderr());
        Self { bar, total, plain, said: Instant::now() }
    }

    fn tick(&mut self, phase: &str) {
        self.bar.inc(1);
        if self.plain && self.said.elapsed() >= PLAIN_PROGRESS_EVERY {
            self.said = Instant::now();
            let (at, of) = (self.bar.position(), self.total.max(1) as u64);
            eprintln!("{phase}: {at}/{of} iterations ({:.0} %)", 100.0 * at as f64 / of as f64);
        }
    }
}

impl Follower for Progress {
    fn event(&mut self, _analogy: &Analogy, event: &RunEvent) {
        match event {
            RunEvent::RinaIteration(_) => self.tick("RINA"),
            RunEvent::DinaIteration(_) => {
                self.tick("DINA");
                self.bar.set_prefix("DINA");
            }
            RunEvent::RestartEnds(r) => {
                self.bar.set_message(format!("restart {} done: {:.4}", r.restart, r.terms.total))
            }
            RunEvent::RestartBegins(..) | RunEvent::Optimised(_) => {}
        }
    }
    fn optimiser_done(&mut self) {
        self.bar.finish_and_clear();
    }
}
