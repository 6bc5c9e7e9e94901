//! Every entity path a recording uses, spelled once. `dina replay`, the blueprint, the CI checks
//! (through `dina entities`) and external scripts read them from here; `recordings/README.md`
//! documents them.

/// The demo, timeless: anchor, source, ITF coloured by distance to the source, colour legend.
pub const DEMO: &str = "demo";
pub const DEMO_ANCHOR: &str = "demo/anchor";
pub const DEMO_SOURCE: &str = "demo/source";
pub const DEMO_ITF: &str = "demo/itf";
/// The demo's contact: the anchor's vertices within 2 mm of the source (the metric's ground truth).
pub const DEMO_CONTACT: &str = "demo/contact";

/// The scene: the analogy in `dina run`, the interaction in `dina itf`.
pub const WORLD: &str = "world";
pub const ANCHOR: &str = "world/anchor";
pub const SOURCE: &str = "world/source";
pub const TARGET: &str = "world/target";
pub const ITF: &str = "world/itf";
pub const IBS: &str = "world/ibs";
/// The IBS of RINA's chosen result and of DINA's: outside `world`, so that at the results the
/// analogy view shows the hand and its contact; add it to the view to see it.
pub const RESULT_IBS: &str = "result_ibs";
pub const LEGEND_ITF: &str = "world/legend/itf";
pub const LEGEND_IBS: &str = "world/legend/ibs";
pub const SAMPLES_ANCHOR: &str = "world/samples/anchor";
pub const SAMPLES_SOURCE: &str = "world/samples/source";
/// The hand's vertices touching the object: in `dina grasp`, all of them; in `dina run`, at
/// RINA's chosen result and at DINA's, coloured by contact in the result and in the demo.
pub const CONTACT: &str = "world/contact";

/// The pull of each ITF point (along the negative gradient of its L_ITF term) and the push of
/// each penetrating point (its L_PEN term), as arrows in world coordinates.
pub const FORCES_ITF: &str = "world/forces/itf";
pub const FORCES_PEN: &str = "world/forces/pen";
/// DINA's joints held at a limit at its result, labelled by name.
pub const JOINTS_AT_LIMIT: &str = "world/joints_at_limit";
/// DINA's joints, each as percent of its range (0: its lower limit, 100: its upper; MANO's
/// PCA coefficients in their box): `joints/FINGER/DOF`, with `joints/FINGER/lower_limit` and
/// `upper_limit` the two lines.
pub const JOINTS: &str = "joints";
/// Every RINA restart's final pose side by side: `restarts/restart_K/target` (its own copy of
/// the target), `restarts/restart_K/pose/anchor` (coloured by its final loss; the chosen one
/// opaque), `restarts/restart_K/loss` (a label).
pub const RESTARTS: &str = "restarts";
/// The loss landscape at RINA's result and at DINA's: `landscape/PHASE/DOF/TERM` (1D slices
/// as bars over the offset) and `landscape/PHASE/plane` (the 2D slice as a heat map).
pub const LANDSCAPE: &str = "landscape";
/// The colour scales and the arrows' scale, in a 2D view beside the analogy.
pub const LEGEND_2D: &str = "legend";

/// Loss time series: `loss/restart_K/TERM` and `loss/dina/TERM`.
pub const LOSS: &str = "loss";
/// The chosen restart's best total, one point at the step where that restart reached it (it
/// marks the winner in the RINA plot; outside `loss`, which holds the losses replay compares).
pub const CHOSEN: &str = "chosen_restart";
/// Every RINA restart's final total loss, one bar per restart, at RINA's result.
pub const RINA_FINAL: &str = "rina_final";
/// The loss terms recorded per phase, in order.
pub const LOSS_TERMS: [&str; 3] = ["L_ITF", "L_PEN", "total"];

/// Events (restarts begin and end, the chosen result, DINA, interruptions, errors).
pub const LOG: &str = "log";
/// Text documents.
pub const SUMMARY: &str = "summary";
pub const PROVENANCE: &str = "provenance";
pub const RESULT: &str = "result";
/// The scores of RINA's and DINA's results against the demo, and the contact colours' legend.
pub const SCORES: &str = "scores";
/// The replay plan (`demo::bundle`): settings and input files.
pub const REPLAY_PLAN: &str = "inputs/replay";

