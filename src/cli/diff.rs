//! `dina diff A.rrd B.rrd [-o diff.rrd]`: what differs between two recordings of `dina run`
//! (the losses step by step, the provenance), printed, and with `-o` one recording that holds
//! both runs ([`dina::recorder::diff`]).

use clap::Args;
use dina::outputs::{Files, Written};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct DiffArgs {
    /// The first recording (`dina run --record`), shown opaque.
    a: PathBuf,
    /// The second, shown see-through.
    b: PathBuf,
    /// Write one recording that holds both runs, the first difference marked.
    #[arg(short = 'o', long = "output")]
    output: Option<PathBuf>,
}

pub fn run(args: DiffArgs) -> anyhow::Result<()> {
    let mut files = Files::default();
    files.input("the recording A", &args.a).input("the recording B", &args.b).output(
        "-o",
        args.output.as_deref(),
        Written::Recording,
    );
    files.check()?;
    let comparison = dina::recorder::diff::diff(&args.a, &args.b, args.output.as_deref())?;
    print!("{}", comparison.markdown(&args.a.display().to_string(), &args.b.display().to_string()));
    if let Some(out) = &args.output {
        println!("- written: {}", out.display());
    }
    Ok(())
}
