//! The legend, a 2D view beside the analogy: the colour scales as bars with their values, and
//! the force arrows' colours and scale. Flat, so its labels never collide with the scene.

use crate::colormap::ColorScale;
use crate::recorder::{paths, Message};

const WIDTH: usize = 256;
const BAR: usize = 18;
/// Rows per scale: the title, the bar, the values.
const BLOCK: usize = 64;

/// The bars of `scales` stacked in one image (`legend/bars`), their titles and values as labels
/// (`legend/labels`), and the legend's text (`legend/text`, with `notes` after the scales).
pub fn messages(scales: &[ColorScale], notes: &str) -> Vec<Message> {
    let height = BLOCK * scales.len().max(1);
    let mut rgb = vec![255u8; 3 * WIDTH * height];
    let (mut positions, mut labels) = (Vec::new(), Vec::new());
    for (k, s) in scales.iter().enumerate() {
        let top = k * BLOCK + 16;
        for row in top..top + BAR {
            for col in 0..WIDTH {
                let v = s.min + (s.max - s.min) * col as f64 / (WIDTH - 1) as f64;
                let at = 3 * (row * WIDTH + col);
                rgb[at..at + 3].copy_from_slice(&s.color(v));
            }
        }
        let y = |r: usize| r as f32;
        positions.push([0.0, y(top - 8)]);
        labels.push(s.title.clone());
        for (frac, x) in [(0.0, 0.0), (0.5, WIDTH as f32 * 0.5), (1.0, WIDTH as f32 - 1.0)] {
            positions.push([x, y(top + BAR + 10)]);
            labels.push(format!("{:.1} {}", s.min + (s.max - s.min) * frac, s.unit));
        }
    }
    let mut text = String::from("# Legend\n\n");
    for s in scales {
        text += &format!("- **{}**: {:.2} to {:.2} {} (Turbo: blue low, red high)\n", s.title, s.min, s.max, s.unit);
    }
    text += notes;
    vec![
        Message::Image {
            entity: format!("{}/bars", paths::LEGEND_2D),
            width: WIDTH as u32,
            height: height as u32,
            rgb,
        },
        Message::Labels2D { entity: format!("{}/labels", paths::LEGEND_2D), positions, labels, color: [20, 20, 20] },
        Message::Document { entity: format!("{}/text", paths::LEGEND_2D), markdown: text },
    ]
}
