//! A liquid bridge between a ball and a wall or two balls (wet or pasty powder): a viscous
//! normal force through the film and, optionally, the capillary attraction of the meniscus,
//! acting across the gap before and after contact and in contact (the `lubrication` cause's
//! force law in `millstone diagnose`; the cohesion slot of LIGGGHTS' `easo/capillary/viscous`).
//!
//! Contact laws act on overlapping contacts only, so the bridge is applied by its own stage of
//! the step (`World::bridge_forces`, after the wall laws and before the kick), for every ball
//! and wall slot and every pair of balls whose bridge exists; this module holds the force law.

use crate::error::ConfigError;
use crate::math::{cos, sqrt, PI};

/// The bridge's parameters (one liquid for ball–ball and ball–wall bridges).
///
/// A bridge **forms** when the surface gap d (distance of the surfaces, < 0 in contact) falls
/// to the film thickness h_f (the liquid layers meet; 0: at contact, as in LIGGGHTS), and it
/// **ruptures** when d exceeds the rupture distance d_r ≥ h_f (0.99 … 1.1 V^{1/3} for a
/// pendular bridge of volume V, Lian, Thornton & Adams 1993: d_r ≈ (1 + θ/2) V^{1/3}). While it
/// exists it pushes the surfaces apart along the contact normal n with
///
/// F_n = F_visc + F_cap,
///
/// - F_visc = −6π μ R*² V_n / max(d, d_min), Reynolds' lubrication force between a sphere of
///   radius R* and a plane (or two spheres, reduced radius R*) at gap d (Reynolds 1886; Adams &
///   Perchard 1985; Shi & McCarthy 2008, Eq. 40, as LIGGGHTS): V_n < 0 approaching, so it resists
///   approach and separation alike; d_min (roughness, the film that never drains) keeps it
///   finite, and it holds in contact too. Its magnitude is capped at m* |V_n| / dt, the force
///   that stops the normal motion within one step: it cannot reverse it (explicit integration of
///   a stiff damper);
/// - F_t = −6π μ R* (8/15 ln(R*/d) + 0.9588) V_t, d = max(d, d_min): the film's resistance to the
///   slip V_t of the contact point (a sphere translating along a wall, Goldman, Cox & Brenner
///   1967, Chem. Eng. Sci. 22, 637, their near-wall asymptote; LIGGGHTS' form), at the contact
///   point, capped at m_t |V_t| / dt (m_t the contact point's tangential mass, rotation included);
/// - F_cap = −4π R* γ cos θ / (1 + 2.1 ŝ + 10 ŝ²), ŝ = (max(d, 0)/2) √(2R*/V): the capillary
///   attraction of a pendular bridge of volume V (Willett, Adams, Johnson & Seville 2000, Langmuir
///   16, 9396, Eq. 16 for equal spheres, written in R* = R/2; for a sphere and a plane, R* = R,
///   the contact value 4π R γ cos θ is exact, the decay with ŝ an approximation). Off when γ = 0.
///
/// Energy: every part is booked in the ledger's cohesion channel as −(F·V̄ + τ·ω̄) dt (the viscous
/// parts ≥ 0 at every step; the capillary part is returned on separation less than it took on
/// approach — it forms at h_f and breaks at d_r — so a full approach–rupture cycle loses
/// W_cap = ∫_{h_f}^{d_r} |F_cap| dd ≥ 0, [`LiquidBridge::capillary_work`]).
///
/// Momentum: a ball of mass m* passing the film without other forces changes its normal speed
/// by (6π μ R*²/m*) ln(d_a/d_b) between gaps d_a and d_b ≥ d_min ([`LiquidBridge::viscous_speed_change`]),
/// a fixed momentum per approach and per separation, so slow impacts lose relatively more
/// (the Stokes-number law of a wet impact, Davis, Serayssol & Hinch 1986).
///
/// NOTE (what is left out): the film's resistance to rolling and twisting, the liquid's transfer
/// between surfaces at rupture, and the film's elastohydrodynamic deformation; the bridge does not
/// change the contact law's friction load (the capillary attraction raises the load only through
/// the overlap it causes).
///
/// Units: μ in Pa s, h_f, d_r, d_min in m, γ in N/m, θ in rad, V in m³; F in N.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LiquidBridge {
    /// Viscosity μ of the liquid [Pa s], ≥ 0 (0 with γ = 0: no bridge).
    pub viscosity_pa_s: f64,
    /// Film thickness h_f [m], ≥ 0: the gap at which a bridge forms on approach.
    pub film_thickness_m: f64,
    /// Rupture distance d_r [m], ≥ h_f and > 0: the gap at which it breaks.
    pub rupture_distance_m: f64,
    /// Smallest gap of the viscous force d_min [m], > 0 (in contact too).
    pub min_gap_m: f64,
    /// Surface tension γ [N/m], ≥ 0 (0: no capillary force).
    pub surface_tension_n_m: f64,
    /// Contact angle θ [rad], in [0, π/2].
    pub contact_angle_rad: f64,
    /// Liquid volume of one bridge V [m³], > 0 when γ > 0 (the capillary force's decay).
    pub liquid_volume_m3: f64,
}

