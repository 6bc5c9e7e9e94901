//! `dina diff A.rrd B.rrd`: what differs between two runs' recordings, and one recording that
//! holds both. The comparison is plain data ([`compare`]): the loss series step by step (bit
//! for bit) and the provenance line by line. The recording ([`write`]) copies both runs' scene
//! and losses under `a/` and `b/` (B's anchor see-through), marks the first step where the
//! losses differ, and holds the comparison as a document.

use super::paths;
use super::read::{read_with_chunks, Damage, ReadError, RecordingContents};
use std::collections::BTreeMap;
use std::path::Path;

/// The first loss value that differs between the runs, by step.
#[derive(Clone, Debug, PartialEq)]
pub struct FirstDifference {
    pub step: i64,
    pub entity: String,
    pub a: f64,
    pub b: f64,
}

/// What differs between two recordings of `dina run`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Comparison {
    /// Loss values both runs recorded at the same step and entity.
    pub compared: usize,
    pub differing: usize,
    pub first: Option<FirstDifference>,
    /// Loss series only one of them has.
    pub only_a: Vec<String>,
    pub only_b: Vec<String>,
    /// The last recorded loss step of each (an interrupted or shorter run ends earlier).
    pub last_step: (Option<i64>, Option<i64>),
    /// Provenance lines only in A, only in B (settings, inputs by hash, commit, command line).
    pub provenance_a: Vec<String>,
    pub provenance_b: Vec<String>,
    /// How each recording is not whole, if it is not: only what it holds before the cut or the
    /// damage is compared.
    pub damage: (Option<Damage>, Option<Damage>),
}

impl Comparison {
    /// No loss value and no provenance line differs, and both hold the same series and steps.
    pub fn identical(&self) -> bool {
        self.differing == 0
            && self.only_a.is_empty()
            && self.only_b.is_empty()
            && self.last_step.0 == self.last_step.1
            && self.provenance_a.is_empty()
            && self.provenance_b.is_empty()
    }

    /// The comparison in words (markdown), as printed and as the recording's `diff` document.
    pub fn markdown(&self, a: &str, b: &str) -> String {
        let mut md = format!("# dina diff\n\n- A: {a}\n- B: {b}\n");
        md += &match &self.first {
            None if self.compared == 0 => "- losses: the two recordings share no loss value to compare\n".to_string(),
            None => format!("- losses: all {} values both recorded are identical bit for bit\n", self.compared),
            Some(f) => format!(
                "- losses: {} of {} values differ; the first at step {} ({}): A {} and B {}\n",
                self.differing, self.compared, f.step, f.entity, f.a, f.b
            ),
        };
        for (who, damage) in [("A", &self.damage.0), ("B", &self.damage.1)] {
            md += &match damage {
                None => continue,
                Some(Damage::CutShort(cut)) => format!(
                    "- {who} is incomplete: it ends{} before the recording was closed (a copy or a write cut short, or its run killed); what it holds up to there is compared\n",
                    cut.as_ref().map_or(String::new(), |c| format!(" mid-message ({c})"))
                ),
                Some(Damage::Corrupt(e)) => format!(
                    "- {who} is damaged: it is full length, but a message in it cannot be read ({e}); what comes before it is compared, the rest is not\n"
                ),
            };
        }
        let last = |s: Option<i64>| s.map_or("none".to_string(), |s| s.to_string());
        if self.last_step.0 != self.last_step.1 {
            md += &format!(
                "- last recorded step: A {}, B {} (a run interrupted or set up differently)\n",
                last(self.last_step.0),
                last(self.last_step.1)
            );
        }
        for (who, list) in [("A", &self.only_a), ("B", &self.only_b)] {
            if !list.is_empty() {
                md += &format!("- loss series only in {who}: {}\n", list.join(", "));
            }
        }
        if self.provenance_a.is_empty() && self.provenance_b.is_empty() {
            md += "- provenance: the same settings, inputs, commit and command line\n";
        } else {
            md += "\n## Provenance: what differs\n\n```diff\n";
            for l in &self.provenance_a {
                md += &format!("- {l}\n");
            }
            for l in &self.provenance_b {
                md += &format!("+ {l}\n");
            }
            md += "```\n";
        }
        md
    }
}

