//! What the computation can ask the recorder to show: plain data, no Rerun types.

use crate::colormap::ColorScale;

/// When the following messages happen.
#[derive(Clone, Debug, PartialEq)]
pub enum Clock {
    /// Timeless: shown at every time (inputs, the demo).
    Static,
    /// A point on one or more sequence timelines, e.g. `[("step", 12), ("iteration", 3)]`.
    At(Vec<(&'static str, i64)>),
}

/// Which viewer layout a recording opens with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// `dina itf`: the interface in 3D beside the summary.
    Interface,
    /// `dina run`: the demo beside the analogy, the losses per phase and the event log;
    /// `restarts` RINA restarts, `hand` whether DINA runs, `joint_groups` which of
    /// [`crate::recorder::why::joints::GROUPS`] the hand's dofs fall in (bit k: group k),
    /// `landscape` whether the loss landscape is recorded (its tabs are there only then),
    /// `step` what the result after RINA is called (`DINA`, `one step`, `C_RINA_C`: see
    /// [`crate::pipeline::variant::Variant::articulated_name`]).
    Analogy { restarts: usize, hand: bool, joint_groups: u8, landscape: bool, first: FirstView, step: &'static str },
    /// `dina run --demos`: the winner beside every demo's result, the ranking and the scores.
    Library,
}

/// Which view a `dina run` recording opens on (its tab comes first, and so is shown).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FirstView {
    /// The analogy in 3D, with the loss plots below the demo.
    #[default]
    Analogy,
    /// Every restart's final pose side by side.
    Restarts,
    /// The loss landscape at RINA's result.
    Landscape,
    /// DINA's joint angles against their limits.
    Joints,
}

/// A 3D view's camera: where the eye is, the point it looks at, and which way is up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eye {
    pub position: [f32; 3],
    pub target: [f32; 3],
    pub up: [f32; 3],
}

/// When new vertex positions ([`Message::MeshVertices`]) carry the mesh's normals.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shade {
    /// Always.
    Always,
    /// When one of them has turned more than [`crate::recorder::scene::NORMALS_TURN_DEG`] since
    /// the entity's normals were last sent ([`crate::recorder::scene::NormalsSent`]).
    WhenTurned,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Warn,
    Error,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Message {
    /// Sets the clock for the messages that follow.
    Clock(Clock),
    /// A triangle mesh with one colour (RGBA) or per-vertex colours (RGB, with `color`'s alpha).
    Mesh {
        entity: String,
        vertices: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
        color: [u8; 4],
        vertex_colors: Option<Vec<[u8; 3]>>,
    },
    /// New vertex positions for a mesh logged before (same triangles, which are only used here
    /// for the normals and are not sent again), its normals with them as `shade` says (else the
    /// viewer shades it with the last ones sent).
    MeshVertices { entity: String, vertices: Vec<[f32; 3]>, triangles: std::sync::Arc<Vec<[u32; 3]>>, shade: Shade },
    /// Points with one colour each (or one for all when `colors` has a single entry).
    Points { entity: String, positions: Vec<[f32; 3]>, colors: Vec<[u8; 3]>, radius: f32 },
    /// A colour legend: a bar of swatches with labelled ends, placed at `origin` and running
    /// `length` along +z.
    Legend { entity: String, scale: ColorScale, origin: [f32; 3], length: f32 },
    /// A markdown document (summaries, legends in words).
    Document { entity: String, markdown: String },
    /// A line in the text log.
    Event { entity: String, level: Level, text: String },
    /// One sample of a time series.
    Scalar { entity: String, value: f64 },
    /// One scalar series at many steps at once, sent as one chunk: `values[k]` at `steps[k]` on
    /// the `step` timeline, `iterations[k]` on `iteration` and `log_times[k]` (nanoseconds since
    /// the Unix epoch, when it was gathered) on `log_time`, as a row logged then would be.
    ScalarColumn { entity: String, steps: Vec<i64>, iterations: Vec<i64>, log_times: Vec<i64>, values: Vec<f64> },
    /// A rigid transform of an entity (and its children): x -> rotation x + translation, with
    /// `rotation` given row by row.
    Transform { entity: String, rotation: [[f32; 3]; 3], translation: [f32; 3] },
    /// The cameras of the 3D views, by the entity each view shows (its origin, e.g. `demo`,
    /// `world`): the layout is sent again with them.
    Cameras(Vec<(&'static str, Eye)>),
    /// A time series drawn as markers (not a line), under `name` in the legend.
    MarkerSeries { entity: String, name: String },
    /// A time series drawn as a line of `color` and `width` (points), under `name` in the legend.
    LineSeries { entity: String, name: String, color: [u8; 3], width: f32 },
    /// Arrows from `origins` along `vectors`, one colour for all.
    Arrows { entity: String, origins: Vec<[f32; 3]>, vectors: Vec<[f32; 3]>, color: [u8; 3], radius: f32 },
    /// Points with a text label each, one colour for all.
    Labels { entity: String, positions: Vec<[f32; 3]>, labels: Vec<String>, color: [u8; 3], radius: f32 },
    /// 2D points (pixels of a 2D view) with a text label each, one colour for all.
    Labels2D { entity: String, positions: Vec<[f32; 2]>, labels: Vec<String>, color: [u8; 3] },
    /// An RGB image, row by row from the top (`rgb.len() == 3 * width * height`).
    Image { entity: String, width: u32, height: u32, rgb: Vec<u8> },
    /// A bar chart with the bars at `abscissa`, all of `color`.
    Curve { entity: String, abscissa: Vec<f64>, values: Vec<f64>, color: [u8; 3] },
    /// A bar chart (one bar per value, in order).
    Bars { entity: String, values: Vec<f64> },
    /// Clears an entity from this time on (it disappears from the views until logged again).
    Clear { entity: String },
    /// Messages logged together, in order, with nothing from other senders in between (so a
    /// batch that starts with a [`Message::Clock`] keeps its own time).
    Batch(Vec<Message>),
}
