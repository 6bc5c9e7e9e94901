//! The recorder thread and its handle.

use super::messages::{Clock, FirstView, Layout, Level, Message};
use super::paths;
use crossbeam::channel::{bounded, Receiver, Sender};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Where a recording goes.
#[derive(Clone, Debug)]
pub enum Sink {
    /// An `.rrd` file.
    File(PathBuf),
    /// A Rerun viewer spawned from PATH, streamed to live.
    Viewer,
    /// A viewer (or `rerun --serve-grpc`, or `rerun --save`) already running, at its gRPC URL.
    Connect(String),
}

#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    #[error("{}: cannot write the recording here ({reason}); check that the folder exists and is writable", .path.display())]
    Unwritable { path: PathBuf, reason: String },
    #[error("writing the recording failed: {0}")]
    Logging(String),
    #[error("the recorder thread stopped unexpectedly")]
    Crashed,
    #[error("--spawn: {0}")]
    NoViewer(String),
    #[error("--connect {url}: {reason}")]
    BadViewerUrl { url: String, reason: String },
}

/// What the recorder did.
#[derive(Clone, Debug, Default)]
pub struct RecordingSummary {
    pub messages: usize,
}

/// Capacity of the channel, in messages: enough to absorb a burst of one optimiser iteration's
/// snapshot while the recorder encodes the previous one.
const CHANNEL_CAPACITY: usize = 64;

/// Handle on the recorder thread. Dropping it finishes the recording.
pub struct Recorder {
    tx: Option<Sender<Message>>,
    thread: Option<JoinHandle<Result<RecordingSummary, RecorderError>>>,
    failure: Arc<Mutex<Option<String>>>,
}

/// Free space a recording keeps to spare beyond its own estimated size when it starts (bytes).
const START_MARGIN: u64 = 8 << 20;
/// Free space below which a running recording is declared failed (the disk is as good as full).
const MIN_FREE_WHILE_RUNNING: u64 = 4 << 20;
/// How often (in messages) the recorder thread checks the free space.
const DISK_CHECK_EVERY: usize = 128;

/// Free bytes for unprivileged users on the file system holding `dir` (`None` if unknown).
fn free_bytes(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a valid NUL-terminated path and `s` a properly sized, writable statvfs.
    if unsafe { libc::statvfs(c.as_ptr(), &mut s) } != 0 {
        return None;
    }
    Some(s.f_bavail as u64 * s.f_frsize as u64)
}

fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

