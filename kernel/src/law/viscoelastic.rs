//! Viscoelastic Hertz contact: the normal restitution falls with the impact speed
//! (the `restitution_velocity` cause of `millstone diagnose`).

use super::{Kinematics, NormalClamp, NormalLaw, NormalOutput};
use crate::material::InteractionProps;
use crate::math::{pow, sqrt};

/// Leading-order coefficient of the restitution of [`ViscoelasticHertz`]:
/// 1 − e = C (k_n/m*)^{2/5} A v^{1/5} + O(A²), with C = 3 (5/4)^{3/5} (2/5) B(3/5, 3/2)
/// = 1.730 17 … = (3/2) · 1.153 45 (the C₁ of Schwager & Pöschel 1998 with their β = (3/2) A).
///
/// Derivation: the energy the dissipative force A S_n δ̇ removes along the undamped Hertz path,
/// W = 3 A k_n δ_max^{3/2} v ∫₀¹ x^{1/2} (1 − x^{5/2})^{1/2} dx, and 1 − e ≈ W / (m* v²).
pub const FIRST_ORDER_COEFFICIENT: f64 = 1.730_173_287_142_933;

/// Hertz spring with the viscoelastic dissipative force of Kuwabara & Kono (1987) and
/// Brilliantov, Spahn, Hertzsch & Pöschel (1996):
///
/// F_n = k_n δ_n^{3/2} − A · (3/2) k_n δ_n^{1/2} · V_n = K_n δ_n − A S_n V_n,
/// k_n = 4/3 Y* √R*, S_n = dF_el/dδ_n = 2 Y* √(R* δ_n),
///
/// i.e. the elastic force evaluated at the retarded overlap δ_n + A δ̇_n (A is a retardation
/// time of the material, a Kelvin–Voigt solid at leading order). The restitution is no longer a
/// constant: it falls with the impact speed v as
///
/// 1 − e(v) = C (k_n/m*)^{2/5} A v^{1/5} − C₂ ((k_n/m*)^{2/5} A v^{1/5})² + …
///
/// ([`FIRST_ORDER_COEFFICIENT`]; Schwager & Pöschel 1998, Ramírez, Pöschel, Brilliantov &
/// Schwager 1999), so slow impacts are nearly elastic and fast ones lose more.
///
/// **Why this law for `restitution_velocity`** (rather than an elastic–plastic one, e.g.
/// Thornton 1997 with e ∝ v^{−1/4} above a yield velocity): the kernel runs with the lowered
/// Young's modulus of the paper (Section 2.4), so contact pressures are far below any yield
/// stress of the measured steel and a plastic law would need a yield stress that has no
/// measured counterpart; the viscoelastic law keeps the Hertz spring (the same stiffness and
/// contact time as the baseline), adds one parameter with a physical meaning, has a known
/// closed-form asymptote to check against, and describes the damping of a soft powder layer.
///
/// Units: Y* in Pa, R* in m, δ_n in m, V_n in m/s, A in s, F in N.
/// Stored energy: U = 2/5 K_n δ_n² [J]. Friction load: the elastic force K_n δ_n.
/// Channel: normal damping, booked by the ledger as −F_n,d V̄_n dt (≥ 0: F_n,d opposes V_n).
/// [`NormalClamp::None`] (default) keeps the attractive tail of the dissipative force at the
/// end of the rebound, as the paper's Hertz law does; `NonAttractive` clamps the total at zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViscoelasticHertz {
    /// Y* [Pa].
    pub y_eff: f64,
    /// Dissipative constant (retardation time) A [s], ≥ 0.
    pub dissipative_constant_s: f64,
    pub clamp: NormalClamp,
}

impl ViscoelasticHertz {
    /// The law for effective modulus `y_eff` [Pa] and dissipative constant `a` [s].
    pub const fn new(y_eff: f64, dissipative_constant_s: f64) -> Self {
        ViscoelasticHertz { y_eff, dissipative_constant_s, clamp: NormalClamp::None }
    }

    /// The law for one kind of interaction (its Y*; the coefficients' restitution is not used:
    /// this law's restitution follows from A and the impact speed).
    pub fn from_props(p: &InteractionProps, dissipative_constant_s: f64) -> Self {
        Self::new(p.y_eff, dissipative_constant_s)
    }

    /// Leading-order restitution 1 − C (k_n/m*)^{2/5} A v^{1/5} at normal impact speed v [m/s]
    /// (valid while the correction is small, say < 0.1).
    pub fn restitution_first_order(&self, m_eff: f64, r_eff: f64, v: f64) -> f64 {
        1.0 - FIRST_ORDER_COEFFICIENT * self.dissipation_parameter(m_eff, r_eff) * pow(v, 0.2)
    }

    /// (k_n/m*)^{2/5} A [(s/m)^{1/5}]: the combination the restitution depends on.
    pub fn dissipation_parameter(&self, m_eff: f64, r_eff: f64) -> f64 {
        let k_n = (4.0 / 3.0) * self.y_eff * sqrt(r_eff);
        pow(k_n / m_eff, 0.4) * self.dissipative_constant_s
    }
}

impl NormalLaw for ViscoelasticHertz {
    type History = ();

    #[inline(always)]
    fn force(&self, _h: &mut (), k: &Kinematics) -> NormalOutput {
        let a = sqrt(k.r_eff * k.delta_n);
        let f_elastic = (4.0 / 3.0) * self.y_eff * a * k.delta_n;
        let s_n = 2.0 * self.y_eff * a;
        let mut f_damping = -self.dissipative_constant_s * s_n * k.v_n;
        if self.clamp == NormalClamp::NonAttractive && f_elastic + f_damping < 0.0 {
            f_damping = -f_elastic;
        }
        NormalOutput {
            f_elastic,
            f_damping,
            contact_radius: a,
            sqrt_radius_mass: sqrt(a * k.m_eff),
            load: f_elastic,
            stored: 0.4 * f_elastic * k.delta_n,
        }
    }
}
