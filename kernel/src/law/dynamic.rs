//! Contact laws chosen at run time: one enum per slot, each implementing the slot's trait by
//! `match` (the lab and `diagnose` pick the model from a file; the kernel's benches use the
//! static [`HertzMindlin`](super::HertzMindlin)).
//!
//! Every variant's per-contact history lives in one small struct per slot, so the enum's
//! history type is fixed; a stateless variant leaves it untouched.

use super::{
    AdhesiveHertz, CohesionLaw, CohesionOutput, Composite, ConstantTorque, Hertz, Kinematics, LubricatedHertz,
    MindlinHistory, NoCohesion, NormalLaw, NormalOutput, PlasticHertz, RollingLaw, RollingOutput, TangentialLaw,
    TangentialOutput, ViscoelasticHertz, ViscousRolling,
};
use super::lanes::{
    per_lane, CohesionOutputX, KinematicsX, NormalOutputX, RollingOutputX, TangentialOutputX, F,
};
use crate::law::mindlin::TangentialHistory;
use crate::law::Separation;
use crate::material::InteractionProps;
use crate::snapshot::{StateVisitor, Visit};

/// History room for any normal or cohesion variant: two numbers.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SlotHistory {
    pub a: f64,
    pub b: f64,
}

impl Visit for SlotHistory {
    fn visit(&mut self, v: &mut impl StateVisitor) {
        v.f64(&mut self.a);
        v.f64(&mut self.b);
    }
}

/// Normal slot, chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum NormalModel {
    Hertz(Hertz),
    /// Restitution falling with impact speed (`restitution_velocity`).
    Viscoelastic(ViscoelasticHertz),
    /// Restitution set by the impact Stokes number of a viscous film (`lubrication`).
    Lubricated(LubricatedHertz),
    /// Hertz with JKR adhesion hysteresis (`adhesion`).
    Adhesive(AdhesiveHertz),
    /// Thornton's elastic–perfectly plastic contact (`restitution_velocity`, plastic form).
    Plastic(PlasticHertz),
}

impl NormalLaw for NormalModel {
    type History = SlotHistory;
    #[inline(always)]
    fn force(&self, h: &mut SlotHistory, k: &Kinematics) -> NormalOutput {
        match self {
            NormalModel::Hertz(l) => l.force(&mut (), k),
            NormalModel::Viscoelastic(l) => l.force(&mut (), k),
            NormalModel::Lubricated(l) => l.force(h, k),
            NormalModel::Adhesive(l) => l.force(h, k),
            NormalModel::Plastic(l) => l.force(h, k),
        }
    }
    /// Hertz on four lanes; the other variants one lane at a time.
    #[inline(always)]
    fn force_lanes<const W: usize>(&self, h: &mut [SlotHistory; W], k: &KinematicsX<W>) -> NormalOutputX<W> {
        match self {
            NormalModel::Hertz(l) => l.force_lanes(&mut [(); W], k),
            _ => NormalOutputX::from_lanes(&per_lane(h, k, |h, k, _| self.force(h, k))),
        }
    }
    /// Hertz and viscoelastic Hertz keep no history.
    #[inline(always)]
    fn stateless(&self) -> bool {
        matches!(self, NormalModel::Hertz(_) | NormalModel::Viscoelastic(_))
    }
}

/// Cohesion slot, chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum CohesionModel {
    None(NoCohesion),
}

impl CohesionLaw for CohesionModel {
    type History = SlotHistory;
    #[inline(always)]
    fn force(&self, _h: &mut SlotHistory, k: &Kinematics, n: &NormalOutput) -> CohesionOutput {
        match self {
            CohesionModel::None(l) => l.force(&mut (), k, n),
        }
    }
    #[inline(always)]
    fn force_lanes<const W: usize>(&self, _h: &mut [SlotHistory; W], k: &KinematicsX<W>, n: &NormalOutputX<W>) -> CohesionOutputX<W> {
        match self {
            CohesionModel::None(l) => l.force_lanes(&mut [(); W], k, n),
        }
    }
    #[inline(always)]
    fn stateless(&self) -> bool {
        match self {
            CohesionModel::None(_) => true,
        }
    }
}

