//! Contact laws as composable slots.
//!
//! A contact law is built from one sub-law per slot, called in a fixed order for every contact
//! at every step (the order of MercuryDPM and LIGGGHTS, for the same reason: the normal part
//! fixes the load and the contact radius that the others need):
//!
//! 1. [`NormalLaw`] — the repulsive elastic force and the normal damping ([`Hertz`]);
//! 2. [`CohesionLaw`] — an attraction at contact ([`NoCohesion`] by default);
//! 3. [`TangentialLaw`] — the history spring, tangential damping and the Coulomb limit
//!    ([`MindlinHistory`]);
//! 4. [`RollingLaw`] — a rolling-resistance torque ([`ConstantTorque`], Eq. 16).
//!
//! Each slot owns its parameters (the law value itself) and declares the per-contact history
//! it needs (zero-sized when it needs none). Outputs are passed down the chain explicitly, and
//! each output carries what the [ledger](crate::ledger) needs to book the energy of its channel.
//! [`Composite`] glues four slots into a [`ContactLaw`]; the production model is the alias
//! [`HertzMindlin`].
//!
//! Sign convention, once: the normal `n` points from the partner (ball j or the wall) to ball i;
//! a positive normal force pushes i away from j (repulsive); forces and torques are those on i,
//! ball j receives the opposite force.

pub mod adhesion;
pub mod cohesion;
pub mod dynamic;
pub mod hertz;
pub mod lanes;
pub mod liquid_bridge;
pub mod lubrication;
pub mod mindlin;
pub mod plastic;
pub mod rolling;
pub mod rolling_viscous;
pub mod viscoelastic;

pub use cohesion::NoCohesion;
pub use dynamic::DynLaw;
pub use hertz::{Hertz, NormalClamp};
pub use mindlin::{CoulombCap, FrictionLoad, MindlinHistory};
pub use rolling::{ConstantTorque, RollingLever, RollingTwist};
pub use adhesion::AdhesiveHertz;
pub use liquid_bridge::LiquidBridge;
pub use lubrication::LubricatedHertz;
pub use plastic::PlasticHertz;
pub use rolling_viscous::ViscousRolling;
pub use viscoelastic::ViscoelasticHertz;

use crate::material::InteractionProps;
use crate::math::Vec3;
use lanes::{arr, per_lane, CohesionOutputX, ContactOutputX, KinematicsX, NormalOutputX, RollingOutputX, TangentialOutputX, F};

/// What a law sees of one contact at one step.
#[derive(Clone, Copy, Debug, Default)]
pub struct Kinematics {
    /// Normal overlap δ_n > 0 [m].
    pub delta_n: f64,
    /// Unit normal from the partner to ball i.
    pub normal: Vec3,
    /// Relative normal velocity V_n = (v_i − v_j)·n at the contact point [m/s]; < 0 approaching.
    pub v_n: f64,
    /// Relative tangential velocity at the contact point [m/s], ⟂ n.
    pub v_t: Vec3,
    /// Relative angular velocity ω_i − ω_j [rad/s] (ω_j = 0 for the non-rotating jar).
    pub omega_rel: Vec3,
    /// Effective radius R* of Eq. (13) [m].
    pub r_eff: f64,
    /// Effective mass m* of Eq. (14) [kg].
    pub m_eff: f64,
    /// Distance from the centre of i to the contact point, R_ij of Eqs. (15)–(16) [m].
    pub lever_i: f64,
    /// Same for j (0 for a wall) [m].
    pub lever_j: f64,
    /// Effective moment of inertia 1/I* = 1/I_i + 1/I_j [kg m²] (I_i for a wall).
    pub inertia_eff: f64,
    /// Time step [s].
    pub dt: f64,
    /// 1 / dt [1/s].
    pub inv_dt: f64,
}

/// Output of the normal slot.
#[derive(Clone, Copy, Debug, Default)]
pub struct NormalOutput {
    /// Elastic force along n [N] (≥ 0 for Hertz).
    pub f_elastic: f64,
    /// Damping force along n [N] (the F_n,d of Eq. 17, signed).
    pub f_damping: f64,
    /// Contact radius a = sqrt(R* δ_n) [m], shared with the tangential slot.
    pub contact_radius: f64,
    /// √(a m*) [√(m kg)], shared so the tangential damping needs no square root of its own.
    pub sqrt_radius_mass: f64,
    /// The load that friction and rolling resistance scale with [N], ≥ 0.
    pub load: f64,
    /// Elastic energy stored in the normal spring [J].
    pub stored: f64,
}

