//! Turns computed results into recorder messages: entity layout, colours and legends live here,
//! not in the computation.
//!
//! Entity layout: `world/anchor`, `world/source` (meshes), `world/samples/{anchor,source}`,
//! `world/ibs` (IBS coloured by distance to the objects), `world/itf` (ITF points coloured by
//! distance to the source), `world/legend/*` (colour bars beside the scene), `summary`
//! (markdown), `log` (text events).

use super::messages::{Clock, Message};
use super::paths;
use crate::colormap::ColorScale;
use crate::geometry::{bounding_box, Point3};
use crate::interface::Interaction;
use crate::mesh::Mesh;
use crate::optimise::{DinaSnapshot, Snapshot};

pub const ANCHOR_COLOR: [u8; 4] = [150, 165, 190, 255];
/// Contact colours: in contact in the result and in the demo, in the result only, in the demo only.
pub const CONTACT_BOTH: [u8; 3] = [40, 200, 80];
pub const CONTACT_RESULT_ONLY: [u8; 3] = [250, 140, 20];
pub const CONTACT_DEMO_ONLY: [u8; 3] = [70, 110, 245];

/// A camera on an anchor and the object it holds: from the anchor's side (the anchor in front of
/// the object), turned a little to the side and above, far enough for the whole interaction to
/// be in view. "Above" is
/// world +z made perpendicular to the line of sight (+y when they are parallel).
pub fn camera(anchor: &[Point3<f64>], object: &[Point3<f64>]) -> super::Eye {
    use nalgebra::Vector3;
    let centroid = |v: &[Point3<f64>]| v.iter().map(|p| p.coords).sum::<Vector3<f64>>() / v.len().max(1) as f64;
    let (lo, hi) = bounding_box(anchor.iter().chain(object)).unwrap_or_default();
    let center = (lo.coords + hi.coords) * 0.5;
    let radius = ((hi - lo).norm() * 0.5).max(1e-3);
    let dir = (centroid(anchor) - centroid(object)).try_normalize(1e-9).unwrap_or_else(Vector3::x);
    let up = [Vector3::z(), Vector3::y()]
        .into_iter()
        .find_map(|u| (u - dir * u.dot(&dir)).try_normalize(1e-3))
        .unwrap_or_else(Vector3::y);
    // Turned 40 degrees to the side: the anchor stays in front, and the contact between the two
    // comes into view at its edge.
    let side = up.cross(&dir);
    let view = (dir * 40f64.to_radians().cos() + side * 40f64.to_radians().sin()).normalize();
    let eye = center + view * (2.0 * radius) + up * (0.6 * radius);
    let f = |v: Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    super::Eye { position: f(eye), target: f(center), up: f(up) }
}

/// A result's contact against the demo's (same anchor vertices): a point on every vertex in
/// contact in either, coloured by which.
pub fn contact_points(entity: &str, vertices: &[Point3<f64>], result: &[bool], demo: &[bool], radius: f32) -> Message {
    let (mut positions, mut colors) = (Vec::new(), Vec::new());
    for ((v, &r), &d) in vertices.iter().zip(result).zip(demo) {
        let color = match (r, d) {
            (true, true) => CONTACT_BOTH,
            (true, false) => CONTACT_RESULT_ONLY,
            (false, true) => CONTACT_DEMO_ONLY,
            (false, false) => continue,
        };
        positions.push([v.x as f32, v.y as f32, v.z as f32]);
        colors.push(color);
    }
    Message::Points { entity: entity.into(), positions, colors, radius }
}

/// The legend of [`contact_points`]' colours, in words (markdown).
pub fn contact_legend() -> String {
    let hex = |c: [u8; 3]| format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
    format!(
        "Contact (`world/contact`, `demo/contact`: anchor vertices within 2 mm of the object):\n\n\
         - green ({}): in contact in the result and in the demo\n\
         - orange ({}): in the result only\n\
         - blue ({}): in the demo only (in the demo view: the demo's contact)\n",
        hex(CONTACT_BOTH),
        hex(CONTACT_RESULT_ONLY),
        hex(CONTACT_DEMO_ONLY)
    )
}
pub const SOURCE_COLOR: [u8; 4] = [225, 160, 90, 255];

