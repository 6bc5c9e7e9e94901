//! `dina itf` and `dina demo`.

use super::inputs;
use anyhow::{bail, Context};
use clap::Args;
use dina::builtin;
use dina::distance::SurfaceDistance;
use dina::export::interface_json;
use dina::interface::{ibs_clearance, Interaction, InterfaceSettings};
use dina::mesh::{load::DEFAULT_WELD_TOLERANCE, Mesh};
use dina::outputs::{Files, Written};
use dina::recorder::{paths, scene, Layout, Message, Recorder, Sink};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct ItfArgs {
    /// Anchor mesh (.obj, .ply, .stl, .gltf, .glb), e.g. a hand or a rack. Omit both meshes for the built-in demo.
    #[arg(long)]
    anchor: Option<PathBuf>,
    /// Source mesh, the object the anchor interacts with in the demo.
    #[arg(long)]
    source: Option<PathBuf>,
    /// Anchor's world transform: 16 numbers, row-major, or a file holding them.
    #[arg(long, allow_hyphen_values = true)]
    anchor_transform: Option<String>,
    /// Source's world transform: 16 numbers, row-major, or a file holding them.
    #[arg(long, allow_hyphen_values = true)]
    source_transform: Option<String>,
    /// Surface samples per object (the paper authors' IBS code uses 5000), 50 to 10000000.
    #[arg(long, default_value_t = dina::sampling::DEFAULT_SAMPLES)]
    samples: usize,
    /// Anchor samples, overriding --samples.
    #[arg(long)]
    anchor_samples: Option<usize>,
    /// Source samples, overriding --samples.
    #[arg(long)]
    source_samples: Option<usize>,
    /// Random seed: the same seed gives the same samples, IBS and ITF on any thread count.
    #[arg(long, default_value = "0", allow_hyphen_values = true, value_parser = super::inputs::seed)]
    seed: u64,
    /// Vertices closer than this (mesh units) are merged on loading (default 1e-6); for mesh
    /// files only.
    #[arg(long, allow_hyphen_values = true, value_parser = super::inputs::weld_tolerance)]
    weld_tolerance: Option<f64>,
    /// Write samples, shell, ITF and IBS as JSON.
    #[arg(long)]
    export: Option<PathBuf>,
    /// Write a Rerun recording (.rrd).
    #[arg(long)]
    record: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Where to write the recording.
    #[arg(long, default_value = "dina-demo.rrd")]
    record: PathBuf,
    /// Write samples, shell, ITF and IBS as JSON.
    #[arg(long)]
    export: Option<PathBuf>,
    #[arg(long, default_value = "0", allow_hyphen_values = true, value_parser = super::inputs::seed)]
    seed: u64,
}

impl DemoArgs {
    pub fn into_itf(self) -> ItfArgs {
        ItfArgs {
            anchor: None,
            source: None,
            anchor_transform: None,
            source_transform: None,
            samples: dina::sampling::DEFAULT_SAMPLES,
            anchor_samples: None,
            source_samples: None,
            seed: self.seed,
            weld_tolerance: None,
            export: self.export,
            record: Some(self.record),
        }
    }
}

