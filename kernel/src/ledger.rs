//! The energy ledger: where the jar's work goes, per step and cumulative.
//!
//! Balance (every term in J, Δ since the last [`EnergyLedger::reset`]):
//!
//! W_jar = ΔE_kin + ΔE_pot + ΔE_elastic + Σ E_dissipated − E_spring
//!
//! - W_jar: work of the jar's contact forces on the balls (= ∫ drive power dt).
//! - E_kin: ½ m |v|² + ½ I |ω|²; E_pot: −m g·x; E_elastic: energy stored in the springs of all
//!   open contacts (Hertz ⅖ K_n δ_n², Mindlin ½ K_t |δ_t|²).
//! - E_dissipated, each split ball–ball / ball–wall: normal damping (Eq. 17), tangential damping
//!   (Eq. 18), Coulomb sliding, rolling friction, cohesion hysteresis; and air drag.
//! - E_spring: energy the total-displacement tangential spring creates when K_t changes at fixed
//!   δ_t (see [`crate::law::MindlinHistory`]); shown, not hidden.
//!
//! Discrete bookkeeping (why the balance closes to the integration error and no worse): the integrator
//! is semi-implicit Euler, so the kick changes the kinetic energy by exactly F·v̄ dt with
//! v̄ = ½(v_before + v_after). Dissipative forces are therefore booked with the mid-step relative
//! velocity, −F_d·V̄ dt, evaluated after the kick with the same contact geometry. Spring forces
//! are booked through the stored energy, whose change over a drift equals the trapezoidal work
//! −½(F_k + F_k+1)·Δx; summed over steps this matches the kick work up to a boundary term
//! ½ F·v dt. The jar's work is booked the same way: (½(F_s,k + F_s,k+1) + F_d,k+1)·Δx_jar for
//! the wall spring (s) and damping (d) forces.
//!
//! What remains in [`EnergyLedger::residual`] is the integrator's own energy error, and it comes
//! from the first and last step of every contact: the force switches on (and off) within a
//! step, and the trapezoid ½ F₁ (v dt) over a step that only partly overlaps is not the stored
//! ⅖ F₁ δ₁; likewise the history spring still carries a force in the last step. Each contact
//! leaves O(F_edge v dt): measured 2–6 × 10⁻⁵ of the impact energy for a 1 m/s impact of a 10 mm
//! ball at dt = 9.5e-7 s (test `ledger::single_collision_closes`), and an elastic impact leaves
//! 10⁻⁷ because its entry and exit errors cancel.

/// Energy by channel for one kind of contact [J].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Channels {
    /// Normal damping, Eq. (17).
    pub normal_damping: f64,
    /// Tangential damping, Eq. (18).
    pub tangential_damping: f64,
    /// Coulomb sliding work.
    pub sliding: f64,
    /// Rolling friction work.
    pub rolling: f64,
    /// Cohesion hysteresis (adhesion laws).
    pub cohesion: f64,
    /// Energy created by the tangential spring's stiffness change (either sign; not dissipation).
    pub spring_term: f64,
}

impl Channels {
    /// All dissipation channels (everything but the spring term).
    pub fn dissipated(&self) -> f64 {
        self.normal_damping + self.tangential_damping + self.sliding + self.rolling + self.cohesion
    }
    pub fn add(&mut self, o: &Channels) {
        self.normal_damping += o.normal_damping;
        self.tangential_damping += o.tangential_damping;
        self.sliding += o.sliding;
        self.rolling += o.rolling;
        self.cohesion += o.cohesion;
        self.spring_term += o.spring_term;
    }
}

/// The flows of one interval.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Flows {
    pub ball_ball: Channels,
    pub ball_wall: Channels,
    /// Air drag dissipation [J].
    pub drag: f64,
    /// Work done by the jar on the balls [J].
    pub jar_work: f64,
}

impl Flows {
    pub fn dissipated(&self) -> f64 {
        self.ball_ball.dissipated() + self.ball_wall.dissipated() + self.drag
    }
    pub fn spring_term(&self) -> f64 {
        self.ball_ball.spring_term + self.ball_wall.spring_term
    }
    pub fn add(&mut self, o: &Flows) {
        self.ball_ball.add(&o.ball_ball);
        self.ball_wall.add(&o.ball_wall);
        self.drag += o.drag;
        self.jar_work += o.jar_work;
    }
}

/// The stored energies at one instant [J].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stored {
    pub kinetic_translation: f64,
    pub kinetic_rotation: f64,
    pub potential: f64,
    pub elastic: f64,
}

impl Stored {
    pub fn total(&self) -> f64 {
        self.kinetic_translation + self.kinetic_rotation + self.potential + self.elastic
    }
}

/// Per-step and cumulative flows, and the stored energies at the start and now.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyLedger {
    /// Flows of the last step.
    pub step: Flows,
    /// Flows since the last reset.
    pub total: Flows,
    /// Stored energies at the last reset.
    pub start: Stored,
    /// Stored energies now.
    pub now: Stored,
}

impl EnergyLedger {
    /// Starts a new accounting interval from the current stored energies.
    pub fn reset(&mut self) {
        self.total = Flows::default();
        self.start = self.now;
    }

    /// W_jar − (ΔE_kin + ΔE_pot + ΔE_el + ΣE_diss − E_spring) [J]: zero up to round-off and the
    /// ½ F·v dt boundary term of open contacts.
    pub fn residual(&self) -> f64 {
        let d = self.now.total() - self.start.total();
        self.total.jar_work - (d + self.total.dissipated() - self.total.spring_term())
    }
}