/// Tangential slot, chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum TangentialModel {
    Mindlin(MindlinHistory),
}

impl TangentialLaw for TangentialModel {
    type History = TangentialHistory;
    #[inline(always)]
    fn force(&self, h: &mut TangentialHistory, k: &Kinematics, n: &NormalOutput, load: f64) -> TangentialOutput {
        match self {
            TangentialModel::Mindlin(l) => l.force(h, k, n, load),
        }
    }
    #[inline(always)]
    fn force_lanes<const W: usize>(&self, h: &mut [TangentialHistory; W], k: &KinematicsX<W>, n: &NormalOutputX<W>, load: F<W>) -> TangentialOutputX<W> {
        match self {
            TangentialModel::Mindlin(l) => l.force_lanes(h, k, n, load),
        }
    }
    #[inline]
    fn separate(&self, h: &TangentialHistory) -> Separation {
        match self {
            TangentialModel::Mindlin(l) => l.separate(h),
        }
    }
}

/// Rolling slot, chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum RollingModel {
    Constant(ConstantTorque),
    /// Constant plus viscous rolling torque (`rolling_viscous`).
    Viscous(ViscousRolling),
}

impl RollingLaw for RollingModel {
    type History = SlotHistory;
    #[inline(always)]
    fn torque(&self, _h: &mut SlotHistory, k: &Kinematics, load: f64) -> RollingOutput {
        match self {
            RollingModel::Constant(l) => l.torque(&mut (), k, load),
            RollingModel::Viscous(l) => l.torque(&mut (), k, load),
        }
    }
    /// Constant torque on four lanes; viscous rolling one lane at a time.
    #[inline(always)]
    fn torque_lanes<const W: usize>(&self, h: &mut [SlotHistory; W], k: &KinematicsX<W>, load: F<W>) -> RollingOutputX<W> {
        match self {
            RollingModel::Constant(l) => l.torque_lanes(&mut [(); W], k, load),
            RollingModel::Viscous(_) => {
                let load = load.to_array();
                RollingOutputX::from_lanes(&per_lane(h, k, |h, k, l| self.torque(h, k, load[l])))
            }
        }
    }
    /// Neither rolling model keeps a history.
    #[inline(always)]
    fn stateless(&self) -> bool {
        match self {
            RollingModel::Constant(_) | RollingModel::Viscous(_) => true,
        }
    }
}

/// A contact law assembled at run time.
pub type DynLaw = Composite<NormalModel, CohesionModel, TangentialModel, RollingModel>;

impl DynLaw {
    /// The paper's model, as a run-time law.
    pub fn paper(p: &InteractionProps) -> Self {
        Composite {
            normal: NormalModel::Hertz(Hertz::from_props(p)),
            cohesion: CohesionModel::None(NoCohesion),
            tangential: TangentialModel::Mindlin(MindlinHistory::from_props(p)),
            rolling: RollingModel::Constant(ConstantTorque::from_props(p)),
        }
    }

    /// The same law with these conventions: the Coulomb options on the tangential slot, the
    /// lever and the twist on the rolling slot (constant or viscous); the normal and cohesion slots have none.
    pub fn with_conventions(mut self, c: super::Conventions) -> Self {
        match &mut self.tangential {
            TangentialModel::Mindlin(t) => {
                t.friction_load = c.friction_load;
                t.coulomb_cap = c.coulomb_cap;
            }
        }
        match &mut self.rolling {
            RollingModel::Constant(r) => (r.lever, r.twist) = (c.rolling_lever, c.rolling_twist),
            RollingModel::Viscous(r) => (r.lever, r.twist) = (c.rolling_lever, c.rolling_twist),
        }
        self
    }
}
