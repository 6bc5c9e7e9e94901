//! The report of a run on stdout, as `dina run` and `dina run --demos` print it.

use dina::evaluate::Scores;
use dina::pipeline::report::Report;

/// `articulated`: what the result after RINA is called ([`dina::pipeline::Variant::articulated_name`]).
pub fn print_report(report: &Report, articulated: &str) {
    say!("# dina run\n- demo: {}\n- target: {}", report.demo, report.target);
    for r in &report.restarts {
        if r.never_ran() {
            say!("- restart {}: never ran (interrupted)", r.restart);
            continue;
        }
        say!(
            "- restart {}: total {:.5} (L_ITF {:.5}, L_PEN {:.5}) after {} iterations ({:?}){}",
            r.restart,
            r.terms.total,
            r.terms.itf,
            r.terms.pen,
            r.iterations,
            r.stopped,
            if r.restart == report.chosen_restart { "  <- chosen" } else { "" }
        );
    }
    say!("- anchor world transform (row-major): {:?}", report.anchor_transform);
    if let Some(d) = &report.dina {
        say!(
            "- {articulated}: total {:.5} -> {:.5} (L_ITF {:.5} -> {:.5}, L_PEN {:.5} -> {:.5}) after {} iterations",
            d.result.start_terms.total,
            d.result.terms.total,
            d.result.start_terms.itf,
            d.result.terms.itf,
            d.result.start_terms.pen,
            d.result.terms.pen,
            d.result.iterations
        );
        say!("- hand world transform (row-major): {:?}", d.hand_transform);
    }
    let show = |name: &str, s: &Scores| {
        let ibs = match (s.ibs_difference, s.ibs_zhao) {
            (Some(d), Some(z)) => format!("{d:.4} (as in Zhao et al. 2014: {z:.4})"),
            (Some(d), None) => format!("{d:.4}"),
            _ => "not computed".to_string(),
        };
        let or_undefined = |x: Option<f64>| x.map_or("undefined".to_string(), |x| format!("{x:.3}"));
        say!(
            "- {name} vs the demo: contact F1 {} (precision {}, recall {}), penetration {:.2} cm^3 (|dV| {:.2}), IBS difference {ibs}",
            or_undefined(s.f1),
            or_undefined(s.precision),
            or_undefined(s.recall),
            s.penetration_cm3,
            s.dv_cm3,
        )
    };
    if let Some(s) = &report.scores.rina {
        show("RINA", s);
    }
    if let Some(s) = &report.scores.dina {
        show(articulated, s);
    }
    let t = &report.timings_ms;
    say!(
        "- timings: load {:.0} ms, ITF {:.0} ms, RINA {:.0} ms, DINA {:.0} ms, score {:.0} ms, total {:.0} ms",
        t.phases.load,
        t.phases.itf,
        t.phases.rina,
        t.phases.dina,
        t.phases.score,
        t.total
    );
}
