//! `nurbslice verify` stand-in for scripts/compare_peers.py while the CLI has no verify command:
//! `cargo run --release --example peer_verify -- OUT.gcode --model MODEL.step [--json] [...]`.
//! Same arguments and report as `nurbslice verify` (library code: gcode::cli::run_verify, the
//! exact sections from slice::Slicer).

use clap::Parser;
use nurbslice::gcode::cli::{VerifyArgs, run_verify};
use nurbslice::slice::{SliceOptions, Slicer, regions_of};
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    verify: VerifyArgs,
    /// The model the G-code was sliced from.
    #[arg(long)]
    model: PathBuf,
}

fn main() {
    let a = Args::parse();
    let model = match nurbslice::step::load(&a.model) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("peer_verify: {e}");
            std::process::exit(2);
        }
    };
    let slicer = Slicer::new(&model);
    let opts = SliceOptions::default();
    let reference = |z: f64| match slicer.section(z, &opts) {
        Ok(s) => regions_of(&s, None, opts.tolerance),
        Err(e) => {
            eprintln!("peer_verify: {e}");
            Vec::new()
        }
    };
    std::process::exit(run_verify(&a.verify, &reference));
}
