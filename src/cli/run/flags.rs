//! The flags of `dina run`, in groups that each mode takes whole: the demo (one file, or a
//! library with `--demos`), the target, the method's settings, the outputs, and the recording of
//! one analogy's iterations (refused beside `--demos`, whose results have no iterations).

use super::super::inputs;
use anyhow::anyhow;
use clap::Args;
use dina::demo::Demo;
use dina::evaluate::ScoreLevel;
use dina::mesh::load::DEFAULT_WELD_TOLERANCE;
use dina::outputs::{Files, Written};
use dina::pipeline::Options;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Demo file (TOML, see docs/commands.md). Omit it for the built-in demo (the built-in hand
    /// grasping a can).
    pub demo: Option<PathBuf>,
    /// A library of demos instead of one: a folder (its .toml files) or a comma-separated list
    /// of demo files. The analogy runs from every demo on --target, and the results are ranked
    /// (see docs/hands.md); --output, --output-mesh and --record then hold the winner and the ranking.
    #[arg(long, conflicts_with = "demo")]
    pub demos: Option<String>,
    /// With --demos: write every demo's result (its JSON and its final mesh) into this folder.
    #[arg(long, requires = "demos")]
    pub output_all: Option<PathBuf>,
    #[command(flatten)]
    pub target: TargetFlags,
    #[command(flatten)]
    pub method: MethodFlags,
    #[command(flatten)]
    pub outputs: OutputFlags,
    #[command(flatten)]
    pub recording: RecordFlags,
}

/// The target and its pose.
#[derive(Args, Debug)]
#[command(next_help_heading = "Target")]
pub struct TargetFlags {
    /// Target mesh (.obj, .ply, .stl, .gltf, .glb) or `builtin:NAME`. Default with the built-in demo:
    /// builtin:slim_can, turned and moved away.
    #[arg(long)]
    pub target: Option<String>,
    /// Target's world transform: 16 numbers, row-major, or a file holding them.
    #[arg(long, allow_hyphen_values = true)]
    pub target_transform: Option<String>,
}

/// The method's settings on top of the demo file's, and how the results are scored.
#[derive(Args, Debug)]
#[command(next_help_heading = "Method")]
pub struct MethodFlags {
    /// The method's settings: `paper` runs it as the paper did (L_ITF over every ITF point, 10
    /// independent restarts, no screening, pruning or merging), overriding the demo file's;
    /// `ours` is dina's defaults.
    #[arg(long)]
    pub preset: Option<dina::demo::preset::Preset>,
    /// The variant of the method, as `dina eval` names them (`dina`, `rina`, `contact`,
    /// `one_step@0.1`, `dina@dina.starts=3`, ...; see docs/commands.md).
    #[arg(long, default_value = "dina")]
    pub variant: String,
    /// Overrides the demo's seed.
    #[arg(long, allow_hyphen_values = true, value_parser = inputs::seed)]
    pub seed: Option<u64>,
    /// Overrides the demo's rina.restarts (1 to 10000).
    #[arg(long)]
    pub restarts: Option<usize>,
    /// Overrides the demo's rina.iterations (1 to 1000000).
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Score the results against the demo: none, fast (contact and penetration) or all (also
    /// the IBS difference).
    #[arg(long, default_value = "all")]
    pub score: ScoreLevel,
    /// Vertices closer than this (mesh units) are merged when the demo's and the target's mesh
    /// files are loaded (default 1e-6; 0 merges only identical vertices).
    #[arg(long, allow_hyphen_values = true, value_parser = inputs::weld_tolerance)]
    pub weld_tolerance: Option<f64>,
    /// Compute the demo's interface (IBS and ITF) even when the interface cache holds it. The
    /// cache is the folder $DINA_CACHE_DIR (default ~/.cache/dina/interfaces); the result is
    /// the same either way.
    #[arg(long)]
    pub no_cache: bool,
}

/// Where the results go.
#[derive(Args, Debug)]
#[command(next_help_heading = "Outputs")]
pub struct OutputFlags {
    /// Write the result as JSON: the anchor's final world transform, every restart's loss terms,
    /// the chosen restart, the hand's final parameters, scores, timings.
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Write the final anchor (posed and, for a hand, deformed), world coordinates (.obj, .ply).
    #[arg(long)]
    pub output_mesh: Option<PathBuf>,
    /// Write the anchor where RINA put it, world coordinates (.obj, .ply).
    #[arg(long)]
    pub output_mesh_rina: Option<PathBuf>,
    /// Write the target, world coordinates (.obj, .ply).
    #[arg(long)]
    pub output_target: Option<PathBuf>,
}

/// The Rerun recording: a file, a viewer, and what of one analogy's iterations it shows.
#[derive(Args, Debug)]
#[command(next_help_heading = "Recording")]
pub struct RecordFlags {
    /// Write a Rerun recording (.rrd).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Stream live to a Rerun viewer started from PATH (with --record, both).
    #[arg(long, conflicts_with = "demos")]
    pub spawn: bool,
    /// Stream live to a Rerun viewer (or server) already running, at its gRPC URL, e.g.
    /// rerun+http://127.0.0.1:9876/proxy (what `rerun` prints when it starts).
    #[arg(long, conflicts_with = "demos")]
    pub connect: Option<String>,
    /// Record the IBS of the current interaction every K-th iteration of each restart and of
    /// DINA, as well as at the results (0: only at the results, the default). Neither L_ITF nor
    /// L_PEN uses it at the iterations, and each costs about 20 ms of CPU against well under
    /// 1 ms for an optimiser iteration, and about 200 kB of recording: every 20th iteration
    /// (`--ibs-every 20`) makes a recording of the built-in demo cost about 2.5 times the run
    /// instead of 1.7 times. At most 1000000.
    #[arg(long, default_value_t = 0, conflicts_with = "demos")]
    pub ibs_every: usize,
    /// Samples per object for the recorded IBS at the results and the iterations (the demo's
    /// own IBS uses the demo's sample count), 50 to 10000000.
    #[arg(long, default_value_t = 1200, conflicts_with = "demos")]
    pub ibs_samples: usize,
    /// Record every K-th iteration of each restart and of DINA (the pose, ITF, deformed hand
    /// and losses), for long runs; 1 records every iteration. At most 1000000.
    #[arg(long, default_value_t = 1, conflicts_with = "demos")]
    pub record_every: usize,
    /// Record the force arrows (each ITF point's pull, each penetrating point's push) every K-th
    /// iteration (0: never): the shares of the gradient the optimiser stepped on there, about
    /// 24 bytes per point. At most 1000000.
    #[arg(long, default_value_t = 10, conflicts_with = "demos")]
    pub forces_every: usize,
    /// Record the loss landscape at RINA's and DINA's results: 1D slices along the anchor's six
    /// axes, N samples each (21 when the flag is given without a number), and a 2D slice of
    /// about N/2 per side; at DINA's result half of N. Off by default: it costs
    /// 6 N + 12 + (N/2)^2 objective evaluations per result, about as much as the rest of the
    /// recording. 0 (none) or 3 to 101.
    #[arg(long, num_args = 0..=1, conflicts_with = "demos", value_parser = inputs::landscape)]
    pub landscape: Option<Option<usize>>,
    /// The view the recording opens on (the others are a tab away).
    #[arg(long, value_enum, default_value_t = OpenOn::Analogy, conflicts_with = "demos")]
    pub open_on: OpenOn,
}

/// `--open-on`: the recording's first view.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum OpenOn {
    /// The analogy in 3D (ITF, forces, contact).
    Analogy,
    /// Every restart's final pose side by side.
    Restarts,
    /// The loss landscape at RINA's result.
    Landscape,
    /// DINA's joint angles against their limits.
    Joints,
}