pub fn run(args: ItfArgs) -> anyhow::Result<()> {
    let settings = InterfaceSettings {
        anchor_samples: args.anchor_samples.unwrap_or(args.samples),
        source_samples: args.source_samples.unwrap_or(args.samples),
        seed: args.seed,
    };
    for (flag, n) in [
        ("--samples", Some(args.samples)),
        ("--anchor-samples", args.anchor_samples),
        ("--source-samples", args.source_samples),
    ] {
        if let Some(problem) = n.and_then(dina::demo::limits::samples_problem) {
            bail!("{flag} {}: {problem}", n.unwrap_or_default());
        }
    }
    inputs::check_memory("--samples", settings.anchor_samples.saturating_add(settings.source_samples))?;
    if args.weld_tolerance.is_some() && args.anchor.is_none() && args.source.is_none() {
        bail!("--weld-tolerance applies to mesh files; the built-in demo has none (give --anchor and --source)");
    }
    let weld_tolerance = args.weld_tolerance.unwrap_or(DEFAULT_WELD_TOLERANCE);
    let mut files = Files::default();
    for (flag, path) in [("--anchor", &args.anchor), ("--source", &args.source)] {
        if let Some(p) = path {
            files.input(flag, p);
        }
    }
    files
        .transform("--anchor-transform", args.anchor_transform.as_deref())
        .transform("--source-transform", args.source_transform.as_deref())
        .output("--export", args.export.as_deref(), Written::Json)
        .output("--record", args.record.as_deref(), Written::Recording)
        .check()?;
    let t_load = Instant::now();
    let anchor_transform = inputs::transform("--anchor-transform", args.anchor_transform.as_deref())?;
    let source_transform = inputs::transform("--source-transform", args.source_transform.as_deref())?;
    let (anchor, source, names) = match (&args.anchor, &args.source) {
        (Some(a), Some(s)) => {
            let (anchor, source) =
                inputs::mesh_pair(("anchor", a, &anchor_transform), ("source", s, &source_transform), weld_tolerance)?;
            (anchor, source, (a.display().to_string(), s.display().to_string()))
        }
        (None, None) => {
            let (a, s) = builtin::default_scene();
            (
                a.transformed(&anchor_transform),
                s.transformed(&source_transform),
                ("builtin:rack".into(), "builtin:ring".into()),
            )
        }
        _ => bail!("give both --anchor and --source, or neither for the built-in demo"),
    };
    let load_time = t_load.elapsed();
    // Open the recording before computing, so an unwritable path fails fast.
    let recorder = args
        .record
        .as_ref()
        .map(|p| Recorder::start(&[Sink::File(p.clone())], "dina", Layout::Interface, 16 << 20))
        .transpose()?;

    let stop = || super::interrupted().is_cancelled();
    let interaction = match Interaction::compute_until(&anchor, &source, &settings, &stop) {
        Err(dina::interface::IbsError::Stopped) => {
            return Err(super::Interrupted {
                step: None,
                what: "it stopped while building the IBS; nothing was written".into(),
            }
            .into())
        }
        other => other?,
    };
    let summary = summary_text(&names, &anchor, &source, &interaction, load_time);
    say!("{}", summary.trim_end());
    let (anchor_surface, source_surface) = (SurfaceDistance::new(&anchor), SurfaceDistance::new(&source));
    let overlap = dina::evaluate::interpenetration_cm3(&anchor_surface, &source_surface);
    if let Some(w) = dina::evaluate::interpenetration_warning(&format!("{} and {}", names.0, names.1), overlap) {
        eprintln!("warning: {w}");
    }

    if let Some(path) = &args.export {
        let json = serde_json::to_vec(&interface_json(&interaction, &settings))?;
        std::fs::write(path, json).with_context(|| format!("{}: cannot write the export", path.display()))?;
        say!("export: {}", path.display());
    }
    if let (Some(recorder), Some(path)) = (recorder, &args.record) {
        let clearance = ibs_clearance(&interaction.ibs, &anchor_surface, &source_surface);
        for m in scene::itf_scene(&anchor, &source, &interaction, &clearance, summary.clone()) {
            recorder.send(m);
        }
        recorder.send(Message::Cameras(vec![(paths::WORLD, scene::camera(&anchor.vertices, &source.vertices))]));
        let settings = serde_json::json!({
            "anchor_samples": settings.anchor_samples,
            "source_samples": settings.source_samples,
            "seed": settings.seed,
            "weld_tolerance": weld_tolerance,
        });
        let inputs = [("anchor", names.0.clone()), ("source", names.1.clone())];
        recorder.send(Message::Document {
            entity: paths::PROVENANCE.into(),
            markdown: dina::recorder::provenance::document(&inputs, &settings),
        });
        recorder.finish()?;
        say!("recording: {}", path.display());
    }
    if super::interrupted().is_cancelled() {
        return Err(
            super::Interrupted { step: None, what: "the outputs asked for are written and closed".into() }.into()
        );
    }
    Ok(())
}

fn summary_text(
    names: &(String, String),
    anchor: &Mesh,
    source: &Mesh,
    it: &Interaction,
    load: std::time::Duration,
) -> String {
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1000.0;
    let mut d: Vec<f64> = it.itf.distance.iter().map(|x| x * 1000.0).collect();
    d.sort_by(f64::total_cmp);
    let q = |f: f64| d.get(((d.len() as f64 - 1.0) * f).round() as usize).copied().unwrap_or(f64::NAN);
    let t = &it.timings;
    format!(
        "# dina itf\n\
         - anchor (O_a): {} ({} vertices, {} triangles)\n\
         - source (O_s): {} ({} vertices, {} triangles)\n\
         - samples: {} anchor + {} source + {} shell\n\
         - IBS: {} Voronoi faces, {} triangles, {} vertices\n\
         - ITF: {} points; distance to source min {:.2} / median {:.2} / max {:.2} mm\n\
         - timings: load {:.1} ms, sampling {:.1} ms, IBS {:.1} ms, ITF {:.1} ms (IBS + ITF + sampling {:.1} ms)\n",
        names.0,
        anchor.vertices.len(),
        anchor.triangles.len(),
        names.1,
        source.vertices.len(),
        source.triangles.len(),
        it.anchor_samples.points.len(),
        it.source_samples.points.len(),
        it.ibs.shell.len(),
        it.ibs.faces,
        it.ibs.triangles.len(),
        it.ibs.vertices.len(),
        it.itf.len(),
        q(0.0),
        q(0.5),
        q(1.0),
        ms(load),
        ms(t.sampling),
        ms(t.ibs),
        ms(t.itf),
        ms(t.sampling + t.ibs + t.itf),
    )
}
