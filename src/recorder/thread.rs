//! The recorder thread and its handle.

use super::messages::{Clock, Level, Message};
use crossbeam::channel::{bounded, Receiver, Sender};
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

/// Where a recording goes.
#[derive(Clone, Debug)]
pub enum Sink {
    File(PathBuf),
}

#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    #[error("{}: cannot write the recording here ({reason}); check that the folder exists and is writable", .path.display())]
    Unwritable { path: PathBuf, reason: String },
    #[error("writing the recording failed: {0}")]
    Logging(String),
    #[error("the recorder thread stopped unexpectedly")]
    Crashed,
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
}

impl Recorder {
    /// Opens the sink (reporting an unwritable path now, before any computation) and starts the
    /// recorder thread.
    pub fn start(sink: &Sink, application: &'static str) -> Result<Self, RecorderError> {
        let rec = match sink {
            Sink::File(path) => {
                check_writable(path)?;
                rerun::RecordingStreamBuilder::new(application)
                    .save(path)
                    .map_err(|e| RecorderError::Unwritable { path: path.clone(), reason: e.to_string() })?
            }
        };
        let (tx, rx) = bounded(CHANNEL_CAPACITY);
        let thread = std::thread::Builder::new()
            .name("dina-recorder".into())
            .spawn(move || run(rec, rx))
            .map_err(|e| RecorderError::Logging(e.to_string()))?;
        Ok(Self { tx: Some(tx), thread: Some(thread) })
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

fn run(rec: rerun::RecordingStream, rx: Receiver<Message>) -> Result<RecordingSummary, RecorderError> {
    let mut summary = RecordingSummary::default();
    let mut is_static = true;
    let mut first_error = None;
    for message in rx {
        summary.messages += 1;
        if let Err(e) = log_one(&rec, &mut is_static, message) {
            first_error.get_or_insert(e);
        }
    }
    let flushed = rec.flush_blocking();
    drop(rec);
    if let Some(e) = first_error {
        return Err(RecorderError::Logging(e.to_string()));
    }
    flushed.map_err(|e| RecorderError::Logging(e.to_string()))?;
    Ok(summary)
}

fn log_one(rec: &rerun::RecordingStream, is_static: &mut bool, message: Message) -> rerun::RecordingStreamResult<()> {
    let log = |entity: &str, archetype: &dyn rerun::AsComponents| {
        if *is_static {
            rec.log_static(entity, archetype)
        } else {
            rec.log(entity, archetype)
        }
    };
    match message {
        Message::Clock(Clock::Static) => *is_static = true,
        Message::Clock(Clock::At(times)) => {
            *is_static = false;
            for (timeline, t) in times {
                rec.set_time_sequence(timeline, t);
            }
        }
        Message::Mesh { entity, vertices, triangles, color, vertex_colors } => {
            let mut mesh = rerun::Mesh3D::new(vertices).with_triangle_indices(triangles);
            mesh = match vertex_colors {
                Some(colors) => {
                    mesh.with_vertex_colors(colors.into_iter().map(|[r, g, b]| rerun::Color::from_rgb(r, g, b)))
                }
                None => mesh.with_albedo_factor(rerun::datatypes::Rgba32::from_unmultiplied_rgba(
                    color[0], color[1], color[2], color[3],
                )),
            };
            log(&entity, &mesh)?;
        }
        Message::Points { entity, positions, colors, radius } => {
            let colors: Vec<rerun::Color> =
                colors.into_iter().map(|[r, g, b]| rerun::Color::from_rgb(r, g, b)).collect();
            log(&entity, &rerun::Points3D::new(positions).with_colors(colors).with_radii([radius]))?;
        }
        Message::Legend { entity, scale, origin, length } => {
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
            let boxes =
                rerun::Boxes3D::from_centers_and_half_sizes(centers, vec![[h * 0.8, h * 0.8, h * 0.5]; SWATCHES])
                    .with_colors(colors)
                    .with_labels(labels)
                    .with_fill_mode(rerun::FillMode::Solid);
            log(&entity, &boxes)?;
        }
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
    }
    Ok(())
}
