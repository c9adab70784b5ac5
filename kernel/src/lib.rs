#![no_std]
#![doc = include_str!("../README.md")]
// Unsafe only where the step calls a function compiled for a SIMD path the CPU was checked to
// have, and for the SSE2 square root (`simd`, `math::sqrt`, `world::step`), each with its reason.
#![deny(unsafe_code)]

pub mod collision_log;
pub mod collisions;
pub mod contacts;
pub mod detect;
pub mod error;
pub mod fill;
pub mod grid;
pub mod jar;
pub mod law;
pub mod ledger;
pub mod material;
pub mod math;
pub mod mesh;
pub mod parallel;
pub mod profile;
pub mod rng;
pub mod simd;
pub mod snapshot;
pub mod state;
pub mod timestep;
pub mod world;

pub use error::{CommandError, ConfigError, StepError};
pub use jar::{rad_s_to_rpm, rpm_to_rad_s, JarMotion, Stadium, Wall, WallShape};
pub use law::{ContactLaw, HertzMindlin, Laws};
pub use material::{Coefficients, InteractionProps, Material};
pub use math::Vec3;
pub use parallel::{Fork, Serial};
pub use world::{BallInit, Drag, DriveStats, JarProbe, LoggedRunError, World, WorldConfig};
