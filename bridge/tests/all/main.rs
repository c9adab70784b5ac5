//! The bridge's integration tests, in one test binary: one build and one link instead of one per file (the
//! release build of the generic kernel in each binary was most of the test command's time).
//! Each file is a module; its tests are `MODULE::NAME`:
//! `cargo test --release -p millstone-bridge --test all MODULE::` runs one file's tests.
//! A new test file here is a `mod` line below.

mod common;

mod closed_loop;
mod controller_step;
mod fuzz;
mod interop_conventions;
mod interop_ros;
mod interop_shm;
mod launch;
mod monitor;
mod msg_layout;
mod resilience;
mod rviz_config;
