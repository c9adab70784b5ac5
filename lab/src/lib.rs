//! The `millstone` command's library: scenarios, running them, results, checkpoints.

pub mod attribute;
pub mod checkpoint;
pub mod collisions_csv;
pub mod diagnose;
pub mod error;
pub mod fit;
pub mod fsutil;
pub mod fuzzing;
pub mod interrupt;
pub mod map_window;
pub mod master;
pub mod mesh;
pub mod paper_report;
pub mod plots;
pub mod predict;
pub mod reproduce;
pub mod results;
pub mod run;
pub mod scenario;
pub mod series;
pub mod sim;
pub mod stats;
pub mod sweep;
pub mod vtk;
pub mod window;

pub use error::LabError;
pub use scenario::Scenario;
