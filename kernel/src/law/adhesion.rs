//! Adhesion at contact with JKR hysteresis (the `adhesion` cause of `millstone diagnose`).

use super::dynamic::SlotHistory;
use super::{Hertz, Kinematics, NormalLaw, NormalOutput};
use crate::material::InteractionProps;
use crate::math::{pow, sqrt, PI};

/// JKR pull-off force F_c = 3/2 π w R* [N] (Johnson, Kendall & Roberts 1971), w [J/m²], R* [m].
pub fn jkr_pull_off_force(work_of_adhesion_j_m2: f64, r_eff: f64) -> f64 {
    1.5 * PI * work_of_adhesion_j_m2 * r_eff
}

/// Energy a quasi-static JKR contact loses in one approach–separation cycle [J]: the work
/// against the adhesive neck between δ = 0 (where the contact forms, a = a_j) and the
/// displacement-controlled pull-off δ_f < 0 (a = a_f), −∫_{δ_f}^{0} P dδ along
///
/// P(a) = 4 Y* a³/(3R*) − 2 Y* s a^{3/2}, δ(a) = a²/R* − s a^{1/2}, s = √(2π w / Y*),
///
/// with a_j³ = 2π w R*²/Y* and a_f³ = a_j³/16. In closed form ΔE = F(a_f) − F(a_j),
/// F(a) = 8Y*/(15R*²) a⁵ − 4Y* s/(3R*) a^{7/2} + Y* s²/2 a² (= 0.9355 F_c |δ_f|;
/// ΔE ∝ w^{5/3} R*^{4/3} Y*^{−2/3}). Test `ext_adhesion::jkr_energy_matches_quadrature`.
pub fn jkr_hysteresis_energy(work_of_adhesion_j_m2: f64, r_eff: f64, y_eff: f64) -> f64 {
    let w = work_of_adhesion_j_m2;
    if !(w > 0.0) {
        return 0.0;
    }
    let r = r_eff;
    let s = sqrt(2.0 * PI * w / y_eff);
    let aj = pow(2.0 * PI * w * r * r / y_eff, 1.0 / 3.0);
    let af = aj * pow(1.0 / 16.0, 1.0 / 3.0);
    let f = |a: f64| {
        let a2 = a * a;
        let a5 = a2 * a2 * a;
        (8.0 * y_eff / (15.0 * r * r)) * a5 - (4.0 * y_eff * s / (3.0 * r)) * a2 * a * sqrt(a) + 0.5 * y_eff * s * s * a2
    };
    f(af) - f(aj)
}

/// Hertz spring and dashpot (the paper's Eq. 3 normal part) with an adhesive attraction of
/// JKR strength that acts while the contact opens:
///
/// F_n = F_Hertz − F_a, F_a = ΔE_JKR / δ_max while V_n > 0 (separating), else 0,
/// limited to F_a ≤ m* V_n / dt (it can stop a separation within a step, not reverse it),
///
/// with ΔE_JKR = [`jkr_hysteresis_energy`](w, R*, Y*) and δ_max the largest overlap of this
/// contact. Over the opening path δ_max → 0 the attraction does exactly the work ΔE_JKR, so
/// every impact loses the JKR hysteresis energy on top of the dashpot's share: for an
/// otherwise elastic contact e² = 1 − 2ΔE_JKR/(m* v²) (Thornton & Ning 1998, Powder Technol.
/// 99, 154; Johnson & Pollock 1994), and below the sticking speed v_s = √(2ΔE_JKR/m*) the
/// ball stays. Slow impacts lose a larger fraction of their energy than fast ones.
///
/// NOTE (in-contact, JKR-like): the real neck forms and breaks at δ_n ≤ 0, which the kernel
/// does not see (laws act for δ_n > 0 only). The model keeps the Hertz force for δ_n > 0 and
/// spreads the JKR loss over the opening half of the contact, where it can be resolved by the
/// time step: the hysteresis energy is JKR's, the force history within the contact is not.
/// Strong effective adhesion (w of tens to hundreds of J/m² with the lowered Young's modulus)
/// describes a pasty powder layer, not clean steel (w ≈ 0.1–1 J/m²).
///
/// Friction load: the elastic force plus the attraction while it acts (it presses the
/// surfaces together). Stored energy: ⅖ K_n δ_n² [J].
/// Channel: the attraction is non-conservative (it acts on opening only), so it is returned as
/// part of `f_damping` and booked as normal damping, −F_n,d V̄_n dt ≥ 0; the ledger's cohesion
/// channel has no path from the laws yet.
///
/// History ([`SlotHistory`]): `a` = δ_max [m], `b` = ΔE_JKR of this contact [J].
/// Units: w in J/m², Y* in Pa, R* in m, F in N, E in J.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdhesiveHertz {
    pub hertz: Hertz,
    /// Work of adhesion w [J/m²], ≥ 0.
    pub work_of_adhesion_j_m2: f64,
}

impl AdhesiveHertz {
    /// The paper's Hertz law for these properties with work of adhesion `w` [J/m²].
    pub fn from_props(p: &InteractionProps, work_of_adhesion_j_m2: f64) -> Self {
        AdhesiveHertz { hertz: Hertz::from_props(p), work_of_adhesion_j_m2 }
    }

    /// ΔE_JKR for a contact of effective radius R* [J].
    pub fn hysteresis_energy(&self, r_eff: f64) -> f64 {
        jkr_hysteresis_energy(self.work_of_adhesion_j_m2, r_eff, self.hertz.y_eff)
    }

    /// Sticking speed √(2 ΔE_JKR / m*) of an otherwise elastic contact [m/s].
    pub fn sticking_speed(&self, m_eff: f64, r_eff: f64) -> f64 {
        sqrt(2.0 * self.hysteresis_energy(r_eff) / m_eff)
    }
}

impl NormalLaw for AdhesiveHertz {
    type History = SlotHistory;

    #[inline(always)]
    fn force(&self, h: &mut SlotHistory, k: &Kinematics) -> NormalOutput {
        let mut out = self.hertz.force(&mut (), k);
        if self.work_of_adhesion_j_m2 <= 0.0 {
            return out;
        }
        if h.b <= 0.0 {
            h.b = self.hysteresis_energy(k.r_eff);
        }
        if k.delta_n > h.a {
            h.a = k.delta_n;
        }
        if k.v_n > 0.0 && h.a > 0.0 {
            let cap = k.m_eff * k.v_n * k.inv_dt;
            let f = h.b / h.a;
            let f_a = if f < cap { f } else { cap };
            out.f_damping -= f_a;
            out.load += f_a;
        }
        out
    }
}
