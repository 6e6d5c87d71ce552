//! `bench`: the same command as `study bench` ([`sphmood::studies::bench`]):
//! CPU per particle-step on the Sod tube, 2D lattices and BWP1, written to
//! `reports/bench/`.

use clap::Parser;
use std::process::ExitCode;

/// Command line of `bench`.
#[derive(Parser)]
#[command(
    name = "bench",
    about = "Throughput of SPH-ALE / SPH-MOOD-MLS steps on the Sod tube, 2D lattices and BWP1 (the same as `study bench`)"
)]
struct Cli {
    #[command(flatten)]
    args: sphmood::studies::bench::Args,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match sphmood::studies::bench::run(&cli.args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