fn f32s(points: &[Point3<f64>]) -> Vec<[f32; 3]> {
    points.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect()
}

pub fn mesh_message(entity: &str, mesh: &Mesh, color: [u8; 4]) -> Message {
    Message::Mesh {
        entity: entity.into(),
        vertices: f32s(&mesh.vertices),
        triangles: mesh.triangles.clone(),
        color,
        vertex_colors: None,
    }
}

/// Everything `dina itf` records, timeless: both meshes, samples, IBS, ITF and legends.
pub fn itf_scene(
    anchor: &Mesh,
    source: &Mesh,
    interaction: &Interaction,
    ibs_clearance: &[f64],
    summary: String,
) -> Vec<Message> {
    let ibs = &interaction.ibs;
    let itf = &interaction.itf;
    let mm = |v: &[f64]| v.iter().map(|d| d * 1000.0).collect::<Vec<_>>();
    let itf_mm = mm(&itf.distance);
    let ibs_mm = mm(ibs_clearance);
    let itf_scale = ColorScale::for_values("ITF distance to source", "mm", &itf_mm, 1.0);
    let ibs_scale = ColorScale::for_values("IBS distance to objects", "mm", &ibs_mm, 1.0);

    let (lo, hi) = bounding_box(anchor.vertices.iter().chain(&source.vertices)).unwrap_or_default();
    let size = (hi - lo).norm() as f32;
    let radius = (size * 0.0015).max(1e-5);
    let legend_at = |k: f32| [hi.x as f32 + size * (0.08 + 0.08 * k), lo.y as f32, lo.z as f32];

    let mut messages = vec![Message::Clock(Clock::Static)];
    messages.extend(interaction_messages(paths::WORLD, anchor, source, &itf.points, &itf_mm, &itf_scale, radius));
    messages.extend([
        Message::Points {
            entity: paths::SAMPLES_ANCHOR.into(),
            positions: f32s(&interaction.anchor_samples.points),
            colors: vec![[70, 90, 140]],
            radius: radius * 0.5,
        },
        Message::Points {
            entity: paths::SAMPLES_SOURCE.into(),
            positions: f32s(&interaction.source_samples.points),
            colors: vec![[160, 100, 40]],
            radius: radius * 0.5,
        },
        Message::Mesh {
            entity: paths::IBS.into(),
            vertices: f32s(&ibs.vertices),
            triangles: ibs.triangles.clone(),
            color: [255, 255, 255, 255],
            vertex_colors: Some(ibs_mm.iter().map(|&d| ibs_scale.color(d)).collect()),
        },
        Message::Legend {
            entity: paths::LEGEND_ITF.into(),
            scale: itf_scale.clone(),
            origin: legend_at(0.0),
            length: size * 0.5,
        },
        Message::Legend {
            entity: paths::LEGEND_IBS.into(),
            scale: ibs_scale.clone(),
            origin: legend_at(1.0),
            length: size * 0.5,
        },
        Message::Document {
            entity: paths::SUMMARY.into(),
            markdown: summary + &legend_text(&[&itf_scale, &ibs_scale]),
        },
    ]);
    messages
}

/// An interaction under `prefix`: the two meshes and the ITF points coloured by `values`.
fn interaction_messages(
    prefix: &str,
    anchor: &Mesh,
    other: &Mesh,
    itf: &[Point3<f64>],
    values: &[f64],
    scale: &ColorScale,
    radius: f32,
) -> [Message; 3] {
    [
        mesh_message(&format!("{prefix}/anchor"), anchor, ANCHOR_COLOR),
        mesh_message(&format!("{prefix}/source"), other, SOURCE_COLOR),
        Message::Points {
            entity: format!("{prefix}/itf"),
            positions: f32s(itf),
            colors: values.iter().map(|&d| scale.color(d)).collect(),
            radius,
        },
    ]
}

