//! Errors of construction, of commands, and of stepping. Small, `Copy`, `core::error::Error`.

use core::fmt;

/// A configuration that cannot be simulated; returned by [`crate::World::new`] and by the
/// functions that add balls.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ConfigError {
    /// A parameter is non-finite or outside its physical range.
    Invalid { what: &'static str, key: &'static str, value: f64, expected: &'static str },
    /// The time step is too large for the contacts it has to resolve.
    TimeStepTooLarge {
        dt: f64,
        /// Rayleigh time of the smallest ball, T_R = π R sqrt(ρ/G) / (0.1631 ν + 0.8766) [s].
        rayleigh_time: f64,
        /// Largest allowed dt / T_R.
        max_rayleigh_fraction: f64,
        /// Hertz contact time at the largest expected impact speed [s].
        hertz_time: f64,
        /// Smallest allowed number of steps per Hertz contact.
        min_steps_per_contact: f64,
        /// The impact speed the Hertz time is computed for [m/s].
        impact_speed: f64,
    },
    /// More balls than the world's capacity `N`.
    BallCapacity { capacity: usize },
    /// A ball does not fit: it overlaps a wall or another ball, or lies outside the jar.
    BallDoesNotFit { index: usize, overlaps_ball: Option<usize> },
    /// The requested number of balls cannot be placed without overlap in the jar.
    FillDoesNotFit { requested: usize, sites: usize },
    /// The mesh wall refuses the balls (beyond the grid's reach, too large for the mesh or for
    /// a concave crease of a smooth patch).
    Mesh(crate::mesh::MeshError),
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ConfigError::Invalid { what, key, value, expected } => {
                write!(f, "{what}.{key} = {value}: expected {expected}")
            }
            ConfigError::TimeStepTooLarge {
                dt,
                rayleigh_time,
                max_rayleigh_fraction,
                hertz_time,
                min_steps_per_contact,
                impact_speed,
            } => write!(
                f,
                "time step {dt:.3e} s is too large: Rayleigh time T_R = {rayleigh_time:.3e} s \
                 (dt/T_R = {:.3}, allowed <= {max_rayleigh_fraction}), Hertz contact time at \
                 {impact_speed} m/s t_H = {hertz_time:.3e} s ({:.1} steps per contact, needed >= \
                 {min_steps_per_contact})",
                dt / rayleigh_time,
                hertz_time / dt
            ),
            ConfigError::BallCapacity { capacity } => {
                write!(f, "ball capacity exceeded: this world holds at most {capacity} balls")
            }
            ConfigError::BallDoesNotFit { index, overlaps_ball: Some(j) } => {
                write!(f, "ball {index} does not fit: it overlaps ball {j}")
            }
            ConfigError::BallDoesNotFit { index, overlaps_ball: None } => {
                write!(f, "ball {index} does not fit: it overlaps a wall or lies outside the jar")
            }
            ConfigError::FillDoesNotFit { requested, sites } => write!(
                f,
                "{requested} balls do not fit the jar: the densest lattice placement found has {sites} sites"
            ),
            ConfigError::Mesh(e) => write!(f, "mesh wall: {e}"),
        }
    }
}

impl core::error::Error for ConfigError {}

/// A rejected rpm command; the jar's setpoint is unchanged.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum CommandError {
    NotFinite { rpm: f64 },
    OutOfRange { rpm: f64, min: f64, max: f64 },
}

impl fmt::Display for CommandError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            CommandError::NotFinite { rpm } => write!(f, "rpm {rpm} is not a finite number"),
            CommandError::OutOfRange { rpm, min, max } => {
                write!(f, "rpm {rpm} is outside the allowed range [{min}, {max}]")
            }
        }
    }
}

impl core::error::Error for CommandError {}

/// Why a step failed. The world refuses further steps after one.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum StepError {
    /// A position, velocity or angular velocity became NaN or infinite.
    NonFinite { ball: usize, step: u64 },
    /// More candidate ball–ball pairs than the contact capacity `C`.
    ContactCapacity { needed: usize, capacity: usize, step: u64 },
    /// A ball went through a wall (overlap larger than its radius).
    Escaped { ball: usize, step: u64 },
    /// A ball touches more smooth patches of the mesh wall than it has wall slots.
    WallContacts { ball: usize, found: usize, capacity: usize, step: u64 },
    /// The world failed before; it must be rebuilt.
    Poisoned,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            StepError::NonFinite { ball, step } => {
                write!(f, "ball {ball} has a non-finite state at step {step}")
            }
            StepError::ContactCapacity { needed, capacity, step } => write!(
                f,
                "contact table full at step {step}: {needed} candidate pairs, capacity {capacity}"
            ),
            StepError::Escaped { ball, step } => {
                write!(f, "ball {ball} passed through a jar wall at step {step}")
            }
            StepError::WallContacts { ball, found, capacity, step } => write!(
                f,
                "ball {ball} touches {found} smooth patches of the mesh wall at step {step}: at most {capacity} (its wall slots)"
            ),
            StepError::Poisoned => write!(f, "the world failed in an earlier step and cannot go on"),
        }
    }
}

impl core::error::Error for StepError {}