/// The lines of `a` that `b` lacks, in `a`'s order (each line of `b` matches one of `a`).
fn lines_missing(a: &str, b: &str) -> Vec<String> {
    let mut pool: BTreeMap<&str, usize> = BTreeMap::new();
    for l in b.lines() {
        *pool.entry(l).or_default() += 1;
    }
    let mut out = Vec::new();
    for l in a.lines().filter(|l| !l.trim().is_empty()) {
        match pool.get_mut(l) {
            Some(n) if *n > 0 => *n -= 1,
            _ => out.push(l.to_string()),
        }
    }
    out
}

/// Compares two recordings' contents: the loss series (`loss/...`) at the steps both recorded,
/// and the provenance documents.
pub fn compare(a: &RecordingContents, b: &RecordingContents) -> Comparison {
    let series = |c: &RecordingContents| -> BTreeMap<String, BTreeMap<i64, f64>> {
        c.scalars.iter().filter(|(e, _)| is_loss(e)).map(|(e, v)| (e.clone(), v.iter().copied().collect())).collect()
    };
    let (sa, sb) = (series(a), series(b));
    let mut out = Comparison::default();
    for (entity, va) in &sa {
        let Some(vb) = sb.get(entity) else {
            out.only_a.push(entity.clone());
            continue;
        };
        for (step, x) in va {
            let Some(y) = vb.get(step) else { continue };
            out.compared += 1;
            if x.to_bits() != y.to_bits() {
                out.differing += 1;
                if out.first.as_ref().is_none_or(|f| (*step, entity.as_str()) < (f.step, f.entity.as_str())) {
                    out.first = Some(FirstDifference { step: *step, entity: entity.clone(), a: *x, b: *y });
                }
            }
        }
    }
    out.only_b = sb.keys().filter(|e| !sa.contains_key(*e)).cloned().collect();
    let last = |s: &BTreeMap<String, BTreeMap<i64, f64>>| s.values().filter_map(|v| v.keys().last().copied()).max();
    out.last_step = (last(&sa), last(&sb));
    let provenance =
        |c: &RecordingContents| c.documents.get(&paths::absolute(paths::PROVENANCE)).cloned().unwrap_or_default();
    let (pa, pb) = (provenance(a), provenance(b));
    out.provenance_a = lines_missing(&pa, &pb);
    out.provenance_b = lines_missing(&pb, &pa);
    out.damage = (a.damage(), b.damage());
    out
}

/// Whether the scalars at `entity` are a loss series (under `loss/`).
fn is_loss(entity: &str) -> bool {
    entity.starts_with(&paths::absolute(paths::LOSS))
}

/// Whether `c` is a recording of `dina run` (its replay plan, or a loss series, survives).
fn of_a_run(c: &RecordingContents) -> bool {
    c.documents.contains_key(&paths::absolute(paths::REPLAY_PLAN)) || c.scalars.keys().any(|e| is_loss(e))
}

/// What of a run's recording the diff recording copies: the analogy's scene and the losses.
fn copied(entity: &str) -> bool {
    let under = |p: &str| entity == paths::absolute(p) || entity.starts_with(&format!("{}/", paths::absolute(p)));
    [paths::ANCHOR, paths::TARGET, paths::ITF, paths::LOSS].iter().any(|p| under(p))
}

/// Reads both recordings, compares them, and (with `out`) writes the recording that holds both.
pub fn diff(a: &Path, b: &Path, out: Option<&Path>) -> Result<Comparison, DiffError> {
    let (ca, chunks_a) = read_with_chunks(a, copied)?;
    let (cb, chunks_b) = read_with_chunks(b, copied)?;
    for (path, c) in [(a, &ca), (b, &cb)] {
        if !of_a_run(c) {
            return Err(DiffError::NotARun { path: path.display().to_string() });
        }
    }
    let comparison = compare(&ca, &cb);
    if let Some(out) = out {
        write(
            out,
            &comparison,
            [("a", chunks_a), ("b", chunks_b)],
            (&a.display().to_string(), &b.display().to_string()),
        )?;
    }
    Ok(comparison)
}

#[derive(Debug, thiserror::Error)]
pub enum DiffError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("{path}: cannot write the diff recording ({reason})")]
    Write { path: String, reason: String },
    #[error("{path}: holds no replay plan and no losses: it is not a recording of `dina run --record` (a recording of `dina itf` or `dina grasp`, of a library, a diff's, or one cut short before its first iteration); dina diff compares two recordings of `dina run`")]
    NotARun { path: String },
}

