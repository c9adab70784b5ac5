//! Rolling resistance that grows with the rolling speed (the `rolling_viscous` cause of
//! `millstone diagnose`).

use super::{Kinematics, RollingLaw, RollingOutput};
use crate::material::InteractionProps;
use crate::math::sqrt;

/// Constant-directional plus viscous rolling torque:
///
/// τ_r,i = −F_load R_ij (μ_r + η_r v_r) ω̂_rel, v_r = R* |ω_rel|, ω̂_rel = ω_rel/|ω_rel|
/// (R_ij as [`super::rolling::RollingLever`] says; with [`super::RollingTwist::None`] ω̂_rel is
/// replaced by its rolling part ω̂_rel − (ω̂_rel·n) n, as for [`super::ConstantTorque`]),
///
/// ball j receiving +F_load R_ji (μ_r + η_r v_r) ω̂_rel. With η_r = 0 it is Eq. (16)
/// ([`super::ConstantTorque`]); the viscous part is the rolling friction of a viscoelastic
/// sphere, whose coefficient is proportional to the rolling velocity (Brilliantov & Pöschel
/// 1998, Europhys. Lett. 42, 511; the "viscous" rolling models of Ai, Chen, Rotter & Ooi 2011,
/// Powder Technol. 206, 269). A ball rolling without slip on a plate then obeys
///
/// (I + m R²) ω̇ = −m g R (μ_r + η_r R ω) → ω(t) = (ω₀ + μ_r/(η_r R)) e^{−t/τ} − μ_r/(η_r R),
/// τ = 7 / (5 g η_r) (solid sphere, I = 2/5 m R²),
///
/// an exponential decay instead of Eq. (16)'s linear one (test `ext_rolling_viscous`).
///
/// Units: F in N, R in m, μ_r dimensionless, η_r in s/m, v_r in m/s, τ in N m.
/// Channel: rolling friction, booked by the ledger as −(τ_i·ω̄_i + τ_j·ω̄_j) dt ≥ 0.
///
/// NOTE: as for [`super::ConstantTorque`], each torque's magnitude is capped at I* |ω_rel| / dt,
/// the torque that stops the relative rotation within the step, so neither part can reverse
/// ω_rel in a discrete step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViscousRolling {
    /// μ_r [-], the constant part (Eq. 16).
    pub mu_r: f64,
    /// η_r [s/m], the viscous part: the rolling friction coefficient grows by η_r per m/s of
    /// rolling speed.
    pub eta_r_s_m: f64,
    /// The lever R_ij (as [`super::ConstantTorque`]'s).
    pub lever: super::rolling::RollingLever,
    /// Twisting resisted or not (as [`super::ConstantTorque`]'s).
    pub twist: super::rolling::RollingTwist,
}

impl ViscousRolling {
    /// μ_r from the coefficients' rolling friction, η_r [s/m] given.
    pub fn from_props(p: &InteractionProps, eta_r_s_m: f64) -> Self {
        ViscousRolling { mu_r: p.coefficients.rolling_friction, eta_r_s_m, lever: super::rolling::RollingLever::Radius, twist: super::rolling::RollingTwist::Resist }
    }
}

impl RollingLaw for ViscousRolling {
    type History = ();

    #[inline(always)]
    fn torque(&self, _h: &mut (), k: &Kinematics, load: f64) -> RollingOutput {
        let w2 = k.omega_rel.norm2();
        if w2 == 0.0 || (self.mu_r == 0.0 && self.eta_r_s_m == 0.0) {
            return RollingOutput::default();
        }
        let w = sqrt(w2);
        let inv_w = 1.0 / w;
        let cap = k.inertia_eff * w * k.inv_dt;
        let mag = (self.mu_r + self.eta_r_s_m * k.r_eff * w) * load;
        let (lever_i, lever_j) = self.lever.levers(k);
        let scale_i = (mag * lever_i).min(cap) * inv_w;
        let scale_j = (mag * lever_j).min(cap) * inv_w;
        let axis = self.twist.axis(k);
        RollingOutput { torque_i: axis * (-scale_i), torque_j: axis * scale_j }
    }
}
