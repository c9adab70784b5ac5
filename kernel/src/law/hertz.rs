//! Hertz normal spring with the viscoelastic damping of Eqs. (4), (5), (8), (10).

use super::lanes::{neg, select, KinematicsX, NormalOutputX, F};
use super::{Kinematics, NormalLaw, NormalOutput};
use crate::material::{damping_ratio, InteractionProps};
use crate::math::sqrt;

/// Whether the total normal force may turn attractive at the end of a contact.
///
/// The paper's Eq. (3) does not clamp: the damping term −γ_n V_n may exceed the spring force
/// while the balls separate, and the force turns attractive for the last part of the contact.
/// Only then does the restitution equal e exactly (γ_n ∝ δ^¼ makes the Hertz–dashpot
/// restitution independent of the impact speed, and the √(5/6) factor of Eq. 5 makes it equal
/// to e). With the clamp the balls leave faster: e = 0.3 gives 0.397, e = 0.68 gives 0.701
/// (test `law_theory::clamp_raises_restitution`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NormalClamp {
    /// Eq. (3) as written; the restitution equals e. The default.
    #[default]
    None,
    /// The total normal force is clamped at zero (never attractive).
    NonAttractive,
}

/// Hertz normal force, Eq. (3) normal part with Eqs. (4), (5), (8), (10):
///
/// F_n = K_n δ_n − γ_n V_n, K_n = 4/3 Y* √(R* δ_n), γ_n = −2 √(5/6) β √(S_n m*),
/// S_n = 2 Y* √(R* δ_n), β = ln e / √(ln² e + π²).
///
/// Units: Y* in Pa, R* in m, m* in kg, δ_n in m, V_n in m/s, F in N.
/// Stored energy: U = 2/5 K_n δ_n² = 8/15 Y* √R* δ_n^{5/2} [J].
/// Friction load: the elastic force K_n δ_n ≥ 0 (see [`crate::law::MindlinHistory`] for why);
/// the rolling slot uses it as it is, the tangential slot as it is or, with
/// [`crate::law::FrictionLoad::Total`], together with `f_damping` (|K_n δ_n − γ_n V_n|).
/// Channel: normal damping (Eq. 17), booked by the ledger as −F_n,d·V̄_n dt.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hertz {
    /// Y* [Pa].
    pub y_eff: f64,
    /// 2 √(5/6) |β| [-].
    pub damping_factor: f64,
    /// 2 √(5/6) |β| √(2 Y*): γ_n = this × √(a m*) [√Pa].
    pub gamma_factor: f64,
    pub clamp: NormalClamp,
}

impl Hertz {
    pub fn from_props(p: &InteractionProps) -> Self {
        let beta = damping_ratio(p.coefficients.restitution);
        let damping_factor = 2.0 * sqrt(5.0 / 6.0) * (-beta);
        Hertz { y_eff: p.y_eff, damping_factor, gamma_factor: damping_factor * sqrt(2.0 * p.y_eff), clamp: NormalClamp::None }
    }
}

impl NormalLaw for Hertz {
    type History = ();

    #[inline(always)]
    fn force(&self, _h: &mut (), k: &Kinematics) -> NormalOutput {
        let a = sqrt(k.r_eff * k.delta_n);
        let f_elastic = (4.0 / 3.0) * self.y_eff * a * k.delta_n;
        // γ_n = 2√(5/6)|β| √(S_n m*) with S_n = 2 Y* a.
        let sqrt_radius_mass = sqrt(a * k.m_eff);
        let gamma_n = self.gamma_factor * sqrt_radius_mass;
        let mut f_damping = -gamma_n * k.v_n;
        if self.clamp == NormalClamp::NonAttractive && f_elastic + f_damping < 0.0 {
            f_damping = -f_elastic;
        }
        NormalOutput {
            f_elastic,
            f_damping,
            contact_radius: a,
            sqrt_radius_mass,
            load: f_elastic,
            stored: 0.4 * f_elastic * k.delta_n,
        }
    }

    /// [`NormalLaw::force`] on W lanes, the same operations in the same order.
    #[inline(always)]
    fn force_lanes<const W: usize>(&self, _h: &mut [(); W], k: &KinematicsX<W>) -> NormalOutputX<W> {
        let a = (k.r_eff * k.delta_n).sqrt();
        let f_elastic = F::splat((4.0 / 3.0) * self.y_eff) * a * k.delta_n;
        let sqrt_radius_mass = (a * k.m_eff).sqrt();
        let gamma_n = F::splat(self.gamma_factor) * sqrt_radius_mass;
        let mut f_damping = neg(gamma_n) * k.v_n;
        if self.clamp == NormalClamp::NonAttractive {
            f_damping = select((f_elastic + f_damping).cmp_lt(F::ZERO), neg(f_elastic), f_damping);
        }
        NormalOutputX {
            f_elastic,
            f_damping,
            contact_radius: a,
            sqrt_radius_mass,
            load: f_elastic,
            stored: F::splat(0.4) * f_elastic * k.delta_n,
        }
    }
}
