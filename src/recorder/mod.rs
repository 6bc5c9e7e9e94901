//! The recorder: the only code that talks to Rerun.
//!
//! Computation sends plain [`Message`]s over a bounded crossbeam channel; a recorder thread owns
//! the `RecordingStream` and turns them into Rerun archetypes. When the channel is full the sender
//! waits (lossless back-pressure), so a recording never silently drops a step. The recording is
//! flushed and closed when the [`Recorder`] is finished or dropped, on success, error or unwind,
//! so the `.rrd` file is always complete and valid. [`scene`] decides what is shown, [`paths`]
//! names every entity, [`bridge`] follows a running analogy into a recording, [`read`] reads a
//! recording back.

pub mod bridge;
pub mod diff;
pub mod eye;
pub mod messages;
pub mod paths;
pub mod provenance;
pub mod read;
pub mod scene;
pub mod session;
mod thread;
pub mod why;

pub use messages::{Clock, Eye, Layout, Level, Message, Shade};
pub use thread::{check_viewer_url, Recorder, RecorderError, RecordingSummary, Sink};
