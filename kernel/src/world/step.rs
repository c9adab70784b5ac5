//! The fixed step: its outline, stage by stage, and the small stages (body forces, counters, grid).

use super::{JarProbe, World};
use crate::error::StepError;
use crate::law::ContactLaw;
use crate::ledger::Flows;
use crate::math::{Vec3, PI};
use crate::parallel::{Fork, Serial};
use crate::profile::{Stage, StageTimer};
#[cfg(target_arch = "x86_64")]
use crate::simd::SimdPath;

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    /// Advances the world by one fixed step dt, in stages:
    ///
    /// 1. **drift** — x += v dt (semi-implicit Euler: the velocity of the previous kick);
    /// 2. **jar motion** — phase and speed through the ramp; the wall velocity is the jar's
    ///    displacement over the step / dt;
    /// 3. **detect** — rebuild the neighbour list if a ball moved more than skin/2 since the
    ///    last build;
    /// 4. **match contact history** — history is carried by the list entries and the wall
    ///    slots; merged across rebuilds;
    /// 5. **contact laws + ledger** — every overlapping pair and wall: forces, torques, stored
    ///    energy, slip and spring terms; contacts that separated end their collision; body
    ///    forces: air drag and liquid bridges ([`crate::law::LiquidBridge`], across gaps too);
    /// 6. **kick** — v += F/m dt, ω += τ/I dt, with gravity;
    /// 7. **counters** — dissipation at mid-step velocities, jar work, drive power and torque,
    ///    grid samples, time.
    ///
    /// Never panics. A non-finite state, a full contact table or a ball through a wall returns
    /// an error naming the ball and step, and the world refuses to go on.
    pub fn step(&mut self) -> Result<(), StepError> {
        if let Some(_) = self.failed {
            return Err(StepError::Poisoned);
        }
        let r = self.step_inner(&mut (), &Serial);
        if let Err(e) = r {
            self.failed = Some(e);
        }
        r
    }

    /// Like [`World::step`], telling `timer` when each stage of the step starts (see
    /// [`crate::profile`]). The results are the same bits as [`World::step`]'s.
    pub fn step_timed(&mut self, timer: &mut impl StageTimer) -> Result<(), StepError> {
        if let Some(_) = self.failed {
            return Err(StepError::Poisoned);
        }
        let r = self.step_inner(timer, &Serial);
        timer.exit();
        if let Err(e) = r {
            self.failed = Some(e);
        }
        r
    }

    /// Runs `n` steps, stopping at the first error.
    pub fn run(&mut self, n: u64) -> Result<(), StepError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Like [`World::step`], with the host's threads: `fork` runs the two halves of the stages
    /// that split (see [`crate::parallel`]). The same bits as [`World::step`], for any `fork`.
    pub fn step_with<F: Fork>(&mut self, fork: &F) -> Result<(), StepError> {
        if let Some(_) = self.failed {
            return Err(StepError::Poisoned);
        }
        let r = self.step_inner(&mut (), fork);
        if let Err(e) = r {
            self.failed = Some(e);
        }
        r
    }

    /// Runs `n` steps with the host's threads, stopping at the first error.
    pub fn run_with<F: Fork>(&mut self, n: u64, fork: &F) -> Result<(), StepError> {
        for _ in 0..n {
            self.step_with(fork)?;
        }
        Ok(())
    }

    /// The step on this world's SIMD path ([`crate::simd`]): the stages inlined into one
    /// function per path, compiled with its target features, their lanes per chunk as
    /// [`StepLanes`] says.
    fn step_inner<F: Fork>(&mut self, timer: &mut impl StageTimer, fork: &F) -> Result<(), StepError> {
        match self.simd {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: a world's path is one the CPU runs (checked by `World::new` through
            // `simd::selected` and by `set_simd_path`).
            #[allow(unsafe_code)]
            SimdPath::Avx512 => unsafe { self.step_avx512(timer, fork) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            #[allow(unsafe_code)]
            SimdPath::Avx2 => unsafe { self.step_avx2(timer, fork) },
            _ => self.step_lanes::<F, 2, 16, 2, 2, 2>(timer, fork),
        }
    }

    /// [`World::step_lanes`] compiled for AVX-512 (the features of `simd::x86::with_avx512`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512cd,avx512bw,avx512vl,avx2,bmi1,bmi2,lzcnt,popcnt")]
    fn step_avx512<F: Fork>(&mut self, timer: &mut impl StageTimer, fork: &F) -> Result<(), StepError> {
        // Eight lanes in the pair laws, four in the wall tests, wall laws and ledger pass.
        // Interleaved (profile_case, best of each 50-step block, medians of 3 rounds, µs per
        // step; 2-core EPYC Zen 5 at load 8): all stages at eight (a) 0.816, (b) 6.88; pair
        // laws at eight, the rest at four (a) 0.700, (b) 6.96; ledger at four, the rest at
        // eight (a) 0.728, (b) 6.74; main (x86-64-v3, four lanes) (a) 0.697, (b) 7.28.
        self.step_lanes::<F, 8, 4, 4, 4, 4>(timer, fork)
    }

    /// [`World::step_lanes`] compiled for AVX2 without FMA (`simd::x86::with_avx2`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    fn step_avx2<F: Fork>(&mut self, timer: &mut impl StageTimer, fork: &F) -> Result<(), StepError> {
        self.step_lanes::<F, 4, 8, 4, 4, 4>(timer, fork)
    }

    /// The step with PW contacts side by side in the pair laws (in blocks of PB chunks), TW
    /// balls in the wall tests, WW contacts in the wall laws and LW in the ledger pass.
    #[inline(always)]
    fn step_lanes<F: Fork, const PW: usize, const PB: usize, const TW: usize, const WW: usize, const LW: usize>(
        &mut self,
        timer: &mut impl StageTimer,
        fork: &F,
    ) -> Result<(), StepError>
    where
        super::ball_ball::PairBlocks<L::History>: super::ball_ball::BlocksOf<L::History, PW, PB>,
    {
        let dt = self.cfg.dt;
        let n = self.balls.len;
        let step_no = self.step + 1;

        // 1. drift (forces and torques cleared for stage 5 on the way)
        timer.enter(Stage::Drift);
        let half_skin = 0.5 * self.skin;
        let moved_far = self.drift(dt, half_skin * half_skin);

        // 2. jar motion
        timer.enter(Stage::Jar);
        let jar_step = self.jar.advance(dt);
        self.jar_position = self.jar.position();
        let u = jar_step * (1.0 / dt);
        self.jar_drift_velocity = u;

        // 3–4. detect, history
        let mut flows = Flows::default();
        if self.needs_rebuild || moved_far {
            timer.enter(Stage::Rebuild);
            self.rebuild(step_no, &mut flows.ball_ball)?;
        }

        // 5. contact laws
        let mut elastic = 0.0;
        let mut wall_spring = Vec3::ZERO;
        let mut wall_damp = Vec3::ZERO;
        let mut torque_eq24 = 0.0;
        self.n_active_pairs = 0;
        self.ball_ball_contacts::<F, PW, PB>(step_no, &mut flows.ball_ball, &mut elastic, timer, fork);
        timer.enter(Stage::WallTests);
        if self.mesh.wall.is_some() {
            self.wall_tests_mesh::<TW>(step_no, &mut flows.ball_wall)?;
        } else {
            self.wall_tests::<TW>(step_no, &mut flows.ball_wall)?;
        }
        self.wall_laws::<WW>(&mut flows.ball_wall, &mut elastic, &mut wall_spring, &mut wall_damp, &mut torque_eq24, timer);

        // Body forces: air drag, relative to the air that moves with the jar.
        if self.cfg.drag.is_on() {
            timer.enter(Stage::BodyForces);
            self.apply_drag(u);
        }
        // Liquid bridges across the gaps (and contacts) of balls and walls.
        if self.cfg.bridge.is_on() {
            timer.enter(Stage::BodyForces);
            self.bridge_forces(step_no)?;
        }

        // 6. kick (gravity included)
        timer.enter(Stage::Kick);
        if !self.kick(dt) {
            let b = &self.balls;
            let bad = (0..n)
                .find(|&i| {
                    !(b.position.get(i).is_finite() && b.velocity.get(i).is_finite() && b.angular_velocity.get(i).is_finite())
                })
                .unwrap_or(0);
            return Err(StepError::NonFinite { ball: bad, step: step_no });
        }

        // 7. counters: dissipation at mid-step velocities, jar work, drive
        timer.enter(Stage::Ledger);
        self.ledger_pass::<LW>(&mut flows, u);
        if self.cfg.bridge.is_on() {
            self.book_bridges(&mut flows, u);
        }
        timer.enter(Stage::Counters);
        flows.jar_work += ((self.wall_spring_prev + wall_spring) * 0.5 + wall_damp).dot(jar_step);
        self.wall_spring_prev = wall_spring;
        self.elastic = elastic;
        self.ledger.step = flows;
        self.ledger.total.add(&flows);

        let f_total = wall_spring + wall_damp;
        let v_jar = self.jar.velocity();
        let lever = self.jar_position - self.jar.orbit_centre;
        let t_drive = lever.cross(f_total).z;
        let omega = self.jar.omega;
        let power = f_total.dot(v_jar);
        self.probe = JarProbe { force_on_balls: f_total, drive_power: power, drive_torque_z: t_drive, torque_eq24_z: torque_eq24 };
        let d = &mut self.drive;
        d.energy += power * dt;
        d.torque_drive_z_dt += t_drive * dt;
        d.omega_torque_drive_dt += omega * t_drive * dt;
        d.torque_eq24_z_dt += torque_eq24 * dt;
        d.omega_torque_eq24_dt += omega * torque_eq24 * dt;
        d.angle += omega * dt;
        d.time += dt;

        self.step = step_no;
        self.time = step_no as f64 * dt;
        self.collisions.time += dt;
        self.counters.steps += 1;
        if self.cfg.grid_every > 0 && step_no % self.cfg.grid_every as u64 == 0 {
            timer.enter(Stage::Grid);
            self.sample_grid();
        }
        Ok(())
    }

    /// Profiling aid: runs the contact stages of a step (narrow phase and ball–ball laws, wall
    /// tests, wall laws, ledger pass) `reps` times each on the current state, telling `timer`
    /// as each starts and ends. Forces, histories and collision sums accumulate over the
    /// repetitions, so this spoils the world: call it on a copy. For A/B timing of one stage
    /// on a fixed set of contacts (the `stage_repeat` example).
    #[doc(hidden)]
    #[inline(never)]
    pub fn repeat_contact_stages(&mut self, reps: u32, timer: &mut impl StageTimer) -> Result<(), StepError> {
        /// The repetitions, compiled for the world's path.
        struct Repeat<'a, W, T, const P: usize, const PB: usize> {
            world: &'a mut W,
            reps: u32,
            timer: &'a mut T,
        }
        impl<const N: usize, const C: usize, L: ContactLaw, T: StageTimer, const P: usize, const PB: usize> crate::simd::Task for Repeat<'_, World<N, C, L>, T, P, PB>
        where
            super::ball_ball::PairBlocks<L::History>: super::ball_ball::BlocksOf<L::History, P, PB>,
        {
            type Output = Result<(), StepError>;
            #[inline(always)]
            fn run(self) -> Self::Output {
                self.world.repeat_lanes::<P, PB, P, P, P>(self.reps, self.timer)
            }
        }
        let simd = self.simd;
        match simd {
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => crate::simd::run_for_width::<8, _>(Repeat::<_, _, 8, 4> { world: self, reps, timer }),
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => crate::simd::run_for_width::<4, _>(Repeat::<_, _, 4, 8> { world: self, reps, timer }),
            _ => crate::simd::run_for_width::<2, _>(Repeat::<_, _, 2, 16> { world: self, reps, timer }),
        }
    }

    #[inline(always)]
    fn repeat_lanes<const PW: usize, const PB: usize, const TW: usize, const WW: usize, const LW: usize>(
        &mut self,
        reps: u32,
        timer: &mut impl StageTimer,
    ) -> Result<(), StepError>
    where
        super::ball_ball::PairBlocks<L::History>: super::ball_ball::BlocksOf<L::History, PW, PB>,
    {
        let step_no = self.step + 1;
        let u = self.jar_drift_velocity;
        for _ in 0..reps {
            let mut flows = Flows::default();
            let mut elastic = 0.0;
            self.ball_ball_contacts::<Serial, PW, PB>(step_no, &mut flows.ball_ball, &mut elastic, timer, &Serial);
            timer.enter(Stage::WallTests);
            self.wall_tests::<TW>(step_no, &mut flows.ball_wall)?;
            let (mut spring, mut damp, mut eq24) = (Vec3::ZERO, Vec3::ZERO, 0.0);
            self.wall_laws::<WW>(&mut flows.ball_wall, &mut elastic, &mut spring, &mut damp, &mut eq24, timer);
            timer.enter(Stage::Ledger);
            self.ledger_pass::<LW>(&mut flows, u);
            timer.exit();
        }
        Ok(())
    }

    fn apply_drag(&mut self, u: Vec3) {
        let d = self.cfg.drag;
        let b = &mut self.balls;
        for i in 0..b.len {
            let r = b.radius[i];
            let w = b.velocity.get(i) - u;
            let c = 6.0 * PI * d.air_viscosity_pa_s * r + 0.5 * d.air_density_kg_m3 * d.drag_coefficient * PI * r * r * w.norm();
            let f = w * (-c);
            self.drag_force.set(i, f);
            b.force.add(i, f);
        }
    }

    fn sample_grid(&mut self) {
        let x_jar = self.jar_position;
        let v_jar = self.jar.velocity();
        let b = &self.balls;
        self.grid.instants += 1;
        for i in 0..b.len {
            self.grid.record(b.position.get(i) - x_jar, b.velocity.get(i) - v_jar);
        }
    }
}
