//! Elastic–perfectly plastic contact after Thornton (1997): the normal restitution falls as
//! v^{−1/4} above the yield speed (the plastic form of the `restitution_velocity` cause of
//! `millstone diagnose`).

use super::dynamic::SlotHistory;
use super::{Kinematics, NormalLaw, NormalOutput};
use crate::math::{pow, sqrt, PI};

/// Thornton's (1997) elastic–perfectly plastic normal force (J. Appl. Mech. 64, 383), in the
/// overlap δ with Y* and R*, limiting contact pressure p_y:
///
/// - loading, elastic: F = 4/3 Y* √R* δ^{3/2} while δ ≤ δ_y = R* (π p_y / (2 Y*))²;
/// - loading, plastic: F = F_y + π p_y R* (δ − δ_y), F_y = 4/3 Y* √R* δ_y^{3/2};
/// - unloading from (δ*, F*): Hertz with a flatter radius, F = 4/3 Y* √R_p (δ − δ_p)^{3/2},
///   R_p = 4 Y* / (3 F*) ((2 F* + F_y) / (2π p_y))^{3/2}, δ_p = δ* − (3 F* / (4 Y* √R_p))^{2/3};
///   the contact ends at the permanent deformation δ_p.
///
/// Restitution (Thornton's closed form, [`thornton_restitution`]): 1 below the yield speed
/// v_y = √(2 W_y / m*), W_y = 2/5 F_y δ_y (the elastic energy at δ_y), and falling as
/// (v_y / v)^{1/4} well above it.
///
/// History ([`SlotHistory`]): `a` = δ*, the largest overlap so far; `b` = F* there (0 before the
/// first contact step). Every contact starts from a fresh surface (the history is reset with the
/// contact).
///
/// Ledger: the plastic work is booked as damping: while loading beyond yield the force splits
/// into the part the unloading curve from the current δ* would give back (`f_elastic`) and the
/// rest (`f_damping`, ≥ 0 while approaching); unloading is elastic. The stored energy is that of
/// the unloading curve, 2/5 F (δ − δ_p). NOTE: δ* moves while loading, so the stored energy of a
/// step is that of the curve at its end; the ledger's residual over an impact is of the order of
/// the step's share of the plastic work, not zero.
///
/// Units: Y*, p_y in Pa; R*, δ in m; F in N. Friction load: the total normal force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlasticHertz {
    /// Y* [Pa].
    pub y_eff: f64,
    /// Limiting contact pressure p_y [Pa] (> 0).
    pub yield_pressure_pa: f64,
}

impl PlasticHertz {
    pub fn new(y_eff: f64, yield_pressure_pa: f64) -> Self {
        PlasticHertz { y_eff, yield_pressure_pa }
    }

    pub fn from_props(p: &crate::material::InteractionProps, yield_pressure_pa: f64) -> Self {
        Self::new(p.y_eff, yield_pressure_pa)
    }

    /// Yield overlap δ_y [m] for R*.
    pub fn yield_overlap(&self, r_eff: f64) -> f64 {
        let q = PI * self.yield_pressure_pa / (2.0 * self.y_eff);
        r_eff * q * q
    }

    /// Impact speed at which yield begins, v_y [m/s] (the elastic energy at δ_y is m* v_y²/2).
    pub fn yield_speed(&self, m_eff: f64, r_eff: f64) -> f64 {
        let dy = self.yield_overlap(r_eff);
        let k = (4.0 / 3.0) * self.y_eff * sqrt(r_eff);
        sqrt(2.0 * 0.4 * k * pow(dy, 2.5) / m_eff)
    }

    fn loading(&self, r_eff: f64, d: f64) -> f64 {
        let k = (4.0 / 3.0) * self.y_eff * sqrt(r_eff);
        let dy = self.yield_overlap(r_eff);
        if d <= dy { k * d * sqrt(d) } else { k * dy * sqrt(dy) + PI * self.yield_pressure_pa * r_eff * (d - dy) }
    }

    /// (√R_p, δ_p) of the unloading curve from (δ*, F*).
    fn unloading(&self, r_eff: f64, d_max: f64, f_max: f64) -> (f64, f64) {
        let dy = self.yield_overlap(r_eff);
        if d_max <= dy || f_max <= 0.0 {
            return (sqrt(r_eff), 0.0);
        }
        let k = (4.0 / 3.0) * self.y_eff * sqrt(r_eff);
        let fy = k * dy * sqrt(dy);
        let rp = 4.0 * self.y_eff / (3.0 * f_max) * pow((2.0 * f_max + fy) / (2.0 * PI * self.yield_pressure_pa), 1.5);
        let srp = sqrt(rp);
        (srp, d_max - pow(3.0 * f_max / (4.0 * self.y_eff * srp), 2.0 / 3.0))
    }
}

/// Thornton's closed-form restitution of a normal impact at speed v onto a wall (or of two
/// spheres with R*, m*), for the limiting pressure p_y.
pub fn thornton_restitution(law: &PlasticHertz, m_eff: f64, r_eff: f64, v: f64) -> f64 {
    let vy = law.yield_speed(m_eff, r_eff);
    if v <= vy {
        return 1.0;
    }
    let x = vy / v;
    sqrt(6.0 * sqrt(3.0) / 5.0) * sqrt(1.0 - x * x / 6.0) * pow(x / (x + 2.0 * sqrt(6.0 / 5.0 - x * x / 5.0)), 0.25)
}

impl NormalLaw for PlasticHertz {
    type History = SlotHistory;

    #[inline(always)]
    fn force(&self, h: &mut SlotHistory, k: &Kinematics) -> NormalOutput {
        let d = k.delta_n;
        let r = k.r_eff;
        let (f_elastic, f_damping, stored) = if d >= h.a {
            // Loading: the force follows the loading curve; the recoverable part is the
            // unloading curve from here.
            let f = self.loading(r, d);
            h.a = d;
            h.b = f;
            let (srp, dp) = self.unloading(r, d, f);
            let x = (d - dp).max(0.0);
            let fe = (4.0 / 3.0) * self.y_eff * srp * x * sqrt(x);
            (fe, f - fe, 0.4 * fe * x)
        } else {
            let (srp, dp) = self.unloading(r, h.a, h.b);
            let x = (d - dp).max(0.0);
            let fe = (4.0 / 3.0) * self.y_eff * srp * x * sqrt(x);
            (fe, 0.0, 0.4 * fe * x)
        };
        let a = sqrt(r * d);
        NormalOutput {
            f_elastic,
            f_damping,
            contact_radius: a,
            sqrt_radius_mass: sqrt(a * k.m_eff),
            load: f_elastic + f_damping,
            stored,
        }
    }
}