/// Output of the cohesion slot.
#[derive(Clone, Copy, Debug, Default)]
pub struct CohesionOutput {
    /// Force along n [N]; negative is attractive.
    pub f: f64,
    /// Added to the friction load [N].
    pub extra_load: f64,
    /// Potential energy of the attraction [J] (negative when bound).
    pub stored: f64,
}

/// Output of the tangential slot.
#[derive(Clone, Copy, Debug, Default)]
pub struct TangentialOutput {
    /// Total tangential force on i [N], ⟂ n.
    pub force: Vec3,
    /// Its damping part F_t,d of Eq. (18) [N]; the rest is the spring.
    pub damping: Vec3,
    /// The damping term of Eq. (3) before the Coulomb limit, −γ_t V_t [N]: equal to `damping`
    /// while the contact sticks, non-zero while it slides. Not applied to the balls; read by the
    /// ledger pass for the paper's view of Eq. (18) (`crate::collisions::PaperTangential`).
    pub damping_trial: Vec3,
    /// 1 while |−K_t δ_t − γ_t V_t| ≤ μ_s F; else μ_s F / |−K_t δ_t − γ_t V_t|, the factor that
    /// scales the trial force (spring + damping) down to the Coulomb limit [-].
    pub trial_scale: f64,
    /// Energy dissipated by Coulomb sliding this step [J], ≥ 0.
    pub slip: f64,
    /// Energy created by the change of K_t at fixed displacement this step [J] (the
    /// non-conservative term of the total-displacement spring; either sign).
    pub spring_term: f64,
    /// Elastic energy stored in the tangential spring [J].
    pub stored: f64,
    /// Whether the contact is at the Coulomb limit.
    pub sliding: bool,
}

/// Output of the rolling slot.
#[derive(Clone, Copy, Debug, Default)]
pub struct RollingOutput {
    /// Rolling torque on i [N m].
    pub torque_i: Vec3,
    /// Rolling torque on j [N m] (ignored for a wall).
    pub torque_j: Vec3,
}

/// The whole law's output for one contact at one step.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactOutput {
    pub normal: NormalOutput,
    pub cohesion: CohesionOutput,
    pub tangential: TangentialOutput,
    pub rolling: RollingOutput,
}

impl ContactOutput {
    /// Total normal force along n [N].
    #[inline(always)]
    pub fn f_normal(&self) -> f64 {
        self.normal.f_elastic + self.normal.f_damping + self.cohesion.f
    }
    /// Elastic (conservative) energy stored in the contact [J].
    #[inline(always)]
    pub fn stored(&self) -> f64 {
        self.normal.stored + self.cohesion.stored + self.tangential.stored
    }
}

/// Energy booked when a contact ends (its history is then reset).
#[derive(Clone, Copy, Debug, Default)]
pub struct Separation {
    /// Stored spring energy that disappears with the stiffness [J] (booked as spring term, < 0).
    pub spring_term: f64,
}

/// Slot 1: normal force.
pub trait NormalLaw: Sync {
    type History: Copy + Default + crate::snapshot::Visit + Send;
    fn force(&self, h: &mut Self::History, k: &Kinematics) -> NormalOutput;
    /// W contacts side by side ([`lanes`]); by default one lane at a time through
    /// [`NormalLaw::force`]. A law that overrides it gives the same bits per lane.
    #[inline(always)]
    fn force_lanes<const W: usize>(&self, h: &mut [Self::History; W], k: &KinematicsX<W>) -> NormalOutputX<W> {
        NormalOutputX::from_lanes(&per_lane(h, k, |h, k, _| self.force(h, k)))
    }
    /// Whether this law never reads or writes its history (a run-time choice of a stateless
    /// model): the composite then does not copy it in and out of the lanes. Default: false.
    #[inline(always)]
    fn stateless(&self) -> bool {
        false
    }
}

/// Slot 2: cohesion.
pub trait CohesionLaw: Sync {
    type History: Copy + Default + crate::snapshot::Visit + Send;
    fn force(&self, h: &mut Self::History, k: &Kinematics, n: &NormalOutput) -> CohesionOutput;
    /// W contacts side by side; by default one lane at a time.
    #[inline(always)]
    fn force_lanes<const W: usize>(&self, h: &mut [Self::History; W], k: &KinematicsX<W>, n: &NormalOutputX<W>) -> CohesionOutputX<W> {
        CohesionOutputX::from_lanes(&per_lane(h, k, |h, k, l| self.force(h, k, &n.lane(l))))
    }
    /// Whether this law never reads or writes its history (a run-time choice of a stateless
    /// model): the composite then does not copy it in and out of the lanes. Default: false.
    #[inline(always)]
    fn stateless(&self) -> bool {
        false
    }
}

