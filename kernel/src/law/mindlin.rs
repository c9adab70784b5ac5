//! Mindlin tangential spring with history, tangential damping and the Coulomb limit
//! (Eqs. 3, 6, 7, 9).

use super::{Kinematics, NormalOutput, Separation, TangentialLaw, TangentialOutput};
use crate::material::{damping_ratio, InteractionProps};
use super::lanes::{arr, fw, neg, select, KinematicsX, NormalOutputX, TangentialOutputX, F, V};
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
///
/// The two Coulomb choices above are options ([`FrictionLoad`], [`CoulombCap`]; the scenario's
/// `[model] friction_load`, `coulomb_cap`); their defaults are the paper's reading above, and
/// LIGGGHTS 3.8's `tangential history` (`tangential_model_history.h`) is
/// `FrictionLoad::Total` + `CoulombCap::Spring`.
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
    /// The force μ_s multiplies.
    pub friction_load: FrictionLoad,
    /// What the Coulomb limit caps below gross sliding.
    pub coulomb_cap: CoulombCap,
}

/// The normal force in the Coulomb limit |F_t| ≤ μ_s F.
///
/// The paper (Eq. 3 with the Coulomb condition of Section 2.1) writes μ_s |F_n| without saying
/// whether F_n is the elastic or the total normal force.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FrictionLoad {
    /// F = F_load, the load the normal and cohesion slots give: K_n δ_n for [`super::Hertz`]
    /// (never negative; its impulse over a collision is the total normal impulse, so sliding
    /// impacts follow e_t = 1 − μ_s(1+e)/tan θ). The default.
    #[default]
    Elastic,
    /// F = |F_load + F_n,d| = |K_n δ_n − γ_n V_n| for Hertz: the total normal force with its
    /// damping, as LIGGGHTS (`Ft_friction = xmu * fabs(sidata.Fn)`). Larger than the elastic
    /// load while the balls approach, smaller while they separate, and again non-zero in the
    /// attractive tail of an unclamped contact, so the friction impulse of a sliding impact is
    /// μ_s ∫|F_n| dt ≥ μ_s m* (1+e) V_n. The rolling slot keeps the elastic load (LIGGGHTS'
    /// `rolling_friction cdt` uses k_n δ_n too).
    Total,
}

