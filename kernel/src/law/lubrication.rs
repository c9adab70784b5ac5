//! A viscous film between ball and wall (wet or pasty powder): the restitution depends on the
//! impact Stokes number (the `lubrication` cause of `millstone diagnose`).

use super::dynamic::SlotHistory;
use super::{Kinematics, NormalLaw, NormalOutput};
use crate::material::{damping_ratio, InteractionProps};
use crate::math::{sqrt, PI};

/// Critical Stokes number below which a sphere does not rebound from a wall through a viscous
/// film, St_c ≈ 10 (Joseph, Zenit, Hunt & Rosenwinkel 2001, J. Fluid Mech. 433, 329;
/// Gondret, Lance & Petit 2002, Phys. Fluids 14, 643).
pub const CRITICAL_STOKES_DEFAULT: f64 = 10.0;

/// Hertz spring and dashpot whose restitution is set, at first touch, by the impact Stokes
/// number of a viscous film (elastohydrodynamic theory, Davis, Serayssol & Hinch 1986,
/// J. Fluid Mech. 163, 479; Barnocky & Davis 1988; the form of Joseph et al. 2001):
///
/// St = m* v₀ / (6π μ_f R*²), e_wet = e_dry (1 − St_c / St) for St > St_c, else 0,
///
/// with v₀ = −V_n at first touch. The film removes a fixed momentum, 6π μ_f R*² ln(h₀/h_r) on
/// the approach and again on the separation, so the loss relative to the impact momentum falls
/// as 1/St and the ball sticks below St_c. The force is the paper's Hertz–dashpot, Eq. (3)
/// with Eqs. (4), (5), (8), (10), with the damping ratio β(e_wet) of the contact instead of
/// β(e_dry): the Hertz dashpot with γ_n ∝ δ^{1/4} has a speed-independent restitution equal to
/// the e it is built from (to 0.1 % down to e = 0.01, test `ext_lubrication`), so the rebound
/// follows the Stokes law exactly.
///
/// NOTE (in-contact model): the film's force acts before contact (at gaps h < h₀), which the
/// kernel's contact detection does not see (laws are called for δ_n > 0 only). Until the world
/// offers an interaction range, the film's momentum loss is realised through the restitution
/// of the contact it precedes; the rebound speeds, and therefore the trajectories a tracker
/// sees, are those of the Stokes law. μ_f and St_c enter only as St_c μ_f: a drop experiment
/// identifies the critical impact speed v_c = St_c 6π μ_f R*² / m*, and μ_f for a given St_c.
///
/// History ([`SlotHistory`]): `a` = v₀ [m/s]; `b` = 1 + damping factor 2√(5/6)|β(e_wet)|,
/// so `b ≥ 1` once set (0 = not yet touched).
///
/// Units: μ_f in Pa s, R* in m, m* in kg, v in m/s; F in N. Stored energy: ⅖ K_n δ_n² [J].
/// Channel: normal damping (the film's dissipation is the extra dashpot work), booked by the
/// ledger as −F_n,d V̄_n dt.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LubricatedHertz {
    /// Y* [Pa].
    pub y_eff: f64,
    /// Dry restitution e_dry [-], in (0, 1].
    pub dry_restitution: f64,
    /// Film viscosity μ_f [Pa s], ≥ 0 (0: dry contact).
    pub film_viscosity_pa_s: f64,
    /// Critical Stokes number St_c [-], > 0.
    pub critical_stokes: f64,
}

impl LubricatedHertz {
    /// The law for one kind of interaction: Y* and e_dry from the properties (e_dry = the
    /// coefficients' restitution), film viscosity μ_f [Pa s] and critical Stokes number St_c.
    pub fn from_props(p: &InteractionProps, film_viscosity_pa_s: f64, critical_stokes: f64) -> Self {
        LubricatedHertz {
            y_eff: p.y_eff,
            dry_restitution: p.coefficients.restitution,
            film_viscosity_pa_s,
            critical_stokes,
        }
    }

    /// Stokes number St = m* v / (6π μ_f R*²) of an impact at normal speed v [m/s] (∞ when dry).
    pub fn stokes_number(&self, m_eff: f64, r_eff: f64, v: f64) -> f64 {
        if self.film_viscosity_pa_s == 0.0 {
            return f64::INFINITY;
        }
        m_eff * v / (6.0 * PI * self.film_viscosity_pa_s * r_eff * r_eff)
    }

    /// The wet restitution e_dry (1 − St_c/St) (0 below St_c) at normal impact speed v.
    pub fn restitution(&self, m_eff: f64, r_eff: f64, v: f64) -> f64 {
        let st = self.stokes_number(m_eff, r_eff, v);
        if st > self.critical_stokes { self.dry_restitution * (1.0 - self.critical_stokes / st) } else { 0.0 }
    }

    /// Critical impact speed v_c = St_c 6π μ_f R*² / m* [m/s] below which the ball sticks.
    pub fn critical_speed(&self, m_eff: f64, r_eff: f64) -> f64 {
        self.critical_stokes * 6.0 * PI * self.film_viscosity_pa_s * r_eff * r_eff / m_eff
    }
}

/// 2 √(5/6) |β(e)|, the Hertz damping factor for restitution e (1 · 2√(5/6) for e = 0).
#[inline]
fn damping_factor(e: f64) -> f64 {
    let beta = if e > 0.0 { damping_ratio(e) } else { -1.0 };
    2.0 * sqrt(5.0 / 6.0) * (-beta)
}

impl NormalLaw for LubricatedHertz {
    type History = SlotHistory;

    #[inline(always)]
    fn force(&self, h: &mut SlotHistory, k: &Kinematics) -> NormalOutput {
        if h.b < 1.0 {
            let v0 = if k.v_n < 0.0 { -k.v_n } else { 0.0 };
            h.a = v0;
            h.b = 1.0 + damping_factor(self.restitution(k.m_eff, k.r_eff, v0));
        }
        let a = sqrt(k.r_eff * k.delta_n);
        let f_elastic = (4.0 / 3.0) * self.y_eff * a * k.delta_n;
        // γ_n = 2√(5/6)|β(e_wet)| √(S_n m*), S_n = 2 Y* a.
        let sqrt_radius_mass = sqrt(a * k.m_eff);
        let gamma_n = (h.b - 1.0) * sqrt(2.0 * self.y_eff) * sqrt_radius_mass;
        NormalOutput {
            f_elastic,
            f_damping: -gamma_n * k.v_n,
            contact_radius: a,
            sqrt_radius_mass,
            load: f_elastic,
            stored: 0.4 * f_elastic * k.delta_n,
        }
    }
}