impl Recorder {
    /// Opens the sink (reporting an unwritable path now, before any computation) and starts the
    /// recorder thread.
    /// `expected` is about how many bytes the recording will take (an estimate from the run's
    /// settings): a disk with less free space than that and a margin is refused now.
    pub fn start(
        sinks: &[Sink],
        application: &'static str,
        layout: Layout,
        expected: u64,
    ) -> Result<Self, RecorderError> {
        // Files and live viewers go to two streams of the same recording: a viewer that goes
        // away must not keep the files from being finished (a gRPC stream that cannot deliver
        // blocks its flush for ever).
        let mut files: Vec<Box<dyn rerun::sink::LogSink>> = Vec::new();
        let mut live: Vec<Box<dyn rerun::sink::LogSink>> = Vec::new();
        let mut live_names = Vec::new();
        for sink in sinks {
            match sink {
                Sink::File(path) => {
                    check_writable(path)?;
                    let needed = expected + START_MARGIN;
                    if let Some(free) = free_bytes(&folder_of(path)).filter(|&f| f < needed) {
                        return Err(RecorderError::Unwritable {
                            path: path.clone(),
                            reason: format!(
                                "only {:.1} MB free on its disk, and this recording takes about {:.1} MB (an estimate from the run's settings) plus {} MB to spare; free some space, record elsewhere, or record less (--record-every, --ibs-every)",
                                free as f64 / 1e6,
                                expected as f64 / 1e6,
                                START_MARGIN >> 20
                            ),
                        });
                    }
                    let file = rerun::sink::FileSink::new(path)
                        .map_err(|e| RecorderError::Unwritable { path: path.clone(), reason: e.to_string() })?;
                    files.push(Box::new(file));
                }
                Sink::Viewer => {
                    live.push(Box::new(spawn_viewer()?));
                    live_names.push("the spawned viewer".to_string());
                }
                Sink::Connect(url) => {
                    live.push(Box::new(connect(url)?));
                    live_names.push(format!("the viewer at {url}"));
                }
            }
        }
        let id = format!(
            "{application}-{}-{}",
            std::process::id(),
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0)
        );
        let stream = |sinks: Vec<Box<dyn rerun::sink::LogSink>>| {
            let rec = rerun::RecordingStreamBuilder::new(application)
                .recording_id(id.clone())
                // An explicit id turns the properties (the start time) off; both streams send them.
                .send_properties(true)
                .set_sinks(sinks)
                .map_err(|e| RecorderError::Logging(e.to_string()))?;
            send_blueprint(&rec, application, layout, &[]).map_err(|e| RecorderError::Logging(e.0))?;
            Ok::<_, RecorderError>(rec)
        };
        let file_stream = if files.is_empty() { None } else { Some(stream(files)?) };
        let live_stream = if live.is_empty() { None } else { Some((stream(live)?, live_names.join(" and "))) };
        let (tx, rx) = bounded(CHANNEL_CAPACITY);
        let failure = Arc::new(Mutex::new(None));
        let folders: Vec<PathBuf> = sinks
            .iter()
            .filter_map(|s| match s {
                Sink::File(p) => Some(folder_of(p)),
                Sink::Viewer | Sink::Connect(_) => None,
            })
            .collect();
        let thread = std::thread::Builder::new()
            .name("dina-recorder".into())
            .spawn({
                let failure = failure.clone();
                move || run(file_stream, live_stream, rx, &folders, &failure, (application, layout))
            })
            .map_err(|e| RecorderError::Logging(e.to_string()))?;
        Ok(Self { tx: Some(tx), thread: Some(thread), failure })
    }

    /// Why the recording has failed while running (its disk filled up), as soon as it is known;
    /// `None` while it is fine. The computation can stop early instead of working for nothing.
    pub fn failure(&self) -> Option<String> {
        self.failure.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// A handle on [`Self::failure`] for other threads.
    pub fn failure_handle(&self) -> Arc<Mutex<Option<String>>> {
        self.failure.clone()
    }

    /// A sender for the computation (clone it into worker threads).
    pub fn sender(&self) -> Sender<Message> {
        self.tx.clone().expect("sender taken only by finish")
    }

    /// Sends one message, waiting if the recorder is behind.
    pub fn send(&self, message: Message) {
        if let Some(tx) = &self.tx {
            // A closed channel means the recorder thread died; finish() reports it.
            let _ = tx.send(message);
        }
    }

    /// Closes the channel, waits for the recorder to write everything and close the file.
    pub fn finish(mut self) -> Result<RecordingSummary, RecorderError> {
        self.close()
    }

    fn close(&mut self) -> Result<RecordingSummary, RecorderError> {
        drop(self.tx.take());
        match self.thread.take() {
            Some(handle) => handle.join().map_err(|_| RecorderError::Crashed)?,
            None => Ok(RecordingSummary::default()),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.close();
    }
}

/// Why the viewer layout could not be made into a blueprint (the SDK's words).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BlueprintError(String);

/// Sends the viewer layout on `rec`'s blueprint stream, with a camera (`EyeControls3D`) for each
/// 3D view whose origin `cameras` names. The Rust SDK has no setter for a view's camera, but a
/// blueprint is Rerun data: the layout is turned into its messages (through a memory stream), the
/// camera rows are added at `view/ID/EyeControls3D` as the Python SDK writes them, and all of it
/// is sent as one blueprint, made active.
fn send_blueprint(
    rec: &rerun::RecordingStream,
    application: &'static str,
    layout: Layout,
    cameras: &[(&'static str, super::Eye)],
) -> Result<(), BlueprintError> {
    use rerun::external::re_log_types::{BlueprintActivationCommand, LogMsg, StoreKind};
    use rerun::external::re_sdk_types::blueprint::archetypes::EyeControls3D;
    let (blueprint, views) = blueprint(layout);
    let (memory, storage) =
        rerun::RecordingStreamBuilder::new(application).memory().map_err(|e| BlueprintError(e.to_string()))?;
    blueprint
        .send(&memory, rerun::blueprint::BlueprintActivation { make_active: true, make_default: true })
        .map_err(|e| BlueprintError(e.to_string()))?;
    memory.flush_blocking().map_err(|e| BlueprintError(e.to_string()))?;
    let mut msgs: Vec<LogMsg> =
        storage.take().into_iter().filter(|m| m.store_id().kind() == StoreKind::Blueprint).collect();
    let store = msgs
        .first()
        .map(|m| m.store_id().clone())
        .ok_or_else(|| BlueprintError("the layout made no blueprint".into()))?;
    for (origin, view) in views {
        let Some((_, eye)) = cameras.iter().find(|(o, _)| *o == origin) else { continue };
        let controls =
            EyeControls3D::new().with_position(eye.position).with_look_target(eye.target).with_eye_up(eye.up);
        let timepoint = [(rerun::external::re_log_types::Timeline::new_sequence("blueprint"), 0)];
        let chunk = re_chunk::Chunk::builder(format!("{view}/EyeControls3D"))
            .with_archetype(re_chunk::RowId::new(), timepoint, &controls)
            .build()
            .map_err(|e| BlueprintError(e.to_string()))?;
        msgs.push(LogMsg::ArrowMsg(store.clone(), chunk.to_arrow_msg().map_err(|e| BlueprintError(e.to_string()))?));
    }
    rec.send_blueprint(msgs, BlueprintActivationCommand { blueprint_id: store, make_active: true, make_default: true });
    Ok(())
}

/// A 3D view, and its blueprint path (for its camera).
fn view3d(
    name: &str,
    origin: &'static str,
    views: &mut Vec<(&'static str, String)>,
) -> rerun::blueprint::ContainerLike {
    let view: rerun::blueprint::ContainerLike =
        rerun::blueprint::Spatial3DView::new(name).with_origin(paths::absolute(origin)).into();
    if let rerun::blueprint::ContainerLike::View(v) = &view {
        views.push((origin, v.blueprint_path().to_string()));
    }
    view
}

/// The viewer layout sent with the recording, and the blueprint path of each 3D view by origin.
fn blueprint(layout: Layout) -> (rerun::blueprint::Blueprint, Vec<(&'static str, String)>) {
    use rerun::blueprint::{Blueprint, Horizontal, Tabs, TextDocumentView, TextLogView, Vertical};
    let mut views = Vec::new();
    let blueprint = match layout {
        Layout::Interface => Blueprint::new(
            Horizontal::new([
                view3d("interface (IBS, ITF)", paths::WORLD, &mut views),
                TextDocumentView::new("summary").with_origin(paths::absolute(paths::SUMMARY)).into(),
            ])
            .with_column_shares([3.0, 1.0]),
        ),
        Layout::Analogy { restarts, hand, joint_groups, landscape, first, step } => Blueprint::new(
            Horizontal::new([
                Vertical::new([
                    view3d("demo (ITF coloured by distance)", paths::DEMO, &mut views),
                    Tabs::new(plot_tabs(restarts, hand, joint_groups, landscape, first, step)).into(),
                ])
                .with_row_shares(if matches!(first, FirstView::Landscape | FirstView::Joints) {
                    [1.0, 2.0]
                } else {
                    [1.0, 1.0]
                })
                .into(),
                Vertical::new([
                    Horizontal::new([
                        Tabs::new({
                            let analogy = view3d("analogy (ITF coloured by error)", paths::WORLD, &mut views);
                            let restarts =
                                view3d("restarts side by side (colour: final loss)", paths::RESTARTS, &mut views);
                            if first == FirstView::Restarts {
                                [restarts, analogy]
                            } else {
                                [analogy, restarts]
                            }
                        })
                        .into(),
                        Vertical::new([
                            rerun::blueprint::Spatial2DView::new("legend")
                                .with_origin(paths::absolute(paths::LEGEND_2D))
                                .with_contents([
                                    paths::absolute(&format!("{}/bars", paths::LEGEND_2D)),
                                    paths::absolute(&format!("{}/labels", paths::LEGEND_2D)),
                                ])
                                .into(),
                            TextDocumentView::new("legend (words)")
                                .with_origin(paths::absolute(&format!("{}/text", paths::LEGEND_2D)))
                                .into(),
                        ])
                        .with_row_shares([1.0, 2.0])
                        .into(),
                    ])
                    .with_column_shares([4.0, 1.0])
                    .into(),
                    Tabs::new([
                        TextDocumentView::new("scores").with_origin(paths::absolute(paths::SCORES)).into(),
                        TextLogView::new("events").with_origin(paths::absolute(paths::LOG)).into(),
                        TextDocumentView::new("provenance").with_origin(paths::absolute(paths::PROVENANCE)).into(),
                        TextDocumentView::new("result").with_origin(paths::absolute(paths::RESULT)).into(),
                    ])
                    .into(),
                ])
                .with_row_shares([3.0, 1.0])
                .into(),
            ])
            .with_column_shares([1.0, 1.6]),
        )
        // Open on the final result; the user scrubs back through the restarts.
        .with_time_panel(
            rerun::blueprint::TimePanel::new()
                .with_timeline("step")
                .with_state(COLLAPSED)
                .with_play_state(rerun::blueprint::components::PlayState::Following),
        ),
        Layout::Library => Blueprint::new(
            Horizontal::new([
                view3d("the winner", paths::LIBRARY_WINNER, &mut views),
                Vertical::new([
                    view3d("every demo's result (hide some in the blueprint panel)", paths::LIBRARY_DEMOS, &mut views),
                    Tabs::new([
                        TextDocumentView::new("ranking").with_origin(paths::absolute(paths::LIBRARY_RANKING)).into(),
                        rerun::blueprint::BarChartView::new("score per demo, in rank order (mm)")
                            .with_origin(paths::absolute(paths::LIBRARY_SCORES))
                            .into(),
                    ])
                    .into(),
                ])
                .with_row_shares([2.0, 1.0])
                .into(),
            ])
            .with_column_shares([1.3, 1.0]),
        ),
    };
    // The panels the layout does not need start collapsed, and the user opens them: the
    // blueprint tree, the selection, and the time panel's streams (its slider and controls stay).
    let blueprint = blueprint
        .with_blueprint_panel(rerun::blueprint::BlueprintPanel::new().with_state(COLLAPSED))
        .with_selection_panel(rerun::blueprint::SelectionPanel::new().with_state(COLLAPSED));
    let blueprint = match layout {
        Layout::Analogy { .. } => blueprint,
        _ => blueprint.with_time_panel(rerun::blueprint::TimePanel::new().with_state(COLLAPSED)),
    };
    (blueprint, views)
}

/// A panel visible, but as small as it can be.
const COLLAPSED: rerun::blueprint::components::PanelState = rerun::blueprint::components::PanelState::Collapsed;

/// The loss plots, one tab each: RINA's total per restart, every restart's final loss as a bar,
/// the terms of the step after it (`step`: DINA or what replaces it), and every series together.
fn loss_views(restarts: usize, hand: bool, step: &str) -> Vec<rerun::blueprint::ContainerLike> {
    use rerun::blueprint::{BarChartView, TimeSeriesView};
    let mut views: Vec<rerun::blueprint::ContainerLike> = vec![
        TimeSeriesView::new("RINA: total per restart")
            .with_origin(paths::absolute(paths::LOSS))
            .with_contents(
                (0..restarts)
                    .map(|k| paths::absolute(&paths::restart_loss(k, "total")))
                    .chain([paths::absolute(paths::CHOSEN)]),
            )
            .into(),
        BarChartView::new("RINA: final loss per restart").with_origin(paths::absolute(paths::RINA_FINAL)).into(),
    ];
    if hand {
        views.push(
            TimeSeriesView::new(format!("{step}: L_ITF, L_PEN, total"))
                .with_origin(paths::absolute(&format!("{}/dina", paths::LOSS)))
                .into(),
        );
    }
    views.push(TimeSeriesView::new("all losses").with_origin(paths::absolute(paths::LOSS)).into());
    views
}

/// The plots' tabs: the losses, then the "why" tabs, the one `first` names in front.
fn plot_tabs(
    restarts: usize,
    hand: bool,
    joint_groups: u8,
    landscape: bool,
    first: FirstView,
    step: &str,
) -> Vec<rerun::blueprint::ContainerLike> {
    let mut tabs: Vec<(&str, rerun::blueprint::ContainerLike)> =
        loss_views(restarts, hand, step).into_iter().map(|v| ("loss", v)).collect();
    tabs.extend(why_views(hand, joint_groups, landscape, step));
    let front = match first {
        FirstView::Landscape => "landscape-rina",
        FirstView::Joints => "joints",
        FirstView::Analogy | FirstView::Restarts => "loss",
    };
    if let Some(k) = tabs.iter().position(|(name, _)| *name == front) {
        let tab = tabs.remove(k);
        tabs.insert(0, tab);
    }
    tabs.into_iter().map(|(_, v)| v).collect()
}

/// The "why" tabs, by name: DINA's joints (one plot per finger), and (when recorded) the loss
/// landscape at RINA's result and at DINA's (a bar chart per degree of freedom, the 2D slice,
/// the summary).
fn why_views(
    hand: bool,
    joint_groups: u8,
    landscape: bool,
    step: &str,
) -> Vec<(&'static str, rerun::blueprint::ContainerLike)> {
    use super::why::joints::GROUPS;
    use rerun::blueprint::{BarChartView, Grid, Spatial2DView, TextDocumentView, TimeSeriesView};
    let mut views: Vec<(&'static str, rerun::blueprint::ContainerLike)> = Vec::new();
    if hand && joint_groups != 0 {
        let plots: Vec<rerun::blueprint::ContainerLike> = GROUPS
            .iter()
            .enumerate()
            .filter(|(k, _)| joint_groups & (1 << k) != 0)
            .map(|(_, g)| {
                TimeSeriesView::new(format!("{g}: % of each joint's range (red: its limits)"))
                    .with_origin(paths::absolute(&format!("{}/{g}", paths::JOINTS)))
                    .into()
            })
            .collect();
        views.push(("joints", Grid::new(plots).with_name(format!("{step}: joints")).into()));
    }
    let phases: &[(&str, &str, &str)] = if !landscape {
        &[]
    } else if hand {
        &[("rina", "RINA", "landscape-rina"), ("dina", step, "landscape-dina")]
    } else {
        &[("rina", "RINA", "landscape-rina")]
    };
    for (phase, title, name) in phases {
        let root = paths::landscape(phase);
        let mut cells: Vec<rerun::blueprint::ContainerLike> = crate::objective::landscape::DOF_NAMES
            .iter()
            .map(|d| {
                let unit = if d.starts_with("rotate") { "deg" } else { "mm" };
                BarChartView::new(format!("{d} ({unit}): total, L_ITF, L_PEN"))
                    .with_origin(paths::absolute(&format!("{root}/{d}")))
                    .into()
            })
            .collect();
        cells.push(
            Spatial2DView::new("2D slice (white: the result)")
                .with_origin(paths::absolute(&format!("{root}/plane")))
                .into(),
        );
        cells.push(
            TextDocumentView::new("is it a minimum?").with_origin(paths::absolute(&format!("{root}/summary"))).into(),
        );
        views.push((name, Grid::new(cells).with_grid_columns(4).with_name(format!("{title}: loss landscape")).into()));
    }
    views
}

/// Starts a viewer from PATH and connects to it; a clear error when there is none.
fn spawn_viewer() -> Result<rerun::sink::GrpcSink, RecorderError> {
    let on_path = std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).any(|dir| dir.join("rerun").is_file()))
        .unwrap_or(false);
    if !on_path {
        return Err(RecorderError::NoViewer(
            "no Rerun viewer ('rerun') on PATH; install it with `pip install rerun-sdk==0.36.3`, or write a file with --record FILE.rrd".into(),
        ));
    }
    let info = rerun::spawn(&rerun::SpawnOptions::default()).map_err(|e| RecorderError::NoViewer(e.to_string()))?;
    let url = format!("rerun+http://127.0.0.1:{}/proxy", info.port);
    match url.parse::<rerun::external::re_uri::RedapUri>() {
        Ok(rerun::external::re_uri::RedapUri::Proxy(uri)) => Ok(rerun::sink::GrpcSink::new(uri)),
        _ => Err(RecorderError::NoViewer(format!("cannot connect to the viewer at {url}"))),
    }
}

/// A gRPC sink to a viewer already running. The connection is made in the background: a viewer
/// that is not there loses the stream (the rerun SDK warns), not the run or its other sinks.
fn connect(url: &str) -> Result<rerun::sink::GrpcSink, RecorderError> {
    Ok(rerun::sink::GrpcSink::new(viewer_uri(url)?))
}

/// Checks a `--connect` URL before any work: that it is a viewer's proxy URL, that its host
/// resolves, and that something listens there (a run streamed to nobody would wait for it at
/// the end).
pub fn check_viewer_url(url: &str) -> Result<(), RecorderError> {
    viewer_uri(url).map(|_| ())
}

fn viewer_uri(url: &str) -> Result<rerun::external::re_uri::ProxyUri, RecorderError> {
    let bad = |reason: &str| RecorderError::BadViewerUrl { url: url.into(), reason: reason.into() };
    match url.parse::<rerun::external::re_uri::RedapUri>() {
        Ok(rerun::external::re_uri::RedapUri::Proxy(uri)) => {
            let host = format!("{}:{}", uri.origin.host, uri.origin.port);
            use std::net::ToSocketAddrs;
            // An IPv6 host is written in brackets in a URL, and without them as an address.
            let name = uri.origin.host.to_string().trim_start_matches('[').trim_end_matches(']').to_string();
            let addr = match (name.as_str(), uri.origin.port).to_socket_addrs() {
                Ok(mut a) => a.next(),
                Err(e) => {
                    return Err(bad(&format!(
                        "the host '{name}' cannot be resolved ({e}); check its name, or give the viewer's address, e.g. rerun+http://127.0.0.1:9876/proxy"
                    )))
                }
            };
            let Some(addr) = addr else {
                return Err(bad(&format!("the host '{name}' resolves to no address; check its name")));
            };
            if std::net::TcpStream::connect_timeout(&addr, std::time::Duration::from_secs(2)).is_err() {
                return Err(bad(&format!(
                    "nothing is listening at {host}; start a viewer first (`rerun`, which prints its URL), or leave out --connect"
                )));
            }
            Ok(uri)
        }
        Ok(_) => Err(bad("not a viewer's proxy URL; it looks like rerun+http://HOST:PORT/proxy")),
        Err(e) => Err(bad(&format!("{e}; a viewer's URL looks like rerun+http://127.0.0.1:9876/proxy"))),
    }
}

/// Creating (and removing) the file up front turns "no such folder" or "read-only disk" into an
/// error before the work starts rather than after it.
fn check_writable(path: &Path) -> Result<(), RecorderError> {
    let unwritable = |reason: String| RecorderError::Unwritable { path: path.into(), reason };
    if path.is_dir() {
        return Err(unwritable("it is a directory".into()));
    }
    let existed = path.exists();
    std::fs::OpenOptions::new().append(true).create(true).open(path).map_err(|e| unwritable(e.to_string()))?;
    if !existed {
        let _ = std::fs::remove_file(path);
    }
    Ok(())
}

/// How long a live viewer gets, at the end, to take the rest of the stream.
const LIVE_FLUSH: std::time::Duration = std::time::Duration::from_secs(10);

fn run(
    file: Option<rerun::RecordingStream>,
    live: Option<(rerun::RecordingStream, String)>,
    rx: Receiver<Message>,
    folders: &[PathBuf],
    failure: &Mutex<Option<String>>,
    (application, layout): (&'static str, Layout),
) -> Result<RecordingSummary, RecorderError> {
    let mut summary = RecordingSummary::default();
    let (mut file_state, mut live_state) = (StreamState::default(), StreamState::default());
    let mut first_error = None;
    let mut live_error = None;
    for message in rx {
        summary.messages += 1;
        if summary.messages % DISK_CHECK_EVERY == 0 {
            for folder in folders {
                if let Some(free) = free_bytes(folder).filter(|&f| f < MIN_FREE_WHILE_RUNNING) {
                    let mut f = failure.lock().unwrap_or_else(|e| e.into_inner());
                    f.get_or_insert_with(|| {
                        format!(
                            "the disk holding {} is full ({:.1} MB left): the recording cannot be completed",
                            folder.display(),
                            free as f64 / 1e6
                        )
                    });
                }
            }
        }
        if let Message::Cameras(cameras) = &message {
            // The layout again, with the cameras: it replaces the one sent at the start.
            for rec in file.iter().chain(live.iter().map(|(l, _)| l)) {
                if let Err(e) = send_blueprint(rec, application, layout, cameras) {
                    eprintln!("warning: the recording's cameras: {e}");
                }
            }
            continue;
        }
        match (&file, &live) {
            (Some(f), Some((l, _))) => {
                if let Err(e) = log_one(l, &mut live_state, message.clone()) {
                    live_error.get_or_insert(e);
                }
                if let Err(e) = log_one(f, &mut file_state, message) {
                    first_error.get_or_insert(e);
                }
            }
            (Some(f), None) => {
                if let Err(e) = log_one(f, &mut file_state, message) {
                    first_error.get_or_insert(e);
                }
            }
            (None, Some((l, _))) => {
                if let Err(e) = log_one(l, &mut live_state, message) {
                    live_error.get_or_insert(e);
                }
            }
            (None, None) => {}
        }
    }
    let flushed = file.as_ref().map_or(Ok(()), |f| f.flush_blocking());
    drop(file);
    if let Some((l, name)) = live {
        match l.flush_with_timeout(LIVE_FLUSH) {
            Ok(()) => drop(l),
            Err(e) => {
                eprintln!(
                    "warning: {name} did not take the whole stream ({e}); the recording file, if any, is complete"
                );
                // Dropping it would wait for the viewer for ever; the process ends soon anyway.
                std::mem::forget(l);
            }
        }
        if let Some(e) = live_error {
            eprintln!("warning: streaming to {name}: {e}");
        }
    }
    if let Some(e) = first_error {
        return Err(RecorderError::Logging(e.to_string()));
    }
    flushed.map_err(|e| RecorderError::Logging(e.to_string()))?;
    Ok(summary)
}

/// The archetype of one of the "why" views' messages (plots' styles, arrows, labels, images,
/// curves), with its entity.
fn why_archetype(message: Message) -> Option<(String, Box<dyn rerun::AsComponents>)> {
    Some(match message {
        Message::LineSeries { entity, name, color, width } => (
            entity,
            Box::new(
                rerun::SeriesLines::new()
                    .with_colors([rerun::Color::from_rgb(color[0], color[1], color[2])])
                    .with_widths([width])
                    .with_names([name]),
            ),
        ),
        Message::Arrows { entity, origins, vectors, color, radius } => (
            entity,
            Box::new(
                rerun::Arrows3D::from_vectors(vectors)
                    .with_origins(origins)
                    .with_colors([rerun::Color::from_rgb(color[0], color[1], color[2])])
                    .with_radii([radius]),
            ),
        ),
        Message::Labels { entity, positions, labels, color, radius } => (
            entity,
            Box::new(
                rerun::Points3D::new(positions)
                    .with_labels(labels)
                    .with_colors([rerun::Color::from_rgb(color[0], color[1], color[2])])
                    .with_radii([radius])
                    .with_show_labels(true),
            ),
        ),
        Message::Labels2D { entity, positions, labels, color } => (
            entity,
            Box::new(
                rerun::Points2D::new(positions)
                    .with_labels(labels)
                    .with_colors([rerun::Color::from_rgb(color[0], color[1], color[2])])
                    .with_radii([0.5])
                    .with_show_labels(true),
            ),
        ),
        Message::Image { entity, width, height, rgb } => {
            (entity, Box::new(rerun::Image::from_rgb24(rgb, [width, height])))
        }
        Message::Curve { entity, abscissa, values, color } => (
            entity,
            Box::new(
                rerun::BarChart::new(values)
                    .with_abscissa(abscissa)
                    .with_color(rerun::Color::from_rgb(color[0], color[1], color[2])),
            ),
        ),
        _ => return None,
    })
}

/// A colour bar in 3D: SWATCHES boxes stacked up from `origin`, `length` tall, labelled at
/// its ends and middle.
fn legend_boxes(scale: &crate::colormap::ColorScale, origin: [f32; 3], length: f32) -> rerun::Boxes3D {
    const SWATCHES: usize = 24;
    let h = length / SWATCHES as f32;
    let centers: Vec<[f32; 3]> =
        (0..SWATCHES).map(|k| [origin[0], origin[1], origin[2] + h * (k as f32 + 0.5)]).collect();
    let colors: Vec<rerun::Color> = (0..SWATCHES)
        .map(|k| {
            let v = scale.min + (scale.max - scale.min) * (k as f64 + 0.5) / SWATCHES as f64;
            let [r, g, b] = scale.color(v);
            rerun::Color::from_rgb(r, g, b)
        })
        .collect();
    let mut labels = vec![String::new(); SWATCHES];
    labels[0] = format!("{} {:.1} {}", scale.title, scale.min, scale.unit);
    labels[SWATCHES / 2] = format!("{:.1} {}", 0.5 * (scale.min + scale.max), scale.unit);
    labels[SWATCHES - 1] = format!("{:.1} {}", scale.max, scale.unit);
    rerun::Boxes3D::from_centers_and_half_sizes(centers, vec![[h * 0.8, h * 0.8, h * 0.5]; SWATCHES])
        .with_colors(colors)
        .with_labels(labels)
        .with_fill_mode(rerun::FillMode::Solid)
}

/// What [`log_one`] keeps between the messages of one stream.
struct StreamState {
    /// Whether the clock is [`Clock::Static`].
    is_static: bool,
    normals: super::scene::NormalsSent,
}

impl Default for StreamState {
    fn default() -> Self {
        Self { is_static: true, normals: Default::default() }
    }
}

fn log_one(
    rec: &rerun::RecordingStream,
    state: &mut StreamState,
    message: Message,
) -> rerun::RecordingStreamResult<()> {
    let is_static = state.is_static;
    let log = |entity: &str, archetype: &dyn rerun::AsComponents| {
        if is_static {
            rec.log_static(entity, archetype)
        } else {
            rec.log(entity, archetype)
        }
    };
    match message {
        Message::Clock(Clock::Static) => state.is_static = true,
        Message::Clock(Clock::At(times)) => {
            state.is_static = false;
            for (timeline, t) in times {
                rec.set_time_sequence(timeline, t);
            }
        }
        Message::Mesh { entity, vertices, triangles, color, vertex_colors } => {
            // Vertex normals, so the viewer shades the surface instead of drawing a flat silhouette.
            let normals = super::scene::vertex_normals(&vertices, &triangles);
            let mut mesh = rerun::Mesh3D::new(vertices).with_triangle_indices(triangles).with_vertex_normals(normals);
            mesh = match vertex_colors {
                // The colour's alpha applies to every vertex (a see-through IBS).
                Some(colors) => mesh
                    .with_vertex_colors(
                        colors.into_iter().map(|[r, g, b]| rerun::Color::from_unmultiplied_rgba(r, g, b, color[3])),
                    )
                    .with_albedo_factor(rerun::datatypes::Rgba32::from_unmultiplied_rgba(255, 255, 255, color[3])),
                None => mesh.with_albedo_factor(rerun::datatypes::Rgba32::from_unmultiplied_rgba(
                    color[0], color[1], color[2], color[3],
                )),
            };
            log(&entity, &mesh)?;
        }
        Message::MeshVertices { entity, vertices, triangles, shade } => {
            let normals = state.normals.due(&entity, super::scene::vertex_normals(&vertices, &triangles), shade);
            let mut mesh = rerun::Mesh3D::update_fields().with_vertex_positions(vertices);
            if let Some(normals) = normals {
                mesh = mesh.with_vertex_normals(normals);
            }
            log(&entity, &mesh)?;
        }
        Message::Points { entity, positions, colors, radius } => {
            let colors: Vec<rerun::Color> =
                colors.into_iter().map(|[r, g, b]| rerun::Color::from_rgb(r, g, b)).collect();
            log(&entity, &rerun::Points3D::new(positions).with_colors(colors).with_radii([radius]))?;
        }
        Message::Legend { entity, scale, origin, length } => log(&entity, &legend_boxes(&scale, origin, length))?,
        Message::Document { entity, markdown } => {
            log(&entity, &rerun::TextDocument::new(markdown).with_media_type(rerun::MediaType::markdown()))?;
        }
        Message::Event { entity, level, text } => {
            let level = match level {
                Level::Info => rerun::TextLogLevel::INFO,
                Level::Warn => rerun::TextLogLevel::WARN,
                Level::Error => rerun::TextLogLevel::ERROR,
            };
            log(&entity, &rerun::TextLog::new(text).with_level(level))?;
        }
        Message::Scalar { entity, value } => log(&entity, &rerun::Scalars::new([value]))?,
        Message::ScalarColumn { entity, steps, iterations, log_times, values } => {
            let indexes = [
                rerun::TimeColumn::new_sequence("step", steps),
                rerun::TimeColumn::new_sequence("iteration", iterations),
                rerun::TimeColumn::new_timestamp_nanos_since_epoch("log_time", log_times),
            ];
            rec.send_columns(entity, indexes, rerun::Scalars::new(values).columns_of_unit_batches()?)?;
        }
        Message::Transform { entity, rotation, translation } => {
            let m = rerun::datatypes::Mat3x3([
                rotation[0][0],
                rotation[1][0],
                rotation[2][0],
                rotation[0][1],
                rotation[1][1],
                rotation[2][1],
                rotation[0][2],
                rotation[1][2],
                rotation[2][2],
            ]);
            log(&entity, &rerun::Transform3D::from_translation_mat3x3(translation, m))?;
        }
        Message::Clear { entity } => log(&entity, &rerun::Clear::flat())?,
        Message::Bars { entity, values } => log(&entity, &rerun::BarChart::new(values))?,
        Message::MarkerSeries { entity, name } => log(
            &entity,
            &rerun::SeriesPoints::new()
                .with_markers([rerun::components::MarkerShape::Diamond])
                .with_marker_sizes([6.0])
                .with_names([name]),
        )?,
        m @ (Message::LineSeries { .. }
        | Message::Arrows { .. }
        | Message::Labels { .. }
        | Message::Labels2D { .. }
        | Message::Image { .. }
        | Message::Curve { .. }) => {
            if let Some((entity, archetype)) = why_archetype(m) {
                log(&entity, archetype.as_ref())?;
            }
        }
        // Handled by the recorder loop (the layout is sent again).
        Message::Cameras(_) => {}
        Message::Batch(messages) => {
            for m in messages {
                log_one(rec, state, m)?;
            }
        }
    }
    Ok(())
}