fn legend_text(scales: &[&ColorScale]) -> String {
    let mut s = String::from("\n\n## Colour scales (Turbo: blue = low, red = high)\n");
    for scale in scales {
        s += &format!("- **{}**: {:.2} to {:.2} {}\n", scale.title, scale.min, scale.max, scale.unit);
    }
    s
}

/// Fixed colour scale of the ITF errors |d(p, O_s) - d(T p, O_t)| during the optimisation, so
/// colours mean the same at every step.
pub const ITF_ERROR_SCALE_MM: f64 = 10.0;

/// One iteration's loss terms under `entity(term)`, in the order of [`paths::LOSS_TERMS`].
pub fn loss_values(entity: impl Fn(&str) -> String, t: &crate::objective::LossTerms) -> [(String, f64); 3] {
    let values = [t.itf, t.pen, t.total];
    std::array::from_fn(|k| (entity(paths::LOSS_TERMS[k]), values[k]))
}

/// Area-weighted vertex normals of a triangle mesh (zero for unused vertices).
pub fn vertex_normals(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut n = vec![nalgebra::Vector3::<f32>::zeros(); vertices.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| nalgebra::Vector3::from(vertices[i as usize]));
        let face = (b - a).cross(&(c - a));
        for &i in t {
            n[i as usize] += face;
        }
    }
    n.iter().map(|v| v.try_normalize(0.0).unwrap_or_default().into()).collect()
}

/// How far (degrees) a vertex normal of DINA's hand may turn before the hand is sent with its
/// normals again ([`NormalsSent`]): a shading error no one sees.
pub const NORMALS_TURN_DEG: f32 = 3.0;

