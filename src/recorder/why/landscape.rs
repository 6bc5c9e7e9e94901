//! The loss landscape view: at a result, the six 1D slices of L_ITF, L_PEN and the total
//! ([`crate::objective::landscape`]) as bars over the offset (degrees or millimetres), the 2D
//! slice along the two directions of largest curvature as a heat map with the result at its
//! centre, and a summary that says, per slice, where its lowest point is.

use crate::colormap::ColorScale;
use crate::objective::landscape::{Landscape, DOF_NAMES};
use crate::recorder::{paths, Message};

pub const TERM_COLORS: [(&str, [u8; 3]); 3] =
    [("total", [90, 90, 90]), ("L_ITF", [40, 190, 255]), ("L_PEN", [235, 50, 60])];

/// Offsets in the unit a slice is plotted in: degrees for rotations, millimetres for moves.
pub fn abscissa(landscape: &Landscape, dof: usize, offsets: &[f64]) -> Vec<f64> {
    let range = if dof < 3 { landscape.ranges.rotation.to_degrees() } else { landscape.ranges.translation * 1000.0 };
    offsets.iter().map(|o| o * range).collect()
}

/// The slices as bar charts `landscape/PHASE/DOF/TERM`, the plane as `landscape/PHASE/plane`,
/// and the summary `landscape/PHASE/summary`.
pub fn messages(phase: &str, title: &str, landscape: &Landscape) -> Vec<Message> {
    let root = paths::landscape(phase);
    let mut out = Vec::new();
    for (k, s) in landscape.slices.iter().enumerate() {
        let x = abscissa(landscape, k, &s.offsets);
        for (term, color) in TERM_COLORS {
            let values = s
                .terms
                .iter()
                .map(|t| match term {
                    "L_ITF" => t.itf,
                    "L_PEN" => t.pen,
                    _ => t.total,
                })
                .collect();
            out.push(Message::Curve {
                entity: format!("{root}/{}/{term}", DOF_NAMES[k]),
                abscissa: x.clone(),
                values,
                color,
            });
        }
    }
    out.push(plane_image(&format!("{root}/plane"), landscape));
    out.push(Message::Document { entity: format!("{root}/summary"), markdown: summary(title, landscape) });
    out
}

/// The 2D slice's total as a Turbo heat map (row 0 at the top: the largest offset along the
/// second direction), the centre pixel (the result) white.
fn plane_image(entity: &str, landscape: &Landscape) -> Message {
    let p = &landscape.plane;
    let n = p.offsets.len();
    let totals: Vec<f64> = p.terms.iter().map(|t| t.total).collect();
    let lo = totals.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = totals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let scale = ColorScale::new("total", "", lo, hi);
    let mut rgb = Vec::with_capacity(3 * n * n);
    for row in (0..n).rev() {
        for col in 0..n {
            let c = if n % 2 == 1 && row == n / 2 && col == n / 2 {
                [255, 255, 255]
            } else {
                scale.color(totals[row * n + col])
            };
            rgb.extend(c);
        }
    }
    Message::Image { entity: entity.into(), width: n as u32, height: n as u32, rgb }
}

/// Where each slice is lowest, against the result at its centre (markdown).
pub fn summary(title: &str, landscape: &Landscape) -> String {
    let r = &landscape.ranges;
    let mut md = format!(
        "# {title}: the loss around the result\n\nSlices along the anchor's own axes, {:.1} deg and {:.1} mm each side (what the optimiser travelled). The result is at offset 0.\n\n| slice | lowest total at | total there | total at the result |\n|---|---|---|---|\n",
        r.rotation.to_degrees(),
        r.translation * 1000.0
    );
    let mut at_minimum = 0;
    for (k, s) in landscape.slices.iter().enumerate() {
        let i = s.lowest();
        let x = abscissa(landscape, k, &s.offsets);
        let unit = if k < 3 { "deg" } else { "mm" };
        let centre = s.offsets.iter().position(|&o| o == 0.0);
        let at_result = centre.map(|c| s.terms[c].total);
        if centre == Some(i) || at_result == Some(s.terms[i].total) {
            at_minimum += 1;
        }
        md += &format!(
            "| {} | {:+.2} {unit} | {:.5} | {} |\n",
            DOF_NAMES[k],
            x[i],
            s.terms[i].total,
            at_result.map_or("-".into(), |v| format!("{v:.5}"))
        );
    }
    md += &format!(
        "\n{at_minimum} of 6 slices are lowest at the result{}.\n\nThe heat map (`plane`) is the total over the two directions of largest curvature (white: the result; blue low, red high), in units of the ranges above:\n\n- across: {}\n- up: {}\n",
        if at_minimum == 6 { " (a minimum at this sampling)" } else { ": along the others the loss still falls, so the result is on a slope" },
        direction(&landscape.plane.a),
        direction(&landscape.plane.b)
    );
    md
}

fn direction(u: &[f64; 6]) -> String {
    DOF_NAMES
        .iter()
        .zip(u)
        .filter(|(_, v)| v.abs() >= 0.05)
        .map(|(n, v)| format!("{v:+.2} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}
