//! Materials, contact coefficients and the effective pair properties of Eqs. (10)–(14).

use crate::error::ConfigError;
use crate::math::{ln, sqrt, PI};

/// An isotropic elastic solid: a ball or the jar wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Young's modulus Y [Pa].
    pub youngs_modulus_pa: f64,
    /// Poisson ratio ν [-], in [0, 0.5).
    pub poisson_ratio: f64,
    /// Density ρ [kg/m³] (unused for the wall).
    pub density_kg_m3: f64,
}

impl Material {
    /// Steel X46Cr13 with the lowered Young's modulus of the paper (Table 2, Section 2.4):
    /// Y = 2.05 GPa, ν = 0.235, ρ = 7700 kg/m³.
    pub const STEEL_SOFT: Material =
        Material { youngs_modulus_pa: 2.05e9, poisson_ratio: 0.235, density_kg_m3: 7700.0 };
    /// The same steel at its real Young's modulus, 205 GPa.
    pub const STEEL: Material =
        Material { youngs_modulus_pa: 205e9, poisson_ratio: 0.235, density_kg_m3: 7700.0 };

    /// Shear modulus G = Y / (2 (1 + ν)) [Pa].
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))
    }

    pub(crate) fn validate(&self, what: &'static str) -> Result<(), ConfigError> {
        let y = self.youngs_modulus_pa;
        if !(y.is_finite() && y > 0.0) {
            return Err(ConfigError::Invalid { what, key: "youngs_modulus_pa", value: y, expected: "finite and > 0" });
        }
        let nu = self.poisson_ratio;
        if !(nu.is_finite() && (0.0..0.5).contains(&nu)) {
            return Err(ConfigError::Invalid { what, key: "poisson_ratio", value: nu, expected: "in [0, 0.5)" });
        }
        Ok(())
    }
}

/// The three calibrated contact coefficients of Table 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    /// Coefficient of restitution e [-], in (0, 1].
    pub restitution: f64,
    /// Static (sliding) friction coefficient μ_s [-], ≥ 0.
    pub sliding_friction: f64,
    /// Rolling friction coefficient μ_r [-], ≥ 0.
    pub rolling_friction: f64,
}

impl Coefficients {
    /// Clean steel, Table 2 "standard": e = 0.68, μ_s = 0.7, μ_r = 0.01.
    pub const STANDARD: Coefficients = Coefficients { restitution: 0.68, sliding_friction: 0.7, rolling_friction: 0.01 };
    /// Calibrated with the NaBO₂·4H₂O + MgH₂ powder layer, Table 2: e = 0.3, μ_s = 0.3, μ_r = 0.045.
    pub const CALIBRATED: Coefficients = Coefficients { restitution: 0.3, sliding_friction: 0.3, rolling_friction: 0.045 };

    pub(crate) fn validate(&self, what: &'static str) -> Result<(), ConfigError> {
        let e = self.restitution;
        if !(e.is_finite() && e > 0.0 && e <= 1.0) {
            return Err(ConfigError::Invalid { what, key: "restitution", value: e, expected: "in (0, 1]" });
        }
        for (key, v) in [("sliding_friction", self.sliding_friction), ("rolling_friction", self.rolling_friction)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::Invalid { what, key, value: v, expected: "finite and >= 0" });
            }
        }
        Ok(())
    }
}

/// Effective Young's modulus, Eq. (11): 1/Y* = (1−ν₁²)/Y₁ + (1−ν₂²)/Y₂ [Pa].
pub fn effective_youngs(a: &Material, b: &Material) -> f64 {
    1.0 / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus_pa
        + (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus_pa)
}

/// Effective shear modulus, Eq. (12): 1/G* = 2(2−ν₁)(1+ν₁)/Y₁ + 2(2−ν₂)(1+ν₂)/Y₂ [Pa].
pub fn effective_shear(a: &Material, b: &Material) -> f64 {
    let t = |m: &Material| 2.0 * (2.0 - m.poisson_ratio) * (1.0 + m.poisson_ratio) / m.youngs_modulus_pa;
    1.0 / (t(a) + t(b))
}

/// Damping ratio β of Eq. (10): β = ln e / sqrt(ln² e + π²) (≤ 0; 0 for e = 1).
pub fn damping_ratio(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let l = ln(e);
    l / sqrt(l * l + PI * PI)
}

/// Effective radius, Eq. (13): 1/R* = 1/R₁ + 1/R₂ [m]; a wall is R₂ = ∞.
#[inline(always)]
pub fn effective(a: f64, b: f64) -> f64 {
    a * b / (a + b)
}

/// The properties of one kind of interaction (ball–ball or ball–wall) that every contact law
/// is built from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InteractionProps {
    /// Y* of Eq. (11) [Pa].
    pub y_eff: f64,
    /// G* of Eq. (12) [Pa].
    pub g_eff: f64,
    pub coefficients: Coefficients,
}

impl InteractionProps {
    pub fn new(a: &Material, b: &Material, coefficients: Coefficients) -> Self {
        InteractionProps { y_eff: effective_youngs(a, b), g_eff: effective_shear(a, b), coefficients }
    }
}