impl From<OpenOn> for dina::recorder::messages::FirstView {
    fn from(o: OpenOn) -> Self {
        match o {
            OpenOn::Analogy => Self::Analogy,
            OpenOn::Restarts => Self::Restarts,
            OpenOn::Landscape => Self::Landscape,
            OpenOn::Joints => Self::Joints,
        }
    }
}

impl MethodFlags {
    /// `--preset`, `--seed`, `--restarts` and `--iterations` on top of a demo file's settings,
    /// checked as the demo file's own (their bounds: [`dina::demo::limits`]).
    pub fn apply(&self, demo: &mut Demo) -> anyhow::Result<()> {
        let as_run = dina::demo::AsRun {
            preset: self.preset,
            seed: self.seed,
            restarts: self.restarts,
            iterations: self.iterations,
        };
        *demo = as_run.apply(demo).map_err(|e| {
            let flag = if e.key == "rina.restarts" { "--restarts" } else { "--iterations" };
            anyhow!("{flag} {}: {}", e.value, e.reason)
        })?;
        Ok(())
    }

    /// The pipeline's options (`dina run` and `dina run --demos` alike).
    pub fn options(&self, variant: dina::pipeline::Variant) -> Options {
        let mut options = Options { score: self.score, variant, ..Options::default() };
        options.weld_tolerance = self.weld_tolerance.unwrap_or(DEFAULT_WELD_TOLERANCE);
        options
    }

    /// The demo as `variant` runs it, checked before any work: its settings (a variant's setting
    /// may not contradict a flag: `--restarts 5 --variant dina@rina.restarts=2`), and the memory
    /// they need against what the machine has.
    pub fn check_as_run(&self, demo: &Demo, variant: &dina::pipeline::Variant) -> anyhow::Result<()> {
        for (flag, given, key) in [
            ("--restarts", self.restarts.is_some(), "rina.restarts"),
            ("--iterations", self.iterations.is_some(), "rina.iterations"),
        ] {
            anyhow::ensure!(
                !(given && variant.sets(key)),
                "{flag} and --variant {}: both set {key}; give it once",
                self.variant
            );
            // The variant's preset is applied after the flags: it would override them unseen.
            dina::demo::preset::check_clash(
                variant.preset,
                |k| given && k == key,
                &format!("--variant {}", self.variant),
            )
            .map_err(|e| anyhow!("{flag}: {e}"))?;
        }
        let mut run = demo.clone();
        variant.apply(&mut run).map_err(|e| anyhow!("--variant {}: {}: {e}", self.variant, demo.path.display()))?;
        inputs::check_settings_memory(&run)
    }
}

impl RunArgs {
    /// Every output of `dina run` (one analogy or a library), to check against `files`' inputs.
    pub fn add_outputs(&self, files: &mut Files) {
        let o = &self.outputs;
        files
            .output("--output", o.output.as_deref(), Written::Json)
            .mesh_output("--output-mesh", o.output_mesh.as_deref())
            .mesh_output("--output-mesh-rina", o.output_mesh_rina.as_deref())
            .mesh_output("--output-target", o.output_target.as_deref())
            .output("--record", self.recording.record.as_deref(), Written::Recording);
    }
}
