//! Per-stage timing of the step, with the clock brought by the host (the kernel has none).
//!
//! [`World::step_timed`](crate::World::step_timed) calls [`StageTimer::enter`] as it starts each
//! stage of the step, and [`StageTimer::exit`] at its end; the host's timer turns the
//! instants into time per stage (the `stage_profile` example reads the CPU's time-stamp
//! counter). [`World::step`](crate::World::step) passes `()`, whose calls compile to nothing.
//! After Box2D's `b2Profile`: per-stage timers are part of the API, not an afterthought.

/// The stages of a step, in the order a step runs them (see [`World::step`](crate::World::step)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(u8)]
pub enum Stage {
    /// x += v dt; forces cleared; the largest move since the neighbour build.
    Drift = 0,
    /// Jar phase, speed and position.
    Jar,
    /// Neighbour list rebuild and history merge (only on rebuild steps).
    Rebuild,
    /// Which candidate pairs overlap; collisions of pairs that separated end.
    NarrowPhase,
    /// Ball–ball kinematics and laws (normal, tangential, rolling), forces scattered.
    BallBallLaws,
    /// Which balls touch which wall; collisions of wall contacts that ended.
    WallTests,
    /// Ball–wall kinematics and laws, forces scattered, jar force and torque.
    WallLaws,
    /// Body forces other than gravity (air drag).
    BodyForces,
    /// v += F/m dt, ω += τ/I dt, mid-step velocities.
    Kick,
    /// Dissipation of every open contact at the mid-step velocities, into the ledger and the
    /// contacts' collision accumulators.
    Ledger,
    /// Jar work, drive power and torque, counters.
    Counters,
    /// Occupancy and granular-temperature grid sample (every `grid_every` steps).
    Grid,
}

impl Stage {
    /// Every stage, in step order.
    pub const ALL: [Stage; 12] = [
        Stage::Drift,
        Stage::Jar,
        Stage::Rebuild,
        Stage::NarrowPhase,
        Stage::BallBallLaws,
        Stage::WallTests,
        Stage::WallLaws,
        Stage::BodyForces,
        Stage::Kick,
        Stage::Ledger,
        Stage::Counters,
        Stage::Grid,
    ];
    pub const COUNT: usize = Stage::ALL.len();

    /// A short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Drift => "drift",
            Stage::Jar => "jar",
            Stage::Rebuild => "rebuild",
            Stage::NarrowPhase => "narrow phase",
            Stage::BallBallLaws => "ball-ball laws",
            Stage::WallTests => "wall tests",
            Stage::WallLaws => "wall laws",
            Stage::BodyForces => "body forces",
            Stage::Kick => "kick",
            Stage::Ledger => "ledger pass",
            Stage::Counters => "counters",
            Stage::Grid => "grid",
        }
    }
}

/// The parts of the ball–ball stage ([`Stage::BallBallLaws`]), block by block: a block of
/// chunks of W contacts goes through each in turn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(u8)]
pub enum PairPart {
    /// The balls' state gathered into lanes, the kinematics, the histories read.
    Gather = 0,
    /// The laws, the forces and torques made of them, the ledger's scratch stored.
    Laws,
    /// The histories written back, forces and torques added to the balls, the step's sums.
    Scatter,
}

impl PairPart {
    /// Every part, in the order a block runs them.
    pub const ALL: [PairPart; 3] = [PairPart::Gather, PairPart::Laws, PairPart::Scatter];

    /// A short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            PairPart::Gather => "gather + kinematics",
            PairPart::Laws => "laws",
            PairPart::Scatter => "histories + scatter",
        }
    }
}

/// A clock for the stages of a step. Every method has a no-op default.
pub trait StageTimer {
    /// A stage starts (the previous one, if any, has ended).
    #[inline(always)]
    fn enter(&mut self, _stage: Stage) {}
    /// A part of the ball–ball stage starts (the previous part, if any, has ended; the stage's
    /// time before its first part and after its last is the stage's own). On one thread only:
    /// the halves of a step split between threads are not timed by part.
    #[inline(always)]
    fn part(&mut self, _part: PairPart) {}
    /// The step is over (the last stage has ended).
    #[inline(always)]
    fn exit(&mut self) {}
}

/// No timing: what [`World::step`](crate::World::step) uses.
impl StageTimer for () {}
