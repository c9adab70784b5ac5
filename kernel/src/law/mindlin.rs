//! Mindlin tangential spring with history, tangential damping and the Coulomb limit
//! (Eqs. 3, 6, 7, 9).

use super::{Kinematics, NormalOutput, Separation, TangentialLaw, TangentialOutput};
use crate::material::{damping_ratio, InteractionProps};
use crate::math::{sqrt, Vec3};

/// Per-contact history of [`MindlinHistory`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TangentialHistory {
    /// Tangential displacement δ_t [m], in the tangent plane of the last step.
    pub delta_t: Vec3,
    /// K_t of the last step [N/m] (0 before the first step of a contact).
    pub k_t: f64,
}

/// Mindlin tangential force, Eq. (3) tangential part with Eqs. (6), (7), (9):
///
/// F_t = −K_t δ_t − γ_t V_t, K_t = 8 G* √(R* δ_n), γ_t = −2 √(5/6) β √(S_t m*), S_t = K_t,
/// limited by Coulomb: |F_t| ≤ μ_s F_load.
///
/// Units: G* in Pa, δ in m, V in m/s, F in N, energies in J.
///
/// The choices the paper leaves open, made here once:
///
/// - **History.** δ_t is the relative tangential displacement at the contact point, integrated
///   from first touch (δ_t += V_t dt, the total-displacement form written in Eq. 3), and every step
///   first rotated into the current tangent plane: projected, then rescaled to its old length, so
///   re-projection neither creates nor destroys spring energy.
/// - **Which normal force limits friction.** F_load is the elastic normal force K_n δ_n, not
///   K_n δ_n − γ_n V_n. It is never negative, and because γ_n V_n ∝ δ^¼ dδ/dt = d(⅘ δ^{5/4})/dt its
///   impulse over a collision is zero: the friction impulse of a sliding impact is then exactly
///   μ m* (1+e) V_n, so rigid-body sliding theory e_t = 1 − μ(1+e)/tan θ holds. With the total
///   force the attractive tail of an undamped-clamp contact would keep friction going (|F_n|) or
///   reverse it (F_n), and oblique rebounds would miss the theory by several per cent at e = 0.3.
/// - **What the Coulomb cap applies to.** Spring + damping: |F_t| ≤ μ F_load always holds. When
///   the spring alone exceeds μ F_load the contact slides: the spring is shortened to carry exactly
///   μ F_load and the damping is off (Cundall–Strack, as LIGGGHTS); the energy this removes is the
///   Coulomb sliding work. When only spring + damping exceed it, the damping is scaled down until
///   |F_t| = μ F_load; what it still dissipates is tangential damping.
/// - **K_t changing with δ_n.** With the total-displacement form the stored energy ½ K_t |δ_t|²
///   changes when K_t changes at fixed δ_t, without any work being done: ½ ΔK_t δ_t(k)·δ_t(k+1)
///   per step, and −½ K_t |δ_t|² when the contact ends. This is not hidden: every output carries it
///   as `spring_term` and the ledger books it as its own channel.
///
/// Slip energy per step is booked as the work of the mean spring force over the slip
/// displacement, −½ (F_t(k) + F_t(k+1))·(δ_pre − δ_post) ≥ 0, which keeps the ledger exact
/// (see [`crate::ledger`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MindlinHistory {
    /// 8 G* [Pa].
    pub k_t_factor: f64,
    /// 2 √(5/6) |β| [-].
    pub damping_factor: f64,
    /// 2 √(5/6) |β| √(8 G*): γ_t = this × √(a m*) [√Pa].
    pub gamma_factor: f64,
    /// μ_s [-].
    pub mu_s: f64,
}

impl MindlinHistory {
    pub fn from_props(p: &InteractionProps) -> Self {
        let beta = damping_ratio(p.coefficients.restitution);
        let damping_factor = 2.0 * sqrt(5.0 / 6.0) * (-beta);
        MindlinHistory {
            k_t_factor: 8.0 * p.g_eff,
            damping_factor,
            gamma_factor: damping_factor * sqrt(8.0 * p.g_eff),
            mu_s: p.coefficients.sliding_friction,
        }
    }
}

impl TangentialLaw for MindlinHistory {
    type History = TangentialHistory;

    #[inline(always)]
    fn force(&self, h: &mut TangentialHistory, k: &Kinematics, n: &NormalOutput, load: f64) -> TangentialOutput {
        let nrm = k.normal;
        // Rotate the old displacement into the current tangent plane, keeping its length.
        let mut d_old = h.delta_t;
        let len2 = d_old.norm2();
        if len2 > 0.0 {
            let dn = d_old.dot(nrm);
            let proj = d_old - nrm * dn;
            // Rescale by √(|δ|² / |δ_proj|²) = (1 − x)^{-1/2}, x = (δ·n)²/|δ|². The normal turns
            // by ~1e-4 rad per step, so x ~ 1e-8: the series 1 + x/2 + 3x²/8 is then exact to
            // round-off and saves a division and a square root on every contact.
            let x = dn * dn / len2;
            d_old = if x < 1e-4 {
                proj * (1.0 + x * (0.5 + 0.375 * x))
            } else if x < 1.0 {
                proj * sqrt(1.0 / (1.0 - x))
            } else {
                Vec3::ZERO
            };
        }
        let k_old = h.k_t;
        let k_t = self.k_t_factor * n.contact_radius;
        let f_old = d_old * (-k_old);
        let d_pre = d_old + k.v_t * k.dt;
        let spring_term = 0.5 * (k_t - k_old) * d_old.dot(d_pre);

        // γ_t = 2√(5/6)|β| √(S_t m*), S_t = K_t = 8 G* a.
        let gamma_t = self.gamma_factor * n.sqrt_radius_mass;
        let f_spring = d_pre * (-k_t);
        let f_damp = k.v_t * (-gamma_t);
        let limit = self.mu_s * load;
        let f_s2 = f_spring.norm2();
        let trial = f_spring + f_damp;

        let (d_post, force, damping, sliding) = if f_s2 > limit * limit {
            // Gross sliding: the spring carries μ F_load, no damping.
            let scale = if f_s2 > 0.0 { limit / sqrt(f_s2) } else { 0.0 };
            let d_post = d_pre * scale;
            (d_post, d_post * (-k_t), Vec3::ZERO, true)
        } else if trial.norm2() > limit * limit {
            // Spring below the limit, spring + damping above: scale the damping down to the limit.
            // Solve |f_s + λ f_d| = limit for λ in [0, 1).
            let a = f_damp.norm2();
            let b = f_spring.dot(f_damp);
            let c = f_s2 - limit * limit; // ≤ 0
            let disc = b * b - a * c;
            let lambda = if a > 0.0 { (-b + sqrt(if disc > 0.0 { disc } else { 0.0 })) / a } else { 0.0 };
            let damping = f_damp * lambda;
            (d_pre, f_spring + damping, damping, true)
        } else {
            (d_pre, trial, f_damp, false)
        };
        let f_new_spring = d_post * (-k_t);
        let slip = -0.5 * (f_old + f_new_spring).dot(d_pre - d_post);
        h.delta_t = d_post;
        h.k_t = k_t;
        TangentialOutput {
            force,
            damping,
            slip,
            spring_term,
            stored: 0.5 * k_t * d_post.norm2(),
            sliding,
        }
    }

    #[inline]
    fn separate(&self, h: &TangentialHistory) -> Separation {
        Separation { spring_term: -0.5 * h.k_t * h.delta_t.norm2() }
    }
}
