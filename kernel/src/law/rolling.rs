//! Rolling resistance: the constant-directional torque of Eq. (16).

use super::{Kinematics, RollingLaw, RollingOutput};
use crate::material::InteractionProps;
use super::lanes::{neg, select, KinematicsX, RollingOutputX, F, V};
use crate::math::{sqrt, Vec3};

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
/// The twisting part ([`RollingTwist`], the scenario's `[model] rolling_twist`): with
/// [`RollingTwist::Resist`] (the default, Eq. 16 as the paper writes it) the torque opposes the
/// whole ω_rel, so it also brakes a spin about the contact normal (twisting, "torsion"). With
/// [`RollingTwist::None`] the component along the normal n is removed, as LIGGGHTS' `cdt` does
/// by default (`rolling_model_cdt.h`, 3.8.0, "remove normal (torsion) part of torque" unless
/// its `torsionTorque` setting is on):
///
/// τ_r,i = −μ_r F_load R_ij (ω̂_rel − (ω̂_rel·n) n),
///
/// i.e. the same magnitude factor μ_r F R_ij / |ω_rel| applied to the rolling part
/// ω_rel − (ω_rel·n) n only (not renormalised: a contact rolling at an angle θ to the
/// normal gets |τ| = μ_r F R sin θ). A pure twist then feels no torque, a pure roll the same
/// torque as with `Resist`.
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
    /// Whether the torque resists twisting about the normal too.
    pub twist: RollingTwist,
}

/// Which part of ω_rel a rolling torque opposes (see [`ConstantTorque`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RollingTwist {
    /// The whole ω_rel, twisting about the normal included (Eq. 16 of the paper). The default.
    #[default]
    Resist,
    /// Only its rolling part ω_rel − (ω_rel·n) n: no twisting torque (LIGGGHTS' `cdt`).
    None,
}

impl RollingTwist {
    /// The direction the torque opposes, times |ω_rel|: ω_rel, or ω_rel − (ω_rel·n) n.
    #[inline(always)]
    pub fn axis(self, k: &Kinematics) -> Vec3 {
        match self {
            RollingTwist::Resist => k.omega_rel,
            RollingTwist::None => k.omega_rel - k.normal * k.omega_rel.dot(k.normal),
        }
    }

    /// [`RollingTwist::axis`] on W lanes, the same operations in the same order.
    #[inline(always)]
    pub fn axis_lanes<const W: usize>(self, k: &KinematicsX<W>) -> V<W> {
        match self {
            RollingTwist::Resist => k.omega_rel,
            RollingTwist::None => k.omega_rel.sub(k.normal.scale(k.omega_rel.dot(k.normal))),
        }
    }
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
        ConstantTorque { mu_r: p.coefficients.rolling_friction, lever: RollingLever::Radius, twist: RollingTwist::Resist }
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
        let axis = self.twist.axis(k);
        RollingOutput { torque_i: axis * (-scale_i), torque_j: axis * scale_j }
    }

    /// [`RollingLaw::torque`] on W lanes, the same operations in the same order.
    #[inline(always)]
    fn torque_lanes<const W: usize>(&self, _h: &mut [(); W], k: &KinematicsX<W>, load: F<W>) -> RollingOutputX<W> {
        if self.mu_r == 0.0 {
            return RollingOutputX::default();
        }
        let w2 = k.omega_rel.norm2();
        let w = w2.sqrt();
        let inv_w = F::ONE / w;
        let cap = k.inertia_eff * w * F::splat(k.inv_dt);
        let mag = F::splat(self.mu_r) * load;
        let at_rest = w2.cmp_eq(F::ZERO);
        let (lever_i, lever_j) = match self.lever {
            RollingLever::Radius => (k.lever_i, k.lever_j),
            RollingLever::ReducedRadius => (k.r_eff, k.r_eff),
        };
        let scale_i = select(at_rest, F::ZERO, (mag * lever_i).min(cap) * inv_w);
        let scale_j = select(at_rest, F::ZERO, (mag * lever_j).min(cap) * inv_w);
        let axis = self.twist.axis_lanes(k);
        let torque_i = axis.scale(neg(scale_i));
        let torque_j = axis.scale(scale_j);
        RollingOutputX {
            torque_i: V::select(at_rest, V::ZERO, torque_i),
            torque_j: V::select(at_rest, V::ZERO, torque_j),
        }
    }
}
