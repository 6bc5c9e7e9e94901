//! Subcommands.

/// `println!` that ignores a closed stdout (`dina ... | head`): a report that nobody reads is not
/// worth a panic, and the work and the recording must finish.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

mod diff;
mod eval;
mod fit;
mod grasp;
mod import;
mod inputs;
mod interrupt;
mod itf;
mod replay;
mod run;

pub use interrupt::{interrupted, Interrupted};

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(name = "dina", version, about = "Deformable INteraction Analogy (DINA) with a Rerun visual debugger")]
pub struct Cli {
    /// Worker threads (default: all cores; at most one a core, as more only slow dina down).
    /// Results do not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Compute the IBS and ITF of a demo interaction (anchor + source); with no meshes, of the
    /// built-in demo (a ring hanging on a rack's peg).
    Itf(itf::ItfArgs),
    /// The built-in demo: `dina itf` on built-in objects, recorded to dina-demo.rrd by default.
    Demo(itf::DemoArgs),
    /// RINA, then DINA for a hand: the anchor's pose (and a hand's joint angles) on a target
    /// that reproduce the demo's ITF distances.
    Run(run::RunArgs),
    /// Author a hand demo: the hand approaches an object and closes its fingers on it.
    Grasp(grasp::GraspArgs),
    /// Fit a hand to 21 captured keypoints (a keypoints/1 file) and write it as a demo.
    Fit(fit::FitArgs),
    /// Bring a captured interaction in as a demo: `dina import hot3d SEQUENCE --objects DIR`.
    Import(import::ImportArgs),
    /// The paper's evaluation over a manifest of demo x target pairs and variants: a table of
    /// contact precision/recall/F1, penetration volume and IBS difference per variant.
    Eval(eval::EvalArgs),
    /// Run a recorded `dina run` again from the recording alone, and say whether the losses are
    /// identical bit for bit (and where they first differ).
    Replay(replay::ReplayArgs),
    /// What differs between two recordings of `dina run` (the losses step by step, the
    /// provenance), and with -o one recording that holds both.
    Diff(diff::DiffArgs),
    /// Print, as JSON, the entity paths recordings hold (for scripts that check recordings).
    #[command(hide = true)]
    Entities,
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    ctrlc::set_handler(|| interrupted().cancel())?;
    if let Some(n) = cli.threads {
        let cores = dina::parallel::cores();
        let threads = dina::parallel::useful_threads(n, cores).map_err(|e| anyhow::anyhow!("--threads {n}: {e}"))?;
        if threads < n {
            eprintln!(
                "warning: --threads {n} is more than the {cores} cores here: running {threads} (more threads than cores only slow dina down; the results are the same)"
            );
        }
        rayon::ThreadPoolBuilder::new().num_threads(threads).build_global()?;
    }
    match cli.command {
        Command::Itf(args) => itf::run(args),
        Command::Demo(args) => itf::run(args.into_itf()),
        Command::Run(args) => run::run(args),
        Command::Grasp(args) => grasp::run(args),
        Command::Fit(args) => fit::run(args),
        Command::Import(args) => import::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Diff(args) => diff::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Entities => {
            use dina::recorder::paths;
            let (fixed, timed) = paths::run_entities(true);
            let (_, rigid_timed) = paths::run_entities(false);
            say!(
                "{}",
                serde_json::json!({
                    "itf": paths::itf_entities(),
                    "run_static": fixed,
                    "run_timed": timed,
                    "run_timed_rigid": rigid_timed,
                    "run_landscape": paths::landscape_entities(true),
                })
            );
            Ok(())
        }
    }
}
