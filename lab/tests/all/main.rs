//! The lab's integration tests, in one test binary: one build and one link instead of one per file (the
//! release build of the generic kernel in each binary was most of the test command's time).
//! Each file is a module; its tests are `MODULE::NAME`:
//! `cargo test --release -p millstone-lab --test all MODULE::` runs one file's tests.
//! A new test file here is a `mod` line below.

mod common;
mod diagnose_support;

mod checkpoint;
mod cli;
mod crash;
mod diagnose_bad_data;
mod diagnose_causes;
mod diagnose_cli;
mod diagnose_coverage;
mod diagnose_independent;
mod diagnose_jar_independent;
mod diagnose_long;
mod diagnose_report_bits;
mod diagnose_selection;
mod diagnose_threads;
mod fuzz;
mod mesh_scenario;
mod outputs;
mod paper_report;
mod predict;
mod reproduce;
mod scenario;
mod simd_cli;
mod slurm;
mod stats;
mod sweep;
mod window;
