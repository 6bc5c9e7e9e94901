//! Turns computed results into recorder messages: entity layout, colours and legends live here,
//! not in the computation.
//!
//! Entity layout: `world/anchor`, `world/source` (meshes), `world/samples/{anchor,source}`,
//! `world/ibs` (IBS coloured by distance to the objects), `world/itf` (ITF points coloured by
//! distance to the source), `world/legend/*` (colour bars beside the scene), `summary`
//! (markdown), `log` (text events).

use super::messages::{Clock, Message};
use crate::colormap::ColorScale;
use crate::geometry::{bounding_box, Point3};
use crate::interface::Interaction;
use crate::mesh::Mesh;

pub const ANCHOR_COLOR: [u8; 4] = [150, 165, 190, 255];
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

    vec![
        Message::Clock(Clock::Static),
        mesh_message("world/anchor", anchor, ANCHOR_COLOR),
        mesh_message("world/source", source, SOURCE_COLOR),
        Message::Points {
            entity: "world/samples/anchor".into(),
            positions: f32s(&interaction.anchor_samples.points),
            colors: vec![[70, 90, 140]],
            radius: radius * 0.5,
        },
        Message::Points {
            entity: "world/samples/source".into(),
            positions: f32s(&interaction.source_samples.points),
            colors: vec![[160, 100, 40]],
            radius: radius * 0.5,
        },
        Message::Mesh {
            entity: "world/ibs".into(),
            vertices: f32s(&ibs.vertices),
            triangles: ibs.triangles.clone(),
            color: [255, 255, 255, 255],
            vertex_colors: Some(ibs_mm.iter().map(|&d| ibs_scale.color(d)).collect()),
        },
        Message::Points {
            entity: "world/itf".into(),
            positions: f32s(&itf.points),
            colors: itf_mm.iter().map(|&d| itf_scale.color(d)).collect(),
            radius,
        },
        Message::Legend {
            entity: "world/legend/itf".into(),
            scale: itf_scale.clone(),
            origin: legend_at(0.0),
            length: size * 0.5,
        },
        Message::Legend {
            entity: "world/legend/ibs".into(),
            scale: ibs_scale.clone(),
            origin: legend_at(1.0),
            length: size * 0.5,
        },
        Message::Document { entity: "summary".into(), markdown: summary + &legend_text(&[&itf_scale, &ibs_scale]) },
    ]
}

fn legend_text(scales: &[&ColorScale]) -> String {
    let mut s = String::from("\n\n## Colour scales (Turbo: blue = low, red = high)\n");
    for scale in scales {
        s += &format!("- **{}**: {:.2} to {:.2} {}\n", scale.title, scale.min, scale.max, scale.unit);
    }
    s
}