/// Slot 3: tangential force with Coulomb limit.
pub trait TangentialLaw: Sync {
    type History: Copy + Default + crate::snapshot::Visit + Send;
    fn force(&self, h: &mut Self::History, k: &Kinematics, n: &NormalOutput, load: f64) -> TangentialOutput;
    /// W contacts side by side; by default one lane at a time.
    #[inline(always)]
    fn force_lanes<const W: usize>(&self, h: &mut [Self::History; W], k: &KinematicsX<W>, n: &NormalOutputX<W>, load: F<W>) -> TangentialOutputX<W> {
        let load = load.to_array();
        TangentialOutputX::from_lanes(&per_lane(h, k, |h, k, l| self.force(h, k, &n.lane(l), load[l])))
    }
    /// Called once when the contact ends, before the history is reset.
    fn separate(&self, _h: &Self::History) -> Separation {
        Separation::default()
    }
}

/// Slot 4: rolling resistance.
pub trait RollingLaw: Sync {
    type History: Copy + Default + crate::snapshot::Visit + Send;
    fn torque(&self, h: &mut Self::History, k: &Kinematics, load: f64) -> RollingOutput;
    /// W contacts side by side; by default one lane at a time.
    #[inline(always)]
    fn torque_lanes<const W: usize>(&self, h: &mut [Self::History; W], k: &KinematicsX<W>, load: F<W>) -> RollingOutputX<W> {
        let load = load.to_array();
        RollingOutputX::from_lanes(&per_lane(h, k, |h, k, l| self.torque(h, k, load[l])))
    }
    /// Whether this law never reads or writes its history (a run-time choice of a stateless
    /// model): the composite then does not copy it in and out of the lanes. Default: false.
    #[inline(always)]
    fn stateless(&self) -> bool {
        false
    }
}

/// A complete contact law: what the world calls for every contact. Laws are shared by the
/// host's threads and histories move between them ([`crate::parallel`]): plain data is both.
pub trait ContactLaw: Sync {
    type History: Copy + Default + crate::snapshot::Visit + Send;
    fn evaluate(&self, h: &mut Self::History, k: &Kinematics) -> ContactOutput;
    fn separate(&self, h: &Self::History) -> Separation;
    /// W contacts side by side (what the world's contact pipeline calls, W = 4 or 8); by
    /// default one lane at a time through [`ContactLaw::evaluate`]. Lane l gives the same bits
    /// as `evaluate` on contact l.
    #[inline(always)]
    fn evaluate_lanes<const W: usize>(&self, h: &mut [Self::History; W], k: &KinematicsX<W>) -> ContactOutputX<W> {
        ContactOutputX::from_lanes(&per_lane(h, k, |h, k, _| self.evaluate(h, k)))
    }
}

/// Per-contact history of a [`Composite`]: one field per slot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CompositeHistory<Hn, Hc, Ht, Hr> {
    pub normal: Hn,
    pub cohesion: Hc,
    pub tangential: Ht,
    pub rolling: Hr,
}

/// Four slots glued into a [`ContactLaw`], called normal → cohesion → tangential → rolling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Composite<N, C, T, R> {
    pub normal: N,
    pub cohesion: C,
    pub tangential: T,
    pub rolling: R,
}

impl<N: NormalLaw, C: CohesionLaw, T: TangentialLaw, R: RollingLaw> ContactLaw for Composite<N, C, T, R> {
    type History = CompositeHistory<N::History, C::History, T::History, R::History>;

    #[inline(always)]
    fn evaluate(&self, h: &mut Self::History, k: &Kinematics) -> ContactOutput {
        let normal = self.normal.force(&mut h.normal, k);
        let cohesion = self.cohesion.force(&mut h.cohesion, k, &normal);
        let load = normal.load + cohesion.extra_load;
        let tangential = self.tangential.force(&mut h.tangential, k, &normal, load);
        let rolling = self.rolling.torque(&mut h.rolling, k, load);
        ContactOutput { normal, cohesion, tangential, rolling }
    }

