//! `millstone diagnose`: measured calibration-rig data against the model (issue "Diagnose").
//! Being built; see `lab/src/diagnose/` once it lands.

use crate::error::LabError;
use std::path::PathBuf;

/// Arguments of `millstone diagnose`.
#[derive(Clone, Debug, clap::Args)]
pub struct DiagnoseArgs {
    /// experiment.toml (the rig, the ball, the baseline model, the runs).
    pub experiment: PathBuf,
    /// measured.csv (run, t_s, x_m, y_m, z_m).
    pub measured: PathBuf,
    /// Write the report (JSON) here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write plots into this folder.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Write the extended model as a scenario fragment.
    #[arg(long)]
    pub model_out: Option<PathBuf>,
}

pub fn main(args: &DiagnoseArgs) -> Result<(), LabError> {
    Err(LabError::Other(format!("diagnose {}: not built yet", args.experiment.display())))
}