/// Whether a unit normal of `now` is more than `degrees` from its counterpart in `last` (a zero
/// normal, an unused or degenerate vertex, turns nothing).
pub fn turned_beyond(last: &[[f32; 3]], now: &[[f32; 3]], degrees: f32) -> bool {
    let cos = degrees.to_radians().cos();
    let dot = |a: &[f32; 3], b: &[f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    last.len() != now.len() || last.iter().zip(now).any(|(a, b)| dot(a, a) > 0.5 && dot(b, b) > 0.5 && dot(a, b) < cos)
}

/// Scalar series gathered over several iterations and sent as one column per entity
/// ([`Message::ScalarColumn`]) rather than a row per entity and iteration: a row costs Rerun
/// about as much whether it holds one value or many, and DINA's losses and joint angles are
/// about 27 series an iteration.
#[derive(Debug, Default)]
pub struct ScalarColumns {
    /// One per entity, in the order first seen.
    columns: Vec<Column>,
}

/// One entity's series: its values at their steps, iterations and log times.
#[derive(Debug)]
struct Column {
    entity: String,
    steps: Vec<i64>,
    iterations: Vec<i64>,
    log_times: Vec<i64>,
    values: Vec<f64>,
}

impl ScalarColumns {
    /// `value` of `entity` at `step` (the `step` timeline), `iteration` and `log_time`
    /// (nanoseconds since the Unix epoch).
    pub fn push(&mut self, entity: String, [step, iteration, log_time]: [i64; 3], value: f64) {
        let k = match self.columns.iter().position(|c| c.entity == entity) {
            Some(k) => k,
            None => {
                let (steps, iterations, log_times, values) = Default::default();
                self.columns.push(Column { entity, steps, iterations, log_times, values });
                self.columns.len() - 1
            }
        };
        let c = &mut self.columns[k];
        c.steps.push(step);
        c.iterations.push(iteration);
        c.log_times.push(log_time);
        c.values.push(value);
    }

    /// Everything gathered, one message per entity; empties the buffer.
    pub fn take(&mut self) -> Vec<Message> {
        std::mem::take(&mut self.columns)
            .into_iter()
            .map(|c| Message::ScalarColumn {
                entity: c.entity,
                steps: c.steps,
                iterations: c.iterations,
                log_times: c.log_times,
                values: c.values,
            })
            .collect()
    }
}

/// Each entity's normals as the viewer last received them (one per stream). DINA's hand goes
/// at every recorded iteration with its positions and, only when one of its normals has turned
/// more than [`NORMALS_TURN_DEG`] since they were last sent, its normals: they only shade it,
/// and they are half of the bytes of each iteration's hand, the largest part of a recording.
#[derive(Debug, Default)]
pub struct NormalsSent {
    last: std::collections::HashMap<String, Vec<[f32; 3]>>,
}

impl NormalsSent {
    /// `normals` of `entity` if they are to be sent as `shade` says, else `None`.
    pub fn due(&mut self, entity: &str, normals: Vec<[f32; 3]>, shade: super::Shade) -> Option<Vec<[f32; 3]>> {
        let due = shade == super::Shade::Always
            || self.last.get(entity).is_none_or(|last| turned_beyond(last, &normals, NORMALS_TURN_DEG));
        due.then(|| {
            self.last.insert(entity.to_string(), normals.clone());
            normals
        })
    }
}

fn rows(m: &nalgebra::Matrix3<f64>) -> [[f32; 3]; 3] {
    [0, 1, 2].map(|r| [0, 1, 2].map(|c| m[(r, c)] as f32))
}

/// How the rigid phase is shown. Entities: `demo/*` (the demo, timeless: anchor, source, ITF
/// coloured by its distance to the source, IBS), `world/target`, `world/anchor` (its mesh once,
/// then its pose every step), `world/itf` (ITF points coloured by error), `world/ibs` (the IBS
/// of the current interaction), `loss/restart_K/{L_ITF,L_PEN,total}`, `log` (events).
/// Timelines: `step` runs through all restarts (restart K owns steps K * iterations ..), then
/// RINA's result, then DINA's iterations; `iteration` restarts at 0 with each restart and
/// with DINA. During DINA, `world/anchor` holds the deformed hand's vertices (world
/// coordinates, identity transform) and the losses go to `loss/dina/*`.
#[derive(Clone)]
pub struct RinaView {
    pub itf_points: Vec<Point3<f64>>,
    pub itf_demo: Vec<f64>,
    /// DINA's ITF points' demo distances (a denser set than RINA's, see `dina_max_itf_points`).
    pub dina_itf_demo: Vec<f64>,
    pub timeline: crate::pipeline::run::Timeline,
    pub radius: f32,
    /// The force arrows' length per unit of gradient (metres), fixed for the run.
    pub force_scale: f64,
    /// The hand's triangles (a hand anchor), for the normals of the deformed mesh.
    pub hand_triangles: Option<std::sync::Arc<Vec<[u32; 3]>>>,
}

impl RinaView {
    pub fn step(&self, restart: usize, iteration: usize) -> i64 {
        self.timeline.step(restart, iteration)
    }

    fn clock(&self, restart: usize, iteration: usize) -> Message {
        Message::Clock(Clock::At(vec![("step", self.step(restart, iteration)), ("iteration", iteration as i64)]))
    }

    /// The clock at restart `restart`'s iteration (the RINA result is at restart = restarts).
    pub fn clock_at(&self, restart: usize, iteration: usize) -> Message {
        self.clock(restart, iteration)
    }

    /// The clock at DINA's iteration.
    pub fn dina_clock_at(&self, iteration: usize) -> Message {
        self.dina_clock(iteration)
    }

    /// The radius ITF points are drawn with.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// DINA's iteration i comes right after RINA's result.
    pub fn dina_step(&self, iteration: usize) -> i64 {
        self.timeline.dina_step(iteration)
    }

    fn dina_clock(&self, iteration: usize) -> Message {
        Message::Clock(Clock::At(vec![("step", self.dina_step(iteration)), ("iteration", iteration as i64)]))
    }

    /// One DINA iteration: the deformed hand (its normals once they have turned, see
    /// [`NormalsSent`]) and its ITF points (world) coloured by error. Its losses go as columns
    /// ([`ScalarColumns`]).
    pub fn dina_iteration(&self, s: &DinaSnapshot, itf_world: &[Point3<f64>]) -> Message {
        let mut batch = vec![self.dina_clock(s.iteration)];
        batch.extend(self.deformed(s, itf_world, super::Shade::WhenTurned));
        Message::Batch(batch)
    }

    /// DINA's result, one step after its last iteration.
    pub fn dina_result(&self, s: &DinaSnapshot, itf_world: &[Point3<f64>]) -> Message {
        let mut batch = vec![self.dina_clock(s.iteration)];
        batch.extend(self.deformed(s, itf_world, super::Shade::Always));
        Message::Batch(batch)
    }

    /// The deformed hand (its normals as `shade` says) and its ITF points.
    fn deformed(&self, s: &DinaSnapshot, itf_world: &[Point3<f64>], shade: super::Shade) -> Vec<Message> {
        let scale = ColorScale::new("ITF error", "mm", 0.0, ITF_ERROR_SCALE_MM);
        let colors = s
            .itf_distance
            .iter()
            .zip(&self.dina_itf_demo)
            .map(|(d, d0)| scale.color((d - d0).abs() * 1000.0))
            .collect();
        let mut out = vec![Message::Transform {
            entity: paths::ANCHOR.into(),
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            translation: [0.0; 3],
        }];
        if let Some(triangles) = &self.hand_triangles {
            out.push(Message::MeshVertices {
                entity: paths::ANCHOR.into(),
                vertices: f32s(&s.vertices),
                triangles: triangles.clone(),
                shade,
            });
        }
        out.push(Message::Points {
            entity: paths::ITF.into(),
            positions: f32s(itf_world),
            colors,
            radius: self.radius,
        });
        out
    }

    /// An event at DINA's iteration i.
    pub fn dina_event(&self, iteration: usize, level: super::Level, text: String) -> Message {
        Message::Batch(vec![self.dina_clock(iteration), Message::Event { entity: paths::LOG.into(), level, text }])
    }

    /// The IBS at DINA's iteration i (see [`Self::ibs`]).
    pub fn dina_ibs(
        &self,
        iteration: usize,
        ibs: &crate::interface::Ibs,
        anchor_samples: &[Point3<f64>],
        clip: f64,
    ) -> Message {
        Message::Batch(vec![self.dina_clock(iteration), ibs_mesh(ibs, anchor_samples, clip)])
    }

    /// The colour scales of the run's views: the ITF error (fixed) and the demo's ITF distance.
    pub fn scales(&self, demo: &Interaction) -> [ColorScale; 2] {
        let mm: Vec<f64> = demo.itf.distance.iter().map(|d| d * 1000.0).collect();
        [
            ColorScale::new("ITF error (analogy)", "mm", 0.0, ITF_ERROR_SCALE_MM),
            ColorScale::for_values("ITF distance (demo)", "mm", &mm, 1.0),
        ]
    }

    /// Timeless context: the demo and the target, the anchor's mesh (the legend is a 2D view,
    /// [`super::why::legend`]).
    pub fn setup_messages(&self, anchor: &Mesh, source: &Mesh, target: &Mesh, demo: &Interaction) -> Vec<Message> {
        let [_, demo_scale] = self.scales(demo);
        let mm: Vec<f64> = demo.itf.distance.iter().map(|d| d * 1000.0).collect();
        let mut messages = vec![Message::Clock(Clock::Static)];
        messages.extend(interaction_messages(
            paths::DEMO,
            anchor,
            source,
            &demo.itf.points,
            &mm,
            &demo_scale,
            self.radius,
        ));
        messages.extend([
            mesh_message(paths::TARGET, target, SOURCE_COLOR),
            // At step 0, not static: a deforming hand replaces its vertices later.
            self.clock(0, 0),
            mesh_message(paths::ANCHOR, anchor, ANCHOR_COLOR),
        ]);
        messages
    }

    /// One optimiser iteration: the anchor's pose, the ITF errors, the loss terms.
    pub fn iteration(&self, s: &Snapshot) -> Message {
        let mut batch = vec![self.clock(s.restart, s.iteration)];
        batch.extend(self.pose(s));
        let losses = loss_values(|t| paths::restart_loss(s.restart, t), &s.terms);
        batch.extend(losses.map(|(entity, value)| Message::Scalar { entity, value }));
        Message::Batch(batch)
    }

    /// The chosen result, one step after the last restart: its pose and ITF errors.
    pub fn result(&self, s: &Snapshot) -> Message {
        let mut batch = vec![self.clock(s.restart, s.iteration)];
        batch.extend(self.pose(s));
        Message::Batch(batch)
    }

    fn pose(&self, s: &Snapshot) -> [Message; 2] {
        let scale = ColorScale::new("ITF error", "mm", 0.0, ITF_ERROR_SCALE_MM);
        let positions: Vec<Point3<f64>> = self.itf_points.iter().map(|p| s.pose.apply(p)).collect();
        let colors =
            s.itf_distance.iter().zip(&self.itf_demo).map(|(d, d0)| scale.color((d - d0).abs() * 1000.0)).collect();
        let m = s.pose.matrix();
        let rotation = m.fixed_view::<3, 3>(0, 0).into_owned();
        [
            Message::Transform {
                entity: paths::ANCHOR.into(),
                rotation: rows(&rotation),
                translation: [m[(0, 3)] as f32, m[(1, 3)] as f32, m[(2, 3)] as f32],
            },
            Message::Points { entity: paths::ITF.into(), positions: f32s(&positions), colors, radius: self.radius },
        ]
    }

    /// The IBS of the interaction at one iteration, coloured by the distance of each vertex to
    /// its generating samples (equal, by definition, for the anchor's and the target's). Only
    /// the part within `clip` (metres) of the objects is shown: the rest runs out to the
    /// bounding shell and would hide the objects.
    pub fn ibs(
        &self,
        restart: usize,
        iteration: usize,
        ibs: &crate::interface::Ibs,
        anchor_samples: &[Point3<f64>],
        clip: f64,
    ) -> Message {
        Message::Batch(vec![self.clock(restart, iteration), ibs_mesh(ibs, anchor_samples, clip)])
    }

    /// The IBS of a result (RINA's at `dina_iteration = None`, else DINA's at that iteration):
    /// under [`paths::RESULT_IBS`], `world/ibs` cleared, so that it does not hide the hand.
    pub fn result_ibs(
        &self,
        dina_iteration: Option<usize>,
        ibs: &crate::interface::Ibs,
        anchor_samples: &[Point3<f64>],
        clip: f64,
    ) -> Message {
        let clock = match dina_iteration {
            None => self.clock(self.timeline.restarts, 0),
            Some(i) => self.dina_clock(i),
        };
        let mesh = match ibs_mesh(ibs, anchor_samples, clip) {
            Message::Mesh { vertices, triangles, color, vertex_colors, .. } => {
                Message::Mesh { entity: paths::RESULT_IBS.into(), vertices, triangles, color, vertex_colors }
            }
            other => other,
        };
        Message::Batch(vec![clock, Message::Clear { entity: paths::IBS.into() }, mesh])
    }

    pub fn event(&self, restart: usize, iteration: usize, level: super::Level, text: String) -> Message {
        Message::Batch(vec![self.clock(restart, iteration), Message::Event { entity: paths::LOG.into(), level, text }])
    }
}

/// The IBS as a see-through mesh at `world/ibs`, coloured by the distance of each vertex to its
/// generating samples, clipped to `clip` of the objects (see [`RinaView::ibs`]).
fn ibs_mesh(ibs: &crate::interface::Ibs, anchor_samples: &[Point3<f64>], clip: f64) -> Message {
    let mut dist = vec![0.0; ibs.vertices.len()];
    for (t, tri) in ibs.triangles.iter().enumerate() {
        let a = anchor_samples[ibs.pairs[t][0] as usize];
        for &v in tri {
            dist[v as usize] = (ibs.vertices[v as usize] - a).norm();
        }
    }
    // Keep the triangles within the clip, and only the vertices they use (the rest of the
    // IBS runs out to the shell and would only make the recording larger).
    let mut index = vec![u32::MAX; ibs.vertices.len()];
    let mut kept = Vec::new();
    let mut triangles = Vec::new();
    for t in ibs.triangles.iter().filter(|t| t.iter().all(|&v| dist[v as usize] <= clip)) {
        triangles.push(t.map(|v| {
            if index[v as usize] == u32::MAX {
                index[v as usize] = kept.len() as u32;
                kept.push(v as usize);
            }
            index[v as usize]
        }));
    }
    let scale = ColorScale::new("IBS distance", "mm", 0.0, clip * 1000.0);
    Message::Mesh {
        entity: paths::IBS.into(),
        vertices: kept.iter().map(|&v| ibs.vertices[v]).map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect(),
        triangles,
        color: [255, 255, 255, 110],
        vertex_colors: Some(kept.iter().map(|&v| scale.color(dist[v] * 1000.0)).collect()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorder::Shade;

    /// The unit vector at `degrees` from +z towards +x.
    fn tilted(degrees: f32) -> [f32; 3] {
        let a = degrees.to_radians();
        [a.sin(), 0.0, a.cos()]
    }

    #[test]
    fn a_normal_turns_beyond_the_limit_only_past_it() {
        let last = vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
        for (degrees, beyond) in [(0.0, false), (2.9, false), (3.1, true), (90.0, true), (180.0, true)] {
            let now = vec![tilted(degrees), [1.0, 0.0, 0.0]];
            assert_eq!(turned_beyond(&last, &now, 3.0), beyond, "{degrees} degrees");
        }
        // A zero normal (an unused vertex) turns nothing, either way round.
        assert!(!turned_beyond(&[[0.0; 3]], &[[1.0, 0.0, 0.0]], 3.0));
        assert!(!turned_beyond(&[[1.0, 0.0, 0.0]], &[[0.0; 3]], 3.0));
        // Another vertex count is another mesh.
        assert!(turned_beyond(&last, &last[..1], 3.0));
    }

    #[test]
    fn normals_go_first_then_only_once_they_have_turned_and_always_when_asked() {
        let mut sent = NormalsSent::default();
        let n = |degrees: f32| vec![tilted(degrees)];
        assert_eq!(sent.due("hand", n(0.0), Shade::WhenTurned), Some(n(0.0)), "the first ones");
        assert_eq!(sent.due("hand", n(2.0), Shade::WhenTurned), None);
        // Measured from the last ones sent, not the last ones seen: 2 + 2 degrees is due.
        assert_eq!(sent.due("hand", n(4.0), Shade::WhenTurned), Some(n(4.0)));
        assert_eq!(sent.due("hand", n(5.0), Shade::WhenTurned), None);
        assert_eq!(sent.due("hand", n(5.0), Shade::Always), Some(n(5.0)));
        // Each entity on its own.
        assert_eq!(sent.due("other", n(5.0), Shade::WhenTurned), Some(n(5.0)));
    }

    #[test]
    fn scalar_columns_keep_each_entitys_values_with_their_steps_in_order() {
        let mut c = ScalarColumns::default();
        assert!(c.take().is_empty());
        c.push("a".into(), [10, 0, 7], 1.0);
        c.push("b".into(), [10, 0, 7], 2.0);
        c.push("a".into(), [11, 1, 9], 3.0);
        let column = |entity: &str, steps: Vec<i64>, iterations: Vec<i64>, log_times: Vec<i64>, values: Vec<f64>| {
            Message::ScalarColumn { entity: entity.into(), steps, iterations, log_times, values }
        };
        assert_eq!(
            c.take(),
            vec![
                column("a", vec![10, 11], vec![0, 1], vec![7, 9], vec![1.0, 3.0]),
                column("b", vec![10], vec![0], vec![7], vec![2.0])
            ]
        );
        assert!(c.take().is_empty(), "taken once");
    }

    #[test]
    fn vertex_normals_of_a_folded_pair_of_triangles_are_their_area_weighted_means() {
        // Two unit right triangles sharing the edge along x, one in z = 0 and one in y = 0.
        let vertices = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [5.0, 5.0, 5.0]];
        let n = vertex_normals(&vertices, &[[0, 1, 2], [0, 3, 1]]);
        let s = std::f32::consts::FRAC_1_SQRT_2;
        for (got, want) in n.iter().zip([[0.0, s, s], [0.0, s, s], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0; 3]]) {
            assert!(got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-6), "{got:?} against {want:?}");
        }
    }
}