/// The entity path of a copied chunk under `prefix`.
fn prefixed(prefix: &str, entity: &str) -> String {
    format!("/{prefix}{entity}")
}

/// The diff recording: both runs' chunks under `a/` and `b/`, B's anchor see-through, the first
/// differing step marked (`diff/first_difference`, a marker on the step timeline, and an event),
/// the comparison as `diff/report`, and a layout with both anchors in one view and both runs'
/// losses in one plot.
fn write(
    out: &Path,
    comparison: &Comparison,
    runs: [(&str, Vec<re_chunk::Chunk>); 2],
    names: (&str, &str),
) -> Result<(), DiffError> {
    let fail = |e: &dyn std::fmt::Display| DiffError::Write { path: out.display().to_string(), reason: e.to_string() };
    let rec = rerun::RecordingStreamBuilder::new("dina-diff").save(out).map_err(|e| fail(&e))?;
    for (prefix, chunks) in runs {
        for chunk in chunks {
            let entity = prefixed(prefix, &chunk.entity_path().to_string());
            let copy = re_chunk::Chunk::from_native_row_ids(
                re_chunk::ChunkId::new(),
                entity.into(),
                None,
                &chunk.row_ids_slice().iter().map(|_| re_chunk::RowId::new()).collect::<Vec<_>>(),
                chunk.timelines().clone(),
                chunk.components().clone(),
            )
            .map_err(|e| fail(&e))?;
            rec.send_chunk(copy);
        }
    }
    // B ghosted: its anchor's colour at a low alpha, from step 0 on (after its own).
    rec.set_time_sequence("step", 0);
    let ghost = rerun::Mesh3D::update_fields()
        .with_albedo_factor(rerun::datatypes::Rgba32::from_unmultiplied_rgba(150, 165, 190, 70));
    rec.log(prefixed("b", &paths::absolute(paths::ANCHOR)), &ghost).map_err(|e| fail(&e))?;
    if let Some(f) = &comparison.first {
        rec.log_static(
            "diff/first_difference",
            &rerun::SeriesPoints::new()
                .with_markers([rerun::components::MarkerShape::Cross])
                .with_marker_sizes([8.0])
                .with_names([format!("first difference (step {})", f.step)]),
        )
        .map_err(|e| fail(&e))?;
        rec.set_time_sequence("step", f.step);
        rec.log("diff/first_difference", &rerun::Scalars::new([f.a])).map_err(|e| fail(&e))?;
        let text = format!("first difference: {} at step {}: A {} and B {}", f.entity, f.step, f.a, f.b);
        rec.log("diff/log", &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::WARN)).map_err(|e| fail(&e))?;
    }
    rec.log_static(
        "diff/report",
        &rerun::TextDocument::new(comparison.markdown(names.0, names.1)).with_media_type(rerun::MediaType::markdown()),
    )
    .map_err(|e| fail(&e))?;
    layout()
        .send(&rec, rerun::blueprint::BlueprintActivation { make_active: true, make_default: true })
        .map_err(|e| fail(&e))?;
    rec.flush_blocking().map_err(|e| fail(&e))
}

