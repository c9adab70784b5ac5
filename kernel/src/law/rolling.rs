//! Rolling resistance: the constant-directional torque of Eq. (16).

use super::{Kinematics, RollingLaw, RollingOutput};
use crate::material::InteractionProps;
use super::lanes::{neg, select, KinematicsX4, RollingOutputX4, F4};
use crate::math::sqrt;
use wide::CmpEq;

/// Constant-directional rolling torque, Eq. (16):
///
/// τ_r,i = −μ_r F_load R_ij ω_rel / |ω_rel|, ω_rel = ω_i − ω_j,
///
/// with R_ij the distance from the centre of ball i to the contact point (its radius), as the
/// paper writes it ([`RollingLever::Radius`], the default). Ball j receives
/// +μ_r F_load R_ji ω̂_rel. LIGGGHTS' `rolling_friction cdt` (`rolling_model_cdt.h`) uses R*
/// (Eq. 13) instead, for both balls ([`RollingLever::ReducedRadius`], the scenario's
/// `[model] rolling_lever = "reduced_radius"`): for two equal balls R* = R/2, so the paper's
/// ball–ball rolling torque is twice LIGGGHTS' for the same μ_r; ball–wall is the same
/// (R* = R_i against a flat wall).
///
/// Units: F in N, R in m, τ in N m. Channel: rolling friction, booked by the ledger as
/// −(τ_i·ω̄_i + τ_j·ω̄_j) dt.
///
/// NOTE: a constant torque cannot bring ω_rel to rest in a discrete step; it would flip ω_rel
/// every step. The magnitude is capped at I* |ω_rel| / dt (I* the effective inertia), the torque
/// that stops the relative rotation within the step; this only acts in the last step of a
/// deceleration and on balls at rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantTorque {
    /// μ_r [-].
    pub mu_r: f64,
    /// The lever R_ij.
    pub lever: RollingLever,
}

/// The lever arm R_ij of a rolling torque μ_r F R_ij.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RollingLever {
    /// R_ij = R_i, the distance from the centre of ball i to the contact point (Eqs. 15–16 of
    /// the paper). The default.
    #[default]
    Radius,
    /// R_ij = R_ji = R* = R_i R_j / (R_i + R_j) (R_i for a wall), as LIGGGHTS' `cdt`.
    ReducedRadius,
}

impl RollingLever {
    /// The levers (R_ij, R_ji) of a contact.
    #[inline(always)]
    pub fn levers(self, k: &Kinematics) -> (f64, f64) {
        match self {
            RollingLever::Radius => (k.lever_i, k.lever_j),
            RollingLever::ReducedRadius => (k.r_eff, k.r_eff),
        }
    }
}

impl ConstantTorque {
    pub fn from_props(p: &InteractionProps) -> Self {
        ConstantTorque { mu_r: p.coefficients.rolling_friction, lever: RollingLever::Radius }
    }
}

impl RollingLaw for ConstantTorque {
    type History = ();

    #[inline(always)]
    fn torque(&self, _h: &mut (), k: &Kinematics, load: f64) -> RollingOutput {
        let w2 = k.omega_rel.norm2();
        if w2 == 0.0 || self.mu_r == 0.0 {
            return RollingOutput::default();
        }
        let w = sqrt(w2);
        let inv_w = 1.0 / w;
        let cap = k.inertia_eff * w * k.inv_dt;
        let mag = self.mu_r * load;
        let (lever_i, lever_j) = self.lever.levers(k);
        let scale_i = (mag * lever_i).min(cap) * inv_w;
        let scale_j = (mag * lever_j).min(cap) * inv_w;
        RollingOutput { torque_i: k.omega_rel * (-scale_i), torque_j: k.omega_rel * scale_j }
    }

    /// [`RollingLaw::torque`] on four lanes, the same operations in the same order.
    #[inline(always)]
    fn torque_x4(&self, _h: &mut [(); 4], k: &KinematicsX4, load: F4) -> RollingOutputX4 {
        if self.mu_r == 0.0 {
            return RollingOutputX4::default();
        }
        let w2 = k.omega_rel.norm2();
        let w = w2.sqrt();
        let inv_w = F4::ONE / w;
        let cap = k.inertia_eff * w * F4::splat(k.inv_dt);
        let mag = F4::splat(self.mu_r) * load;
        let at_rest = w2.cmp_eq(F4::ZERO);
        let (lever_i, lever_j) = match self.lever {
            RollingLever::Radius => (k.lever_i, k.lever_j),
            RollingLever::ReducedRadius => (k.r_eff, k.r_eff),
        };
        let scale_i = select(at_rest, F4::ZERO, (mag * lever_i).min(cap) * inv_w);
        let scale_j = select(at_rest, F4::ZERO, (mag * lever_j).min(cap) * inv_w);
        let torque_i = k.omega_rel.scale(neg(scale_i));
        let torque_j = k.omega_rel.scale(scale_j);
        let zero = super::lanes::V4::ZERO;
        RollingOutputX4 {
            torque_i: super::lanes::V4::select(at_rest, zero, torque_i),
            torque_j: super::lanes::V4::select(at_rest, zero, torque_j),
        }
    }
}