/// The two parts of a bridge's normal force [N] (along n, > 0 repulsive).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BridgeForce {
    pub viscous: f64,
    pub capillary: f64,
}

impl BridgeForce {
    #[inline(always)]
    pub fn total(&self) -> f64 {
        self.viscous + self.capillary
    }
}

/// ∫₀^x ds / (1 + 2.1 s + 10 s²) = (2/√q) [atan((20 s + 2.1)/√q)]₀^x, q = 40 − 2.1².
fn willett_integral(x: f64) -> f64 {
    let q = sqrt(40.0 - 2.1 * 2.1);
    (2.0 / q) * (libm::atan((20.0 * x + 2.1) / q) - libm::atan(2.1 / q))
}

impl LiquidBridge {
    /// No bridge.
    pub const OFF: LiquidBridge = LiquidBridge {
        viscosity_pa_s: 0.0,
        film_thickness_m: 0.0,
        rupture_distance_m: 0.0,
        min_gap_m: 0.0,
        surface_tension_n_m: 0.0,
        contact_angle_rad: 0.0,
        liquid_volume_m3: 0.0,
    };

    /// A viscous bridge of viscosity μ [Pa s] that forms at gap `film_thickness_m`, breaks at
    /// `rupture_distance_m`, with the smallest gap `min_gap_m` (no capillary force).
    pub const fn viscous(viscosity_pa_s: f64, film_thickness_m: f64, rupture_distance_m: f64, min_gap_m: f64) -> LiquidBridge {
        LiquidBridge { viscosity_pa_s, film_thickness_m, rupture_distance_m, min_gap_m, ..LiquidBridge::OFF }
    }

    /// The same bridge with the capillary force of surface tension γ [N/m], contact angle θ
    /// [rad] and bridge volume V [m³].
    pub const fn with_capillary(self, surface_tension_n_m: f64, contact_angle_rad: f64, liquid_volume_m3: f64) -> LiquidBridge {
        LiquidBridge { surface_tension_n_m, contact_angle_rad, liquid_volume_m3, ..self }
    }

    /// Whether bridges act at all.
    pub fn is_on(&self) -> bool {
        self.viscosity_pa_s != 0.0 || self.surface_tension_n_m != 0.0
    }

