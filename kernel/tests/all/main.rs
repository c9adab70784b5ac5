//! The kernel's integration tests, in one test binary: one build and one link instead of one per file (the
//! release build of the generic kernel in each binary was most of the test command's time).
//! Each file is a module; its tests are `MODULE::NAME`:
//! `cargo test --release -p millstone-kernel --test all MODULE::` runs one file's tests.
//! A new test file here is a `mod` line below.

mod common;
mod counting_alloc;
mod ext_support;
mod mesh_support;

mod broad_phase;
mod collision_log;
mod conformance;
mod conventions;
mod determinism;
mod errors;
mod ext_adhesion;
mod ext_bridge;
mod ext_drag;
mod ext_lubrication;
mod ext_plastic;
mod ext_rolling_viscous;
mod ext_viscoelastic;
mod fill;
mod grid;
mod law_theory;
mod ledger;
mod mesh;
mod mesh_errors;
mod mesh_no_alloc;
mod mesh_world;
mod no_alloc;
mod paper_tangential;
mod rigs;
