//! `dina run`: the analogy of a demo on a target (RINA, then DINA for a hand), optionally
//! recorded ([`one`]), or of every demo of a library on one target, ranked ([`library`]). The
//! flags ([`flags`]) become checked settings once; each mode is a short function over them.

mod flags;
mod library;
mod one;
mod print;

pub use flags::RunArgs;
pub use one::{execute, RunSettings};

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    if args.demos.is_some() {
        return library::run(args);
    }
    execute(&RunSettings::from_args(args)?).map(|_| ())
}