/// What the Coulomb limit caps while the spring alone is below it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CoulombCap {
    /// |spring + damping| ≤ μ_s F always: when only the sum exceeds the limit the damping is
    /// scaled down to it. The default.
    #[default]
    SpringAndDamping,
    /// Only the spring is tested: below the limit F_t = −K_t δ_t − γ_t V_t in full, which may
    /// exceed μ_s F; above it the spring carries μ_s F and the damping is off. LIGGGHTS'
    /// `tangential history` (the damping is added in the `else` branch of the spring test).
    Spring,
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
            friction_load: FrictionLoad::Elastic,
            coulomb_cap: CoulombCap::SpringAndDamping,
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
        let limit = match self.friction_load {
            FrictionLoad::Elastic => self.mu_s * load,
            FrictionLoad::Total => self.mu_s * (load + n.f_damping).abs(),
        };
        let f_s2 = f_spring.norm2();
        let trial = f_spring + f_damp;
        let trial2 = trial.norm2();
        let trial_scale = if trial2 > limit * limit { limit / sqrt(trial2) } else { 1.0 };

        let (d_post, force, damping, sliding) = if f_s2 > limit * limit {
            // Gross sliding: the spring carries μ F_load, no damping.
            let scale = if f_s2 > 0.0 { limit / sqrt(f_s2) } else { 0.0 };
            let d_post = d_pre * scale;
            (d_post, d_post * (-k_t), Vec3::ZERO, true)
        } else if self.coulomb_cap == CoulombCap::SpringAndDamping && trial2 > limit * limit {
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
            damping_trial: f_damp,
            trial_scale,
            slip,
            spring_term,
            stored: 0.5 * k_t * d_post.norm2(),
            sliding,
        }
    }

    /// [`TangentialLaw::force`] on W lanes: the same operations in the same order, each
    /// branch a select (the rare branches' square roots only when a lane takes them).
    #[inline(always)]
    fn force_lanes<const W: usize>(&self, h: &mut [TangentialHistory; W], k: &KinematicsX<W>, n: &NormalOutputX<W>, load: F<W>) -> TangentialOutputX<W> {
        let nrm = k.normal;
        let d_hist = V::from_lanes(arr(|l| h[l].delta_t));
        let len2 = d_hist.norm2();
        let dn = d_hist.dot(nrm);
        let proj = d_hist.sub(nrm.scale(dn));
        let x = dn * dn / len2;
        let one = F::ONE;
        let series = x.cmp_lt(F::splat(1e-4));
        let below_one = x.cmp_lt(one);
        let rare = below_one & !series;
        let far = if rare.any() { proj.scale((one / (one - x)).sqrt()) } else { V::ZERO };
        let rotated = V::select(series, proj.scale(one + x * (F::splat(0.5) + F::splat(0.375) * x)), V::select(below_one, far, V::ZERO));
        let d_old = V::select(len2.cmp_gt(F::ZERO), rotated, d_hist);
        let k_old = fw(|l| h[l].k_t);
        let k_t = F::splat(self.k_t_factor) * n.contact_radius;
        let f_old = d_old.scale(neg(k_old));
        let d_pre = d_old.add(k.v_t.scale(F::splat(k.dt)));
        let spring_term = F::splat(0.5) * (k_t - k_old) * d_old.dot(d_pre);

        let gamma_t = F::splat(self.gamma_factor) * n.sqrt_radius_mass;
        let f_spring = d_pre.scale(neg(k_t));
        let f_damp = k.v_t.scale(neg(gamma_t));
        let limit = match self.friction_load {
            FrictionLoad::Elastic => F::splat(self.mu_s) * load,
            FrictionLoad::Total => F::splat(self.mu_s) * (load + n.f_damping).abs(),
        };
        let limit2 = limit * limit;
        let f_s2 = f_spring.norm2();
        let trial = f_spring.add(f_damp);
        let trial2 = trial.norm2();
        let over = trial2.cmp_gt(limit2);
        let trial_scale = if over.any() { select(over, limit / trial2.sqrt(), one) } else { one };

        let gross = f_s2.cmp_gt(limit2);
        let capped = match self.coulomb_cap {
            CoulombCap::SpringAndDamping => !gross & over,
            CoulombCap::Spring => F::ZERO,
        };
        // Gross sliding: the spring carries μ F_load, no damping.
        let d_gross = if gross.any() {
            let scale = select(f_s2.cmp_gt(F::ZERO), limit / f_s2.sqrt(), F::ZERO);
            d_pre.scale(scale)
        } else {
            d_pre
        };
        // Spring below the limit, spring + damping above: the damping scaled to the limit.
        let damping_capped = if capped.any() {
            let a = f_damp.norm2();
            let b = f_spring.dot(f_damp);
            let c = f_s2 - limit2;
            let disc = b * b - a * c;
            let root = select(disc.cmp_gt(F::ZERO), disc, F::ZERO).sqrt();
            let lambda = select(a.cmp_gt(F::ZERO), (neg(b) + root) / a, F::ZERO);
            f_damp.scale(lambda)
        } else {
            f_damp
        };
        let d_post = V::select(gross, d_gross, d_pre);
        let f_new_spring = d_post.scale(neg(k_t));
        let force = V::select(gross, f_new_spring, V::select(capped, f_spring.add(damping_capped), trial));
        let damping = V::select(gross, V::ZERO, V::select(capped, damping_capped, f_damp));
        let slip = F::splat(-0.5) * f_old.add(f_new_spring).dot(d_pre.sub(d_post));
        let kt = k_t.to_array();
        for (l, d) in d_post.lanes().into_iter().enumerate() {
            h[l] = TangentialHistory { delta_t: d, k_t: kt[l] };
        }
        TangentialOutputX {
            force,
            damping,
            damping_trial: f_damp,
            trial_scale,
            slip,
            spring_term,
            stored: F::splat(0.5) * k_t * d_post.norm2(),
            sliding: gross | capped,
        }
    }

    #[inline]
    fn separate(&self, h: &TangentialHistory) -> Separation {
        Separation { spring_term: -0.5 * h.k_t * h.delta_t.norm2() }
    }
}
