//! Writing demo files.

use crate::geometry::Matrix4;

/// A demo file for a hand anchor (what `dina grasp` writes): `hand` and `source` as they go in
/// the file (paths relative to it, or built-in names), the hand's placement, its joint angles
/// in degrees, and a comment (each line prefixed with `# `); `anchor_lines` go in `[anchor]` as
/// they are (a MANO hand's `betas`, `pca_components`), `anchor_tables` after its pose (a captured
/// MANO pose's `[anchor.mano]`). An empty pose writes no `[anchor.pose]`.
#[allow(clippy::too_many_arguments)]
pub fn hand_demo_toml(
    comment: &str,
    hand: &str,
    anchor_lines: &str,
    side: crate::hand::Side,
    placement: &Matrix4<f64>,
    pose_degrees: &[(String, f64)],
    anchor_tables: &str,
    source: &str,
    source_transform: &Matrix4<f64>,
) -> String {
    let matrix = |m: &Matrix4<f64>| {
        let rows: Vec<String> = (0..4)
            .map(|r| format!("  [{}]", (0..4).map(|c| format!("{:.9}", m[(r, c)])).collect::<Vec<_>>().join(", ")))
            .collect();
        format!("[\n{},\n]", rows.join(",\n"))
    };
    let quote = |s: &str| toml::Value::String(s.to_string()).to_string();
    let mut out = String::new();
    for line in comment.lines() {
        out += &format!("# {line}\n");
    }
    let side = side.to_string();
    out += &format!(
        "\n[anchor]\nhand = {}\nside = \"{side}\"\n{anchor_lines}transform = {}\n",
        quote(hand),
        matrix(placement)
    );
    if !pose_degrees.is_empty() {
        out += "\n[anchor.pose]\n";
    }
    for (name, degrees) in pose_degrees {
        out += &format!("{name} = {degrees:.6}\n");
    }
    if !anchor_tables.is_empty() {
        out += &format!("\n{anchor_tables}");
    }
    out += &format!("\n[source]\nmesh = {}\ntransform = {}\n", quote(source), matrix(source_transform));
    out
}
