//! Joints: DINA's joint angles as time series grouped per finger, with each joint's limits,
//! and the joints held at a limit at the result marked on the hand.

use crate::geometry::Point3;
use crate::hand::HandModel;
use crate::recorder::{paths, Message};

/// A joint within this of a limit is held by it (radians, or PCA units).
pub const AT_LIMIT: f64 = 1e-6;

const PALETTE: [[u8; 3]; 4] = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [148, 103, 189]];
pub const AT_LIMIT_COLOR: [u8; 3] = [230, 30, 30];

/// A dof's value as plotted: where it sits in its range, in percent (0: the lower limit, 100:
/// the upper), so that a joint held by a limit sits on the plot's 0 or 100 line.
pub fn percent_of_range(model: &HandModel, k: usize, value: f64) -> f64 {
    let d = &model.dofs[k];
    let span = d.upper - d.lower;
    if span <= 0.0 {
        return 0.0;
    }
    100.0 * (value - d.lower) / span
}

/// A dof's value in its own unit: degrees for an angle, the coefficient itself otherwise.
fn shown(model: &HandModel, k: usize, value: f64) -> f64 {
    if model.dofs[k].angular {
        value.to_degrees()
    } else {
        value
    }
}

/// Every plot group a hand's dofs can fall in ([`HandModel::dof_group`]), in the order the
/// joints tab shows them.
pub const GROUPS: [&str; 7] = ["wrist", "thumb", "index", "middle", "ring", "pinky", "pca"];

/// Which of [`GROUPS`] the hand's dofs fall in, bit k for group k.
pub fn group_mask(model: &HandModel) -> u8 {
    groups(model).iter().filter_map(|g| GROUPS.iter().position(|x| x == g)).fold(0, |m, k| m | (1 << k))
}

/// The fingers' plot groups, in the order of the dofs.
pub fn groups(model: &HandModel) -> Vec<&'static str> {
    let mut g: Vec<&'static str> = Vec::new();
    for k in 0..model.dofs.len() {
        let name = model.dof_group(k);
        if !g.contains(&name) {
            g.push(name);
        }
    }
    g
}

/// Each series' name and colour (static): a dof in its finger's colour order with its limits
/// in words, and per finger the two limit lines.
pub fn styles(model: &HandModel) -> Vec<Message> {
    let mut out = Vec::new();
    for g in groups(model) {
        for (i, k) in (0..model.dofs.len()).filter(|&k| model.dof_group(k) == g).enumerate() {
            let d = &model.dofs[k];
            let unit = if d.angular { " deg" } else { "" };
            let name = format!("{} ({:.0} to {:.0}{unit})", d.name, shown(model, k, d.lower), shown(model, k, d.upper));
            let color = PALETTE[i % PALETTE.len()];
            out.push(Message::LineSeries { entity: paths::joint(g, &d.name), name, color, width: 2.0 });
        }
        for end in ["lower_limit", "upper_limit"] {
            out.push(Message::LineSeries {
                entity: paths::joint(g, end),
                name: end.replace('_', " "),
                color: AT_LIMIT_COLOR,
                width: 1.0,
            });
        }
    }
    out
}

/// The articulation at one step, one scalar per dof ([`percent_of_range`]).
pub fn angles(model: &HandModel, articulation: &[f64]) -> Vec<Message> {
    angle_values(model, articulation).map(|(entity, value)| Message::Scalar { entity, value }).collect()
}

/// [`angles`] as (entity, value) pairs.
pub fn angle_values<'a>(model: &'a HandModel, articulation: &'a [f64]) -> impl Iterator<Item = (String, f64)> + 'a {
    articulation
        .iter()
        .enumerate()
        .take(model.dofs.len())
        .map(|(k, &a)| (paths::joint(model.dof_group(k), &model.dofs[k].name), percent_of_range(model, k, a)))
}

/// The limit lines at one step (logged at DINA's first and last steps, so each plots as a
/// line): 0 and 100 for every finger.
pub fn limits(model: &HandModel) -> Vec<Message> {
    let mut out = Vec::new();
    for g in groups(model) {
        out.push(Message::Scalar { entity: paths::joint(g, "lower_limit"), value: 0.0 });
        out.push(Message::Scalar { entity: paths::joint(g, "upper_limit"), value: 100.0 });
    }
    out
}

/// The dofs held at a limit, as the event log names them ("index2 flexion at its upper limit
/// (90.0 deg)") at the result of `step` (DINA or what replaces it), or `None` when none is.
pub fn held_text(model: &HandModel, held: &[(usize, bool)], step: &str) -> Option<String> {
    if held.is_empty() {
        return None;
    }
    let unit = |k: usize| if model.dofs[k].angular { " deg" } else { "" };
    let names: Vec<String> = held
        .iter()
        .map(|&(k, upper)| {
            let d = &model.dofs[k];
            let v = shown(model, k, if upper { d.upper } else { d.lower });
            format!("{} at its {} limit ({v:.1}{})", d.name, if upper { "upper" } else { "lower" }, unit(k))
        })
        .collect();
    Some(format!(
        "{step}'s result: {} of {} joints held at a limit: {}",
        held.len(),
        model.dofs.len(),
        names.join(", ")
    ))
}

/// A labelled marker on each held joint's pivot (`pivots`, world, one per held dof); empty
/// (clearing the markers) when none is held.
pub fn held_markers(model: &HandModel, held: &[(usize, bool)], pivots: &[Point3<f64>], radius: f32) -> Message {
    Message::Labels {
        entity: paths::JOINTS_AT_LIMIT.into(),
        positions: super::f32s(pivots),
        labels: held
            .iter()
            .map(|&(k, upper)| format!("{} at {}", model.dofs[k].name, if upper { "upper" } else { "lower" }))
            .collect(),
        color: AT_LIMIT_COLOR,
        radius,
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_joint_at_a_limit_plots_on_its_line_and_the_groups_cover_every_dof() {
        let hand = crate::hand::builtin::builtin_hand();
        for (k, d) in hand.dofs.iter().enumerate() {
            assert_eq!(super::percent_of_range(&hand, k, d.lower), 0.0);
            assert!((super::percent_of_range(&hand, k, d.upper) - 100.0).abs() < 1e-9);
        }
        let mask = super::group_mask(&hand);
        for k in 0..hand.dofs.len() {
            let g = super::GROUPS.iter().position(|&g| g == hand.dof_group(k)).expect("a known group");
            assert!(mask & (1 << g) != 0);
        }
    }
}