    /// Checks every value (only when the bridge is on); the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |key, value, expected| Err(ConfigError::Invalid { what: "bridge", key, value, expected });
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !nonneg(self.viscosity_pa_s) {
            return err("viscosity_pa_s", self.viscosity_pa_s, "finite and >= 0");
        }
        if !nonneg(self.surface_tension_n_m) {
            return err("surface_tension_n_m", self.surface_tension_n_m, "finite and >= 0");
        }
        if !self.is_on() {
            return Ok(());
        }
        if !nonneg(self.film_thickness_m) {
            return err("film_thickness_m", self.film_thickness_m, "finite and >= 0");
        }
        if !(self.rupture_distance_m.is_finite() && self.rupture_distance_m > 0.0 && self.rupture_distance_m >= self.film_thickness_m) {
            return err("rupture_distance_m", self.rupture_distance_m, "finite, > 0 and >= film_thickness_m");
        }
        if !(self.min_gap_m.is_finite() && self.min_gap_m > 0.0) {
            return err("min_gap_m", self.min_gap_m, "finite and > 0");
        }
        if !(self.contact_angle_rad.is_finite() && (0.0..=0.5 * PI).contains(&self.contact_angle_rad)) {
            return err("contact_angle_rad", self.contact_angle_rad, "in [0, pi/2]");
        }
        if self.surface_tension_n_m > 0.0 && !(self.liquid_volume_m3.is_finite() && self.liquid_volume_m3 > 0.0) {
            return err("liquid_volume_m3", self.liquid_volume_m3, "finite and > 0 with a surface tension");
        }
        Ok(())
    }

    /// Whether a bridge forms (absent before) or holds (present before) at gap d [m].
    #[inline(always)]
    pub fn exists(&self, gap: f64, before: bool) -> bool {
        if before { gap <= self.rupture_distance_m } else { gap <= self.film_thickness_m }
    }

    /// The viscous part at gap d [m] and normal relative speed V_n [m/s] (< 0 approaching),
    /// uncapped [N].
    #[inline(always)]
    pub fn viscous_force(&self, gap: f64, v_n: f64, r_eff: f64) -> f64 {
        let d = if gap > self.min_gap_m { gap } else { self.min_gap_m };
        -6.0 * PI * self.viscosity_pa_s * r_eff * r_eff * v_n / d
    }

    /// The coefficient c_t of the tangential viscous force F_t = −c_t V_t at gap d [N s/m].
    #[inline(always)]
    pub fn tangential_coefficient(&self, gap: f64, r_eff: f64) -> f64 {
        let d = if gap > self.min_gap_m { gap } else { self.min_gap_m };
        let log = crate::math::ln(r_eff / d);
        6.0 * PI * self.viscosity_pa_s * r_eff * ((8.0 / 15.0) * (if log > 0.0 { log } else { 0.0 }) + 0.9588)
    }

    /// The tangential viscous force on the contact point slipping at `v_t` (⟂ n) [N], capped at
    /// m_t |V_t| / dt for a contact point of tangential mass `m_t` [kg].
    #[inline(always)]
    pub fn tangential_force(&self, gap: f64, v_t: crate::math::Vec3, r_eff: f64, m_t: f64, dt: f64) -> crate::math::Vec3 {
        let c = self.tangential_coefficient(gap, r_eff);
        let cap = m_t / dt;
        v_t * -(if c < cap { c } else { cap })
    }

    /// The capillary part at gap d [m] (its contact value for d ≤ 0), ≤ 0 [N].
    #[inline(always)]
    pub fn capillary_force(&self, gap: f64, r_eff: f64) -> f64 {
        if self.surface_tension_n_m == 0.0 {
            return 0.0;
        }
        let s = 0.5 * (if gap > 0.0 { gap } else { 0.0 }) * sqrt(2.0 * r_eff / self.liquid_volume_m3);
        -4.0 * PI * r_eff * self.surface_tension_n_m * cos(self.contact_angle_rad) / (1.0 + 2.1 * s + 10.0 * s * s)
    }

    /// Both parts at gap d, normal speed V_n, for reduced radius R* and mass m* at step dt, the
    /// viscous one capped at m* |V_n| / dt.
    #[inline(always)]
    pub fn force(&self, gap: f64, v_n: f64, r_eff: f64, m_eff: f64, dt: f64) -> BridgeForce {
        let mut viscous = self.viscous_force(gap, v_n, r_eff);
        let cap = m_eff * (if v_n < 0.0 { -v_n } else { v_n }) / dt;
        if viscous > cap {
            viscous = cap;
        } else if viscous < -cap {
            viscous = -cap;
        }
        BridgeForce { viscous, capillary: self.capillary_force(gap, r_eff) }
    }

    /// The change of the normal speed of a body of mass m* [kg] moved by the viscous force
    /// alone from gap d_a to d_b (both ≥ d_min) [m/s]: (6π μ R*²/m*) ln(d_a/d_b) (positive on
    /// an approach, d_b < d_a: the approach slows; negative on a separation).
    pub fn viscous_speed_change(&self, d_a: f64, d_b: f64, r_eff: f64, m_eff: f64) -> f64 {
        6.0 * PI * self.viscosity_pa_s * r_eff * r_eff / m_eff * crate::math::ln(d_a / d_b)
    }

    /// Work the capillary force does against a separation from gap `from` to `to` (≥ 0) [J],
    /// in closed form: (4π R* γ cos θ / k) [I(k d)], k = ½ √(2R*/V), I the integral of
    /// 1/(1 + 2.1 s + 10 s²).
    pub fn capillary_work(&self, from: f64, to: f64, r_eff: f64) -> f64 {
        if self.surface_tension_n_m == 0.0 {
            return 0.0;
        }
        let k = 0.5 * sqrt(2.0 * r_eff / self.liquid_volume_m3);
        let f0 = 4.0 * PI * r_eff * self.surface_tension_n_m * cos(self.contact_angle_rad);
        let (a, b) = (if from > 0.0 { from } else { 0.0 }, if to > 0.0 { to } else { 0.0 });
        f0 / k * (willett_integral(k * b) - willett_integral(k * a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bridge() -> LiquidBridge {
        LiquidBridge {
            viscosity_pa_s: 0.05,
            film_thickness_m: 2e-5,
            rupture_distance_m: 4e-4,
            min_gap_m: 1e-6,
            surface_tension_n_m: 0.07,
            contact_angle_rad: 0.3,
            liquid_volume_m3: 1e-10,
        }
    }

    /// Each part against its formula at hand-picked values, the cap, and the hysteresis.
    #[test]
    fn forces_by_hand() {
        let b = bridge();
        let r = 0.005;
        // 6π · 0.05 · 25e-6 · 0.1 / 1e-4 = 2.356 194 49e-2 N, repulsive on approach.
        let f = b.viscous_force(1e-4, -0.1, r);
        assert!((f / 2.356_194_490_192_345e-2 - 1.0).abs() < 1e-12, "{f}");
        // Below d_min and in contact: at d_min.
        assert_eq!(b.viscous_force(-1e-5, -0.1, r), b.viscous_force(1e-6, -0.1, r));
        assert!(b.viscous_force(1e-4, 0.1, r) < 0.0, "separating: pulls back");
        // The contact value 4π R γ cos θ, and at gap d the decay with ŝ = (d/2) √(2R/V).
        let f0 = 4.0 * PI * r * 0.07 * 0.3f64.cos();
        assert!((b.capillary_force(-1e-6, r) + f0).abs() < 1e-15);
        let s = 0.5 * 1e-4 * (2.0 * r / 1e-10f64).sqrt();
        assert!((b.capillary_force(1e-4, r) + f0 / (1.0 + 2.1 * s + 10.0 * s * s)).abs() < 1e-15);
        // The cap: m |V_n| / dt.
        let g = b.force(1e-6, -1.0, r, 1e-6, 1e-3);
        assert_eq!(g.viscous, 1e-6 * 1.0 / 1e-3);
        // Forms at h_f, holds to d_r.
        assert!(!b.exists(3e-5, false) && b.exists(2e-5, false));
        assert!(b.exists(4e-4, true) && !b.exists(4.1e-4, true));
    }

    /// The capillary work in closed form against a midpoint quadrature of the force.
    #[test]
    fn capillary_work_matches_quadrature() {
        let b = bridge();
        let r = 0.005;
        let n = 200_000;
        let h = b.rupture_distance_m / n as f64;
        let q: f64 = (0..n).map(|k| -b.capillary_force((k as f64 + 0.5) * h, r) * h).sum();
        let w = b.capillary_work(0.0, b.rupture_distance_m, r);
        assert!((w / q - 1.0).abs() < 1e-8, "closed form {w} vs quadrature {q}");
    }

    #[test]
    fn validation_names_the_key() {
        assert!(LiquidBridge::OFF.validate().is_ok());
        assert!(bridge().validate().is_ok());
        let bad = [
            (LiquidBridge { viscosity_pa_s: -1.0, ..bridge() }, "viscosity_pa_s"),
            (LiquidBridge { rupture_distance_m: 1e-5, ..bridge() }, "rupture_distance_m"),
            (LiquidBridge { min_gap_m: 0.0, ..bridge() }, "min_gap_m"),
            (LiquidBridge { contact_angle_rad: 2.0, ..bridge() }, "contact_angle_rad"),
            (LiquidBridge { liquid_volume_m3: 0.0, ..bridge() }, "liquid_volume_m3"),
            (LiquidBridge { film_thickness_m: f64::NAN, ..bridge() }, "film_thickness_m"),
        ];
        for (b, key) in bad {
            match b.validate() {
                Err(ConfigError::Invalid { what: "bridge", key: k, .. }) => assert_eq!(k, key),
                other => panic!("{key}: {other:?}"),
            }
        }
    }
}