/// Both anchors in one 3D view (A opaque, B see-through), both runs' losses in one plot with the
/// first difference marked, and the comparison.
fn layout() -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, Horizontal, Spatial3DView, TextDocumentView, TextLogView, TimeSeriesView, Vertical,
    };
    let world = |p: &str| [format!("/a/{p}/**"), format!("/b/{p}/**")];
    let scene: Vec<String> = [paths::ANCHOR, paths::TARGET, paths::ITF].iter().flat_map(|p| world(p)).collect();
    let collapsed = rerun::blueprint::components::PanelState::Collapsed;
    Blueprint::new(Horizontal::new([
        Spatial3DView::new("A and B (B see-through)").with_origin("/").with_contents(scene).into(),
        Vertical::new([
            TimeSeriesView::new("losses: A and B (cross: the first difference)")
                .with_origin("/")
                .with_contents(["/a/loss/**", "/b/loss/**", "/diff/first_difference"])
                .into(),
            TextDocumentView::new("what differs").with_origin("/diff/report").into(),
            TextLogView::new("events").with_origin("/diff/log").into(),
        ])
        .into(),
    ]))
    .with_blueprint_panel(rerun::blueprint::BlueprintPanel::new().with_state(collapsed))
    .with_selection_panel(rerun::blueprint::SelectionPanel::new().with_state(collapsed))
    .with_time_panel(rerun::blueprint::TimePanel::new().with_timeline("step").with_state(collapsed))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contents(losses: &[(&str, &[(i64, f64)])], provenance: &str) -> RecordingContents {
        let mut c = RecordingContents::default();
        for (e, v) in losses {
            c.scalars.insert(format!("/loss/{e}"), v.to_vec());
        }
        c.documents.insert(paths::absolute(paths::PROVENANCE), provenance.into());
        c.closed = true;
        c
    }

    #[test]
    fn a_recording_cut_short_or_damaged_is_said_so_and_one_of_no_run_is_refused() {
        let losses: &[(&str, &[(i64, f64)])] = &[("restart_0/total", &[(0, 1.0), (1, 0.5)])];
        let whole = contents(losses, "- seed: 1\n");
        let mut cut = contents(losses, "- seed: 1\n");
        cut.closed = false;
        let mut damaged = contents(losses, "- seed: 1\n");
        damaged.broken = Some("a bad chunk".into());
        let md = |a: &RecordingContents, b: &RecordingContents| compare(a, b).markdown("a.rrd", "b.rrd");
        assert!(!md(&whole, &whole).contains("incomplete") && !md(&whole, &whole).contains("damaged"));
        assert!(md(&whole, &cut).contains("- B is incomplete: it ends before the recording was closed"));
        assert!(md(&damaged, &whole)
            .contains("- A is damaged: it is full length, but a message in it cannot be read (a bad chunk)"));
        assert!(compare(&whole, &cut).identical(), "the values it holds are the same");
        // Neither a replay plan nor a loss: not a recording of `dina run`.
        assert!(of_a_run(&whole));
        assert!(!of_a_run(&RecordingContents { closed: true, ..Default::default() }));
    }

    #[test]
    fn a_recording_against_itself_differs_nowhere() {
        let a = contents(&[("restart_0/total", &[(0, 1.0), (1, 0.5)])], "- seed: 1\n- commit: abc\n");
        let c = compare(&a, &a);
        assert!(c.identical(), "{c:?}");
        assert_eq!((c.compared, c.differing), (2, 0));
    }

    #[test]
    fn the_first_differing_step_and_the_provenance_lines_are_found() {
        let a = contents(
            &[("restart_0/total", &[(0, 1.0), (5, 0.5), (10, 0.25)]), ("restart_1/total", &[(20, 2.0), (25, 1.5)])],
            "- seed: 1\n- commit: abc\n",
        );
        let b = contents(
            &[("restart_0/total", &[(0, 1.0), (5, 0.5), (10, 0.3)]), ("restart_1/total", &[(20, 2.1)])],
            "- seed: 2\n- commit: abc\n",
        );
        let c = compare(&a, &b);
        let first = c.first.clone().unwrap();
        assert_eq!((first.step, first.entity.as_str(), first.a, first.b), (10, "/loss/restart_0/total", 0.25, 0.3));
        assert_eq!((c.compared, c.differing), (4, 2));
        assert_eq!(c.last_step, (Some(25), Some(20)), "B was cut short");
        assert_eq!(c.provenance_a, vec!["- seed: 1".to_string()]);
        assert_eq!(c.provenance_b, vec!["- seed: 2".to_string()]);
        assert!(!c.identical());
        let md = c.markdown("a.rrd", "b.rrd");
        assert!(
            md.contains("the first at step 10") && md.contains("- - seed: 1") && md.contains("+ - seed: 2"),
            "{md}"
        );
    }

    #[test]
    fn thinned_recordings_compare_at_the_steps_both_hold() {
        let a = contents(&[("dina/total", &[(0, 1.0), (1, 0.9), (2, 0.8), (3, 0.7)])], "");
        let b = contents(&[("dina/total", &[(0, 1.0), (2, 0.8)])], "");
        let c = compare(&a, &b);
        assert_eq!((c.compared, c.differing, c.first), (2, 0, None));
    }
}
