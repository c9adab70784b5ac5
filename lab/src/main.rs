//! `millstone`: run scenarios, sweeps, master curves and predictions; diagnose measured data.

use clap::{Parser, Subcommand};
use millstone_lab::run::{run, RunOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "millstone", version, about = "DEM of a high-energy ball mill: where the mechanical energy goes")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scenario (settle, then drive) and write results.json, series.csv and plots.
    Run {
        /// Scenario TOML (optional with --resume: the checkpoint holds its scenario).
        scenario: Option<PathBuf>,
        /// Continue a run from a checkpoint, bit for bit.
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Write a checkpoint every T seconds of simulated time (atomically).
        #[arg(long, value_name = "T")]
        checkpoint_every: Option<f64>,
        /// Output folder (default out/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write ParaView (legacy VTK) files of balls and jar into DIR.
        #[arg(long, value_name = "DIR")]
        vtk: Option<PathBuf>,
        /// Steps between VTK frames.
        #[arg(long, default_value_t = 10_000)]
        vtk_every: u64,
        /// No progress bar or summary.
        #[arg(long)]
        quiet: bool,
    },
    /// Compare measured calibration-rig data with the model, name what it misses, fit the
    /// extension and report the gain.
    Diagnose(millstone_lab::diagnose::DiagnoseArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Lab worlds are ~10 MB values: run on a thread with a large stack.
    millstone_lab::sim::with_big_stack(move || match execute(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("millstone: error: {e}");
            ExitCode::FAILURE
        }
    })
}

fn execute(cli: Cli) -> Result<(), millstone_lab::LabError> {
    match cli.command {
        Command::Run { scenario, resume, checkpoint_every, out, vtk, vtk_every, quiet } => {
            if let Some(t) = checkpoint_every {
                if !(t.is_finite() && t > 0.0) {
                    return Err(millstone_lab::LabError::Other(format!("--checkpoint-every {t}: expected a positive number of seconds")));
                }
            }
            let opts = RunOptions { checkpoint_every_s: checkpoint_every, resume, out, vtk, vtk_every, quiet, stop_after_steps: None };
            run(scenario.as_deref(), &opts)?;
            Ok(())
        }
        Command::Diagnose(args) => millstone_lab::diagnose::main(&args),
    }
}