    #[inline]
    fn separate(&self, h: &Self::History) -> Separation {
        self.tangential.separate(&h.tangential)
    }

    /// The four slots, each on W lanes, in the order of [`Composite::evaluate`].
    #[inline(always)]
    fn evaluate_lanes<const W: usize>(&self, h: &mut [Self::History; W], k: &KinematicsX<W>) -> ContactOutputX<W> {
        // A stateless slot's history is neither copied into the lanes nor back (the slot
        // leaves it as it is either way).
        let (sn, sc, sr) = (self.normal.stateless(), self.cohesion.stateless(), self.rolling.stateless());
        let mut hn = if sn { [Default::default(); W] } else { arr(|l| h[l].normal) };
        let mut hc = if sc { [Default::default(); W] } else { arr(|l| h[l].cohesion) };
        let mut ht = arr(|l| h[l].tangential);
        let mut hr = if sr { [Default::default(); W] } else { arr(|l| h[l].rolling) };
        let normal = self.normal.force_lanes(&mut hn, k);
        let cohesion = self.cohesion.force_lanes(&mut hc, k, &normal);
        let load = normal.load + cohesion.extra_load;
        let tangential = self.tangential.force_lanes(&mut ht, k, &normal, load);
        let rolling = self.rolling.torque_lanes(&mut hr, k, load);
        for l in 0..W {
            h[l].tangential = ht[l];
            if !sn {
                h[l].normal = hn[l];
            }
            if !sc {
                h[l].cohesion = hc[l];
            }
            if !sr {
                h[l].rolling = hr[l];
            }
        }
        ContactOutputX { normal, cohesion, tangential, rolling }
    }
}

/// The paper's model: Hertz normal, Mindlin tangential with history, constant-directional
/// rolling torque, no cohesion (Eqs. 3–16).
pub type HertzMindlin = Composite<Hertz, NoCohesion, MindlinHistory, ConstantTorque>;

impl HertzMindlin {
    /// Builds the paper's model for one kind of interaction.
    pub fn from_props(p: &InteractionProps) -> Self {
        Composite {
            normal: Hertz::from_props(p),
            cohesion: NoCohesion,
            tangential: MindlinHistory::from_props(p),
            rolling: ConstantTorque::from_props(p),
        }
    }
}

/// The contact conventions the paper leaves open, chosen together: which normal force limits
/// friction, what the Coulomb limit caps, the rolling lever and whether the rolling torque
/// resists twisting (each documented on the law that implements it: [`FrictionLoad`] and
/// [`CoulombCap`] on [`MindlinHistory`], [`RollingLever`] and [`RollingTwist`] on
/// [`ConstantTorque`]). [`Conventions::PAPER`] is the default and the
/// paper's reading; [`Conventions::LIGGGHTS`] is LIGGGHTS 3.8's `pair_style gran model hertz
/// tangential history rolling_friction cdt`. The scenario's `[model]` table sets them
/// (`conventions = "paper" | "liggghts"`, each key overriding the preset).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Conventions {
    pub friction_load: FrictionLoad,
    pub coulomb_cap: CoulombCap,
    pub rolling_lever: RollingLever,
    pub rolling_twist: RollingTwist,
}

impl Conventions {
    /// Elastic friction load, spring + damping capped, lever R_i, twisting resisted.
    pub const PAPER: Conventions = Conventions {
        friction_load: FrictionLoad::Elastic,
        coulomb_cap: CoulombCap::SpringAndDamping,
        rolling_lever: RollingLever::Radius,
        rolling_twist: RollingTwist::Resist,
    };
    /// Total friction load |F_n|, spring alone tested, lever R*, no twisting torque.
    pub const LIGGGHTS: Conventions = Conventions {
        friction_load: FrictionLoad::Total,
        coulomb_cap: CoulombCap::Spring,
        rolling_lever: RollingLever::ReducedRadius,
        rolling_twist: RollingTwist::None,
    };
}

impl HertzMindlin {
    /// The same law with these conventions.
    pub fn with_conventions(mut self, c: Conventions) -> Self {
        self.tangential.friction_load = c.friction_load;
        self.tangential.coulomb_cap = c.coulomb_cap;
        self.rolling.lever = c.rolling_lever;
        self.rolling.twist = c.rolling_twist;
        self
    }
}

/// A pair of laws: one for ball–ball, one for ball–wall contacts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Laws<L> {
    pub ball_ball: L,
    pub ball_wall: L,
}
