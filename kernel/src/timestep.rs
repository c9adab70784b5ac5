//! Time-step limits: the Rayleigh time and the Hertz contact time.

use crate::math::{pow, sqrt, PI};

/// Rayleigh time of a sphere, T_R = π R √(ρ/G) / (0.1631 ν + 0.8766) [s]
/// (the time a Rayleigh wave needs to cross it; Li, Xu & Thornton 2005; LIGGGHTS
/// `fix check/timestep/gran`).
pub fn rayleigh_time(radius: f64, density: f64, shear_modulus: f64, poisson: f64) -> f64 {
    PI * radius * sqrt(density / shear_modulus) / (0.1631 * poisson + 0.8766)
}

/// Duration of an undamped Hertz impact at normal speed v [s]:
/// t_H = 2.9432 δ_max / v = 2.8683 (m*² / (R* Y*² v))^{1/5}, with
/// δ_max = (15 m* v² / (16 Y* √R*))^{2/5} (Johnson 1985, §11.4).
pub fn hertz_time(m_eff: f64, r_eff: f64, y_eff: f64, v: f64) -> f64 {
    HERTZ_TIME_FACTOR * hertz_max_overlap(m_eff, r_eff, y_eff, v) / v
}

/// Largest overlap of an undamped Hertz impact at normal speed v [m].
pub fn hertz_max_overlap(m_eff: f64, r_eff: f64, y_eff: f64, v: f64) -> f64 {
    pow(15.0 * m_eff * v * v / (16.0 * y_eff * sqrt(r_eff)), 0.4)
}

/// 2 ∫₀¹ (1 − x^{5/2})^{−½} dx = 0.8 B(2/5, 1/2) = 2.943 275 …
pub const HERTZ_TIME_FACTOR: f64 = 2.943_275_184_324_704_7;

/// Limits a world checks its time step against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepLimits {
    /// Largest allowed dt / T_R (default 0.1).
    pub max_rayleigh_fraction: f64,
    /// Fewest steps per Hertz contact at the largest expected impact speed (default 50).
    pub min_steps_per_contact: f64,
    /// Largest expected normal impact speed [m/s]; 0 means 2 A Ω_max + 1 m/s.
    pub max_impact_speed_m_s: f64,
}

impl Default for StepLimits {
    fn default() -> Self {
        StepLimits { max_rayleigh_fraction: 0.1, min_steps_per_contact: 50.0, max_impact_speed_m_s: 0.0 }
    }
}