/// `dina run --demos`: the target with the winning demo's result, every demo's result in its
/// own entity (`library/demos/RANK_NAME/anchor`, beside the same target), the ranking as a
/// document and the scores as bars in rank order.
pub const LIBRARY_WINNER: &str = "library/winner";
pub const LIBRARY_WINNER_ANCHOR: &str = "library/winner/anchor";
pub const LIBRARY_WINNER_TARGET: &str = "library/winner/target";
pub const LIBRARY_DEMOS: &str = "library/demos";
pub const LIBRARY_TARGET: &str = "library/demos/target";
pub const LIBRARY_RANKING: &str = "library/ranking";
pub const LIBRARY_SCORES: &str = "library/scores";

/// `library/demos/RANK_NAME/anchor` (rank from 1).
pub fn library_demo(rank: usize, name: &str) -> String {
    let name: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
    format!("{LIBRARY_DEMOS}/{rank:02}_{name}/anchor")
}

/// `loss/restart_K/TERM`.
pub fn restart_loss(restart: usize, term: &str) -> String {
    format!("{LOSS}/restart_{restart}/{term}")
}

/// `loss/dina/TERM`.
pub fn dina_loss(term: &str) -> String {
    format!("{LOSS}/dina/{term}")
}

/// An entity path as the viewer (and the recording reader) writes it, with a leading slash.
pub fn absolute(path: &str) -> String {
    format!("/{path}")
}

/// What a `dina run` recording holds: timeless entities, and entities on the `step` timeline
/// (with restart 0's and DINA's losses), for checks.
pub fn run_entities(hand: bool) -> (Vec<String>, Vec<String>) {
    let mut fixed = [DEMO_ANCHOR, DEMO_SOURCE, DEMO_ITF, DEMO_CONTACT, TARGET].map(absolute).to_vec();
    fixed.push(absolute(&format!("{}/pose/anchor", restart_pose(0))));
    let mut timed: Vec<String> = [ANCHOR, ITF, IBS, LOG, CONTACT, FORCES_ITF].map(absolute).to_vec();
    timed.extend(LOSS_TERMS.iter().map(|t| absolute(&restart_loss(0, t))));
    if hand {
        timed.extend(LOSS_TERMS.iter().map(|t| absolute(&dina_loss(t))));
        timed.push(absolute(JOINTS_AT_LIMIT));
    }
    (fixed, timed)
}

/// What `--landscape` adds to a `dina run` recording (timeless).
pub fn landscape_entities(hand: bool) -> Vec<String> {
    let phases: &[&str] = if hand { &["rina", "dina"] } else { &["rina"] };
    phases.iter().map(|p| absolute(&format!("{}/summary", landscape(p)))).collect()
}

/// What a `dina run --demos` recording holds, all timeless.
pub fn library_entities() -> Vec<String> {
    [LIBRARY_WINNER_ANCHOR, LIBRARY_WINNER_TARGET, LIBRARY_TARGET, LIBRARY_RANKING, LIBRARY_SCORES]
        .map(absolute)
        .to_vec()
}

/// What a `dina itf` (or `dina demo`) recording holds, all timeless.
pub fn itf_entities() -> Vec<String> {
    [ANCHOR, SOURCE, IBS, ITF, SAMPLES_ANCHOR, SAMPLES_SOURCE, LEGEND_ITF, SUMMARY].map(absolute).to_vec()
}

/// `joints/FINGER/DOF`.
pub fn joint(finger: &str, dof: &str) -> String {
    format!("{JOINTS}/{finger}/{dof}")
}

/// `restarts/restart_K`.
pub fn restart_pose(restart: usize) -> String {
    format!("{RESTARTS}/restart_{restart}")
}

/// `landscape/PHASE` (`rina` or `dina`).
pub fn landscape(phase: &str) -> String {
    format!("{LANDSCAPE}/{phase}")
}
