//! What a run measured: the statistics of the paper (Eqs. 20–32, Table 5), the ledger, drive
//! power and torque, distributions and maps — as `results.json` and as a printed summary.

use crate::scenario::Scenario;
use crate::sim::{LabWorld, Run};
use millstone_kernel::collisions::{KindStats, LogHistogram, PaperTangential, HIST_BINS};
use millstone_kernel::grid::{GRID_X, GRID_Y};
use millstone_kernel::ledger::Channels;
use serde::{Deserialize, Serialize};

/// Per-collision statistics of one kind of contact.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KindSummary {
    pub count: u64,
    /// Ē_n (Eq. 20): mean normal damping energy per collision [J].
    pub mean_normal_j: f64,
    /// Ē_t (Eq. 21): mean tangential damping energy per collision [J].
    pub mean_tangential_j: f64,
    /// Standard deviations [J] and coefficients of variation of the per-collision energies.
    pub std_normal_j: f64,
    pub std_tangential_j: f64,
    pub cv_normal: f64,
    pub cv_tangential: f64,
    /// Mean Coulomb sliding and rolling-friction work per collision [J] (not in Eqs. 17–18).
    pub mean_sliding_j: f64,
    pub mean_rolling_j: f64,
    /// Mean duration of a collision [s].
    pub mean_duration_s: f64,
}

impl KindSummary {
    pub fn of(k: &KindStats, dt: f64) -> KindSummary {
        let n = k.count as f64;
        if k.count == 0 {
            return KindSummary::default();
        }
        let mean = |s: f64| s / n;
        let std = |s: f64, s2: f64| {
            let m = s / n;
            (s2 / n - m * m).max(0.0).sqrt()
        };
        let (mn, mt) = (mean(k.sum_normal), mean(k.sum_tangential));
        let (sn, st) = (std(k.sum_normal, k.sum_normal_sq), std(k.sum_tangential, k.sum_tangential_sq));
        KindSummary {
            count: k.count,
            mean_normal_j: mn,
            mean_tangential_j: mt,
            std_normal_j: sn,
            std_tangential_j: st,
            cv_normal: if mn > 0.0 { sn / mn } else { 0.0 },
            cv_tangential: if mt > 0.0 { st / mt } else { 0.0 },
            mean_sliding_j: mean(k.sum_sliding),
            mean_rolling_j: mean(k.sum_rolling),
            mean_duration_s: k.sum_duration_steps as f64 * dt / n,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CollisionSummary {
    pub ball_ball: KindSummary,
    pub ball_wall: KindSummary,
    pub all: KindSummary,
    /// f_coll: collisions per second of driven time [1/s].
    pub frequency_hz: f64,
    /// f_coll / n_ball [1/s].
    pub frequency_per_ball_hz: f64,
}

/// Eqs. (22)–(23) and the specific values of Eqs. (28)–(32).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PowerSummary {
    /// P_n = f_coll Ē_n [W].
    pub normal_w: f64,
    /// P_t = f_coll Ē_t [W].
    pub tangential_w: f64,
    /// P_t / P_n.
    pub ratio_t_n: f64,
    /// Everything the contacts dissipated per second, all channels [W].
    pub total_dissipated_w: f64,
    /// Sliding and rolling power [W] (outside Eqs. 17–18).
    pub sliding_w: f64,
    pub rolling_w: f64,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MasterValues {
    /// ω as Eqs. (28)–(29) use it: in Hz (revolutions per second), as the paper says.
    pub omega_hz: f64,
    pub note: String,
    /// P̄_spec,n and P̄_spec,t (Eq. 28) = f Ē / (ρ ω³ A² d³ n_ball).
    pub p_spec_normal: f64,
    pub p_spec_tangential: f64,
    /// P̄_spec,t with the Coulomb sliding work of each collision added to Ē_t.
    #[serde(default)]
    pub p_spec_tangential_with_sliding: f64,
    /// f̃_coll (Eq. 29) = f / (ω n_ball).
    pub f_spec: f64,
    /// ε = e − 3/2 μ exp(−3 μ) (Eq. 30, Chialvo & Sundaresan).
    pub effective_restitution: f64,
    /// Eqs. (31)–(32): the above × (1 − ε)^½.
    pub universal_p_spec_normal: f64,
    pub universal_p_spec_tangential: f64,
    pub universal_f_spec: f64,
}

/// Ē_t per collision in each reading of Eq. (18) ([`PaperTangential`]) [J].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TangentialReadings {
    /// The damping the law applied (= `collisions.all.mean_tangential_j`).
    pub applied_j: f64,
    /// The damping plus the Coulomb sliding work (= `mean_tangential_with_sliding_j`).
    pub with_sliding_j: f64,
    /// The damping term −γ_t V_t before the Coulomb limit, on every step of contact.
    pub uncapped_j: f64,
    /// That term scaled with the trial force to the Coulomb limit.
    pub scaled_j: f64,
}

/// The paper's quantities by the paper's own definitions: Eqs. (20)–(23) and (28)–(32) with
/// Ē_t in the reading of Eq. (18) that `tangential` names, collisions counted as `counting` says.
/// A second view of the same run: the ledger and the other blocks are unchanged by it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PaperView {
    /// The reading of Eq. (18) in `mean_tangential_j` and the tangential powers.
    pub tangential: String,
    /// How a collision is counted in this run (the wall's contact rule).
    pub counting: String,
    /// Ē_n = Σ E_n / N_collisions (Eqs. 17, 20) [J].
    pub mean_normal_j: f64,
    /// Ē_t = Σ E_t / N_collisions (Eqs. 18, 21), in the reading `tangential` [J].
    pub mean_tangential_j: f64,
    /// f_coll, all collisions per second [1/s], and f_coll / n_ball [1/s].
    pub frequency_hz: f64,
    pub frequency_per_ball_hz: f64,
    /// P_n = f_coll Ē_n (Eq. 22), P_t = f_coll Ē_t (Eq. 23) [W], and P_t / P_n.
    pub power_normal_w: f64,
    pub power_tangential_w: f64,
    pub ratio_t_n: f64,
    /// Eqs. (28)–(29) with ω in Hz, and (31)–(32).
    pub p_spec_normal: f64,
    pub p_spec_tangential: f64,
    pub f_spec: f64,
    pub universal_p_spec_normal: f64,
    pub universal_p_spec_tangential: f64,
    pub universal_f_spec: f64,
    /// Ē_t in every reading.
    pub tangential_readings: TangentialReadings,
}

impl PaperView {
    /// The view of `all` (every collision of both kinds) over `time` seconds for scenario `s`.
    pub fn of(all: &KindStats, time: f64, n_ball: usize, s: &Scenario) -> PaperView {
        let reading = s.paper_tangential(std::path::Path::new("<scenario>")).expect("validated");
        let n = all.count as f64;
        let per = |x: f64| if all.count > 0 { x / n } else { 0.0 };
        let freq = if time > 0.0 { n / time } else { 0.0 };
        let readings = TangentialReadings {
            applied_j: per(PaperTangential::Applied.sum(all)),
            with_sliding_j: per(PaperTangential::WithSliding.sum(all)),
            uncapped_j: per(PaperTangential::Uncapped.sum(all)),
            scaled_j: per(PaperTangential::Scaled.sum(all)),
        };
        let (e_n, e_t) = (per(all.sum_normal), per(reading.sum(all)));
        let mut v = PaperView {
            tangential: reading.name().into(),
            counting: counting_rule(s),
            mean_normal_j: e_n,
            mean_tangential_j: e_t,
            frequency_hz: freq,
            frequency_per_ball_hz: if n_ball > 0 { freq / n_ball as f64 } else { 0.0 },
            power_normal_w: freq * e_n,
            power_tangential_w: freq * e_t,
            ratio_t_n: if e_n > 0.0 { e_t / e_n } else { 0.0 },
            tangential_readings: readings,
            ..PaperView::default()
        };
        let (scale, omega_hz, uni) = master_scale(s, n_ball);
        v.p_spec_normal = if scale > 0.0 { v.power_normal_w / scale } else { 0.0 };
        v.p_spec_tangential = if scale > 0.0 { v.power_tangential_w / scale } else { 0.0 };
        v.f_spec = if omega_hz > 0.0 && n_ball > 0 { freq / (omega_hz * n_ball as f64) } else { 0.0 };
        v.universal_p_spec_normal = v.p_spec_normal * uni;
        v.universal_p_spec_tangential = v.p_spec_tangential * uni;
        v.universal_f_spec = v.f_spec * uni;
        v
    }
}

/// ρ ω³ A² d³ n_ball of Eq. (28) (ω in Hz), ω in Hz, and (1 − ε)^½ of Eqs. (31)–(32).
pub fn master_scale(s: &Scenario, n_ball: usize) -> (f64, f64, f64) {
    let c = s.coefficient_values(std::path::Path::new("<scenario>")).expect("validated");
    let omega_hz = s.run.rpm / 60.0;
    let (rho, a, d) = (s.material.density_kg_m3, s.jar.amplitude_m, s.balls.diameter_m);
    let scale = rho * omega_hz.powi(3) * a * a * d.powi(3) * n_ball as f64;
    let eps = c.restitution - 1.5 * c.sliding_friction * (-3.0 * c.sliding_friction).exp();
    (scale, omega_hz, (1.0 - eps).max(0.0).sqrt())
}

/// How this run counts a collision: one contact from first touch to separation, per wall face
/// on the analytic jar, per smooth patch (history carried) or per triangle on a mesh.
pub fn counting_rule(s: &Scenario) -> String {
    let j = &s.jar;
    if !crate::mesh::is_mesh(s) {
        return "one collision per contact, first touch to separation; on the analytic jar one contact per wall face".into();
    }
    let what = match &j.mesh_file {
        Some(p) => format!("mesh {}", p.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default()),
        None => format!("the paper's jar, {} facets per semicircle", crate::mesh::paper_facets(s)),
    };
    let angle = crate::mesh::options(s).smooth_angle_rad.to_degrees();
    let rule = match j.mesh_history.as_deref() {
        Some("reset") => "a new collision on every triangle the contact moves to".to_string(),
        _ => format!("one collision per contact with a smooth patch (triangles joined at less than {angle:.3}°), its history carried across the patch's triangles"),
    };
    format!("one collision per contact, first touch to separation; {what}: {rule}")
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DriveSummary {
    /// ⟨F·v_jar⟩, the power the drive delivers [W].
    pub mean_power_w: f64,
    /// ⟨Ω T_z⟩ with T_z the drive torque about the orbit centre, Eq. (25) [W] (= mean power).
    pub omega_torque_w: f64,
    /// Mean drive torque about the orbit centre [N m].
    pub mean_torque_n_m: f64,
    /// Eq. (24) as written (contact-point levers, ball forces on the jar) [N m], and the power
    /// −ω T_z it implies [W]: for a translating jar it includes the bearing's moment.
    pub eq24_torque_n_m: f64,
    pub eq24_power_w: f64,
}

/// Open contacts over the measured window (time means of the series rows).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactsSummary {
    /// Mean open ball–ball contacts.
    pub mean_ball_ball: f64,
    /// Mean open ball–wall contacts (a ball on the side wall and the floor has two).
    pub mean_ball_wall: f64,
    /// Mean number of balls touching a wall.
    pub mean_balls_on_wall: f64,
}

/// Kinetic energy of the charge over the measured window (time means of the series rows) [J].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KineticSummary {
    /// Σ ½ m |v|², translational, lab frame.
    pub mean_lab_j: f64,
    /// Σ ½ m |v − v_jar|², translational, in the frame of the (translating) jar.
    pub mean_jar_frame_j: f64,
    /// Σ ½ I |ω|², rotational (the same in both frames: the jar does not turn).
    pub mean_rotational_j: f64,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LedgerSummary {
    pub jar_work_j: f64,
    pub delta_kinetic_j: f64,
    pub delta_potential_j: f64,
    pub delta_elastic_j: f64,
    pub dissipated_j: f64,
    pub spring_term_j: f64,
    pub ball_ball: ChannelSummary,
    pub ball_wall: ChannelSummary,
    pub drag_j: f64,
    /// W_jar − (ΔE + ΣE_diss − E_spring) [J], and relative to W_jar.
    pub residual_j: f64,
    pub residual_relative: f64,
}

/// Energy by channel of one kind of contact [J] (the kernel's `Channels`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChannelSummary {
    pub normal_damping_j: f64,
    pub tangential_damping_j: f64,
    pub sliding_j: f64,
    pub rolling_j: f64,
    pub cohesion_j: f64,
    pub spring_term_j: f64,
}

impl From<Channels> for ChannelSummary {
    fn from(c: Channels) -> Self {
        ChannelSummary {
            normal_damping_j: c.normal_damping,
            tangential_damping_j: c.tangential_damping,
            sliding_j: c.sliding,
            rolling_j: c.rolling,
            cohesion_j: c.cohesion,
            spring_term_j: c.spring_term,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Distributions {
    /// Lower bin edges [J] (the last is the upper edge of the last bin).
    pub edges_j: Vec<f64>,
    pub ball_ball_normal: Vec<u64>,
    pub ball_ball_tangential: Vec<u64>,
    pub ball_wall_normal: Vec<u64>,
    pub ball_wall_tangential: Vec<u64>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Maps {
    /// Cells along x (straight walls) and y (across), jar frame, projected through z.
    pub nx: usize,
    pub ny: usize,
    pub half_x_m: f64,
    pub half_y_m: f64,
    /// Fraction of ball samples per cell, row-major from y = −half_y.
    pub occupancy: Vec<Vec<f64>>,
    /// Granular temperature θ (Eq. 26) per cell [m²/s²]; null without samples.
    pub granular_temperature: Vec<Vec<Option<f64>>>,
    pub samples: u64,
    /// The time the maps average, from and to [s since driving started]: the measured
    /// window (from the end of the revolution it starts at), or the whole drive where the
    /// run has no copies of the grid for its window (`crate::map_window`). Pooled seeds: the
    /// earliest start and the latest end of their windows.
    #[serde(default)]
    pub from_s: f64,
    #[serde(default)]
    pub to_s: f64,
}

impl Maps {
    /// The maps of `g`'s samples, which span `from_s`..`to_s` after driving started.
    pub fn of(g: &millstone_kernel::grid::CellGrid, from_s: f64, to_s: f64) -> Maps {
        Maps {
            nx: GRID_X,
            ny: GRID_Y,
            half_x_m: g.half_x,
            half_y_m: g.half_y,
            occupancy: (0..GRID_Y).map(|r| (0..GRID_X).map(|c| g.occupancy(c, r)).collect()).collect(),
            granular_temperature: (0..GRID_Y).map(|r| (0..GRID_X).map(|c| g.temperature(c, r)).collect()).collect(),
            samples: g.instants,
            from_s,
            to_s,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Results {
    pub scenario: String,
    /// Fingerprint of the scenario the results are of (see `Scenario::fingerprint`).
    #[serde(default)]
    pub fingerprint: u64,
    pub balls: usize,
    pub diameter_m: f64,
    pub fill_ratio: f64,
    pub rpm: f64,
    pub coefficient_set: String,
    pub restitution: f64,
    pub sliding_friction: f64,
    pub rolling_friction: f64,
    /// The packing's seed; with `--seeds`, the seeds pooled (`seeds`).
    #[serde(default)]
    pub seed: u64,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seeds: Vec<u64>,
    pub settle_s: f64,
    /// The scenario's drive [s]; `driven_s` is the driven steps' time, steps × dt.
    pub drive_s: f64,
    #[serde(default)]
    pub driven_s: f64,
    /// Steps, wall time and real-time factor of the whole run: settling, ramp and drive.
    pub steps: u64,
    pub wall_time_s: f64,
    pub real_time_factor: f64,
    /// Simulated time of the whole run (settling, ramp and drive) [s].
    #[serde(default)]
    pub simulated_s: f64,
    pub collisions: CollisionSummary,
    /// Ē_t with the Coulomb sliding work of each collision added [J].
    pub mean_tangential_with_sliding_j: f64,
    pub power: PowerSummary,
    pub master: MasterValues,
    pub drive: DriveSummary,
    /// Open contacts and balls on the wall, over the window.
    #[serde(default)]
    pub contacts: ContactsSummary,
    /// Kinetic energy of the charge, over the window.
    #[serde(default)]
    pub kinetic: KineticSummary,
    pub ledger: LedgerSummary,
    pub distributions: Distributions,
    pub maps: Maps,
    /// θ of the whole charge, ⅓(⟨|v|²⟩ − |⟨v⟩|²) over all balls, averaged over the series rows
    /// of the window [m²/s²] (the maps have Eq. 26 per cell).
    #[serde(default)]
    pub granular_temperature_m2_s2: f64,
    /// The paper's definitions, beside ours (`PaperView`).
    #[serde(default)]
    pub paper: PaperView,
    /// The measured window: where the steady state starts, and whether it is stationary.
    #[serde(default)]
    pub steady_state: crate::window::SteadyState,
    /// Half-widths of the 95 % intervals, at the same paths as the values
    /// (`uncertainty.collisions.all.mean_normal_j` is that of `collisions.all.mean_normal_j`).
    #[serde(default)]
    pub uncertainty: serde_json::Value,
}

fn hist(h: &LogHistogram) -> Vec<u64> {
    h.counts.to_vec()
}

/// Computes the results of a run (its driven interval).
pub fn compute(run: &mut Run, wall_time_s: f64) -> Results {
    let s: &Scenario = &run.scenario;
    let c = s.coefficient_values(std::path::Path::new("<scenario>")).expect("validated");
    let w: &mut LabWorld = &mut run.world;
    let dt = w.dt();
    let stats = *w.collisions();
    let drive_time = stats.time;
    let all = stats.all();
    let n_ball = w.balls().len;
    let freq = if drive_time > 0.0 { all.count as f64 / drive_time } else { 0.0 };
    let all_s = KindSummary::of(&all, dt);
    let l = *w.ledger();
    let t = l.total;
    let per_s = |e: f64| if drive_time > 0.0 { e / drive_time } else { 0.0 };
    let power = PowerSummary {
        normal_w: freq * all_s.mean_normal_j,
        tangential_w: freq * all_s.mean_tangential_j,
        ratio_t_n: if all_s.mean_normal_j > 0.0 { all_s.mean_tangential_j / all_s.mean_normal_j } else { 0.0 },
        total_dissipated_w: per_s(t.dissipated()),
        sliding_w: per_s(t.ball_ball.sliding + t.ball_wall.sliding),
        rolling_w: per_s(t.ball_ball.rolling + t.ball_wall.rolling),
    };
    let omega_hz = s.run.rpm / 60.0;
    let (rho, a, d) = (s.material.density_kg_m3, s.jar.amplitude_m, s.balls.diameter_m);
    let scale = rho * omega_hz.powi(3) * a * a * d.powi(3) * n_ball as f64;
    let eps = c.restitution - 1.5 * c.sliding_friction * (-3.0 * c.sliding_friction).exp();
    let uni = (1.0 - eps).max(0.0).sqrt();
    let p_spec_n = if scale > 0.0 { power.normal_w / scale } else { 0.0 };
    let p_spec_t = if scale > 0.0 { power.tangential_w / scale } else { 0.0 };
    let with_sliding = if all.count > 0 { (all.sum_tangential + all.sum_sliding) / all.count as f64 } else { 0.0 };
    let p_spec_ts = if scale > 0.0 { freq * with_sliding / scale } else { 0.0 };
    let f_spec = if omega_hz > 0.0 { freq / (omega_hz * n_ball as f64) } else { 0.0 };
    let master = MasterValues {
        omega_hz,
        note: "omega in Hz (rev/s) in Eqs. (28)-(29), as the paper states".into(),
        p_spec_normal: p_spec_n,
        p_spec_tangential: p_spec_t,
        p_spec_tangential_with_sliding: p_spec_ts,
        f_spec,
        effective_restitution: eps,
        universal_p_spec_normal: p_spec_n * uni,
        universal_p_spec_tangential: p_spec_t * uni,
        universal_f_spec: f_spec * uni,
    };
    let dr = *w.drive();
    let drive = DriveSummary {
        mean_power_w: dr.mean_power(),
        omega_torque_w: dr.mean_omega_torque(),
        mean_torque_n_m: dr.mean_torque(),
        eq24_torque_n_m: dr.mean_torque_eq24(),
        eq24_power_w: dr.mean_power_eq24(),
    };
    let residual = l.residual();
    let ledger = LedgerSummary {
        jar_work_j: t.jar_work,
        delta_kinetic_j: (l.now.kinetic_translation + l.now.kinetic_rotation) - (l.start.kinetic_translation + l.start.kinetic_rotation),
        delta_potential_j: l.now.potential - l.start.potential,
        delta_elastic_j: l.now.elastic - l.start.elastic,
        dissipated_j: t.dissipated(),
        spring_term_j: t.spring_term(),
        ball_ball: t.ball_ball.into(),
        ball_wall: t.ball_wall.into(),
        drag_j: t.drag,
        residual_j: residual,
        residual_relative: if t.jar_work != 0.0 { residual / t.jar_work } else { 0.0 },
    };
    let distributions = Distributions {
        edges_j: (0..=HIST_BINS).map(LogHistogram::edge).collect(),
        ball_ball_normal: hist(&stats.ball_ball.hist_normal),
        ball_ball_tangential: hist(&stats.ball_ball.hist_tangential),
        ball_wall_normal: hist(&stats.ball_wall.hist_normal),
        ball_wall_tangential: hist(&stats.ball_wall.hist_tangential),
    };
    // The whole drive; `crate::map_window` narrows it to the measured window.
    let maps = Maps::of(w.grid(), 0.0, drive_time);
    let steps = w.step_count();
    Results {
        scenario: s.name.clone(),
        fingerprint: s.fingerprint(),
        balls: n_ball,
        diameter_m: d,
        fill_ratio: s.fill_ratio(),
        rpm: s.run.rpm,
        coefficient_set: s.coefficient_label(),
        restitution: c.restitution,
        sliding_friction: c.sliding_friction,
        rolling_friction: c.rolling_friction,
        seed: s.run.seed,
        seeds: Vec::new(),
        settle_s: s.run.settle_s,
        // As the scenario says (2.0), the driven steps' exact time apart (1.999999849999084).
        drive_s: s.run.drive_s,
        driven_s: drive_time,
        steps,
        simulated_s: steps as f64 * dt,
        wall_time_s,
        real_time_factor: if wall_time_s > 0.0 { steps as f64 * dt / wall_time_s } else { 0.0 },
        collisions: CollisionSummary {
            ball_ball: KindSummary::of(&stats.ball_ball, dt),
            ball_wall: KindSummary::of(&stats.ball_wall, dt),
            all: all_s,
            frequency_hz: freq,
            frequency_per_ball_hz: if n_ball > 0 { freq / n_ball as f64 } else { 0.0 },
        },
        mean_tangential_with_sliding_j: with_sliding,
        power,
        master,
        drive,
        // The window's means (crate::window); the state at the end until then.
        contacts: {
            let [bb, bw, on, ..] = crate::series::contacts_and_kinetic(w);
            ContactsSummary { mean_ball_ball: bb, mean_ball_wall: bw, mean_balls_on_wall: on }
        },
        kinetic: {
            let [.., lab, jar, rot] = crate::series::contacts_and_kinetic(w);
            KineticSummary { mean_lab_j: lab, mean_jar_frame_j: jar, mean_rotational_j: rot }
        },
        ledger,
        distributions,
        maps,
        granular_temperature_m2_s2: 0.0,
        paper: PaperView::of(&all, drive_time, n_ball, s),
        steady_state: Default::default(),
        uncertainty: serde_json::Value::Object(Default::default()),
    }
}

/// `value ± half-width unit (± relative %)` for the value at `path`, or `value unit` without
/// an interval.
pub fn with_interval(r: &Results, path: &str, value: f64, unit: &str) -> String {
    match crate::window::half_width(r, path) {
        Some(h) if value != 0.0 => format!("{value:.4e} ± {h:.2e} {unit} (±{:.1} %)", 100.0 * h / value.abs()),
        Some(h) => format!("{value:.4e} ± {h:.2e} {unit}"),
        None => format!("{value:.4e} {unit}"),
    }
}

/// The printed summary of a run.
pub fn summary(r: &Results) -> String {
    let c = &r.collisions;
    let pm = |path: &str, value: f64, unit: &str| with_interval(r, path, value, unit);
    let ss = &r.steady_state;
    let window = format!(
        "  window            {a:.3}–{b:.3} s ({t:.3} s, {rev:.1} revolutions of the {drive:.3} s driven from {d:.3} s){st}\n",
        a = ss.start_s,
        b = ss.end_s,
        t = ss.window_s,
        rev = ss.revolutions,
        drive = r.drive_s,
        d = ss.drive_start_s,
        st = if ss.stationary { ", stationary".to_string() } else { format!("\n  WARNING           not a steady state: {}", ss.note) },
    );
    format!(
        "{name}: {balls} balls of {d} mm, fill {fr:.3}, {rpm} rpm, {set} (e = {e}, μ_s = {mu}, μ_r = {mur})
  simulated         {simulated}
{window}  values over the window, ± the half-width of the 95 % interval (batch means of whole revolutions):
  collisions        ball–ball {bb}, ball–wall {bw}
  Ē_n per collision {en}   (Eq. 20)
  Ē_t per collision {et}   (Eq. 21)
  Ē_t with sliding  {ets}
  f_coll            {f}, f_coll/n_ball {fb}
  P_n, P_t          {pn}, {pt}   P_t/P_n = {ratio:.3}
  dissipated        {pd} in all channels (sliding {ps:.3e} W, rolling {pr:.3e} W)
  drive power       {pw} (F·v_jar), Ω·T_z = {wt:.4e} W, mean torque {tq:.4e} N m
  open contacts     ball–ball {cbb}, ball–wall {cbw}, balls on a wall {cbo}
  kinetic energy    lab {kl}, jar frame {kj}, rotational {kr}
  granular temp.    {th} (whole charge)
  energy balance    W_jar {wj}, residual {res:.3e} J ({rel:.2e} of W_jar)
",
        name = r.scenario,
        balls = r.balls,
        d = r.diameter_m * 1e3,
        fr = r.fill_ratio,
        rpm = r.rpm,
        set = r.coefficient_set,
        e = r.restitution,
        mu = r.sliding_friction,
        mur = r.rolling_friction,
        simulated = if r.seeds.is_empty() {
            format!("{:.3} s (settle {:.3} s + ramp + drive) in {} steps, {:.1} s wall, {:.3}× real time", r.simulated_s, r.settle_s, r.steps, r.wall_time_s, r.real_time_factor)
        } else {
            format!(
                "{:.3} s per seed × {} seeds (settle {:.3} s + ramp + drive), {} steps in all, side by side in {:.1} s wall: {:.3}× real time in all",
                r.simulated_s, r.seeds.len(), r.settle_s, r.steps, r.wall_time_s, r.real_time_factor
            )
        },
        bb = c.ball_ball.count,
        bw = c.ball_wall.count,
        en = pm("collisions.all.mean_normal_j", c.all.mean_normal_j, "J"),
        et = pm("collisions.all.mean_tangential_j", c.all.mean_tangential_j, "J"),
        ets = pm("mean_tangential_with_sliding_j", r.mean_tangential_with_sliding_j, "J"),
        f = pm("collisions.frequency_hz", c.frequency_hz, "1/s"),
        fb = pm("collisions.frequency_per_ball_hz", c.frequency_per_ball_hz, "1/s"),
        pn = pm("power.normal_w", r.power.normal_w, "W"),
        pt = pm("power.tangential_w", r.power.tangential_w, "W"),
        ratio = r.power.ratio_t_n,
        pd = pm("power.total_dissipated_w", r.power.total_dissipated_w, "W"),
        ps = r.power.sliding_w,
        pr = r.power.rolling_w,
        pw = pm("drive.mean_power_w", r.drive.mean_power_w, "W"),
        wt = r.drive.omega_torque_w,
        tq = r.drive.mean_torque_n_m,
        th = pm("granular_temperature_m2_s2", r.granular_temperature_m2_s2, "m²/s²"),
        cbb = pm("contacts.mean_ball_ball", r.contacts.mean_ball_ball, ""),
        cbw = pm("contacts.mean_ball_wall", r.contacts.mean_ball_wall, ""),
        cbo = pm("contacts.mean_balls_on_wall", r.contacts.mean_balls_on_wall, ""),
        kl = pm("kinetic.mean_lab_j", r.kinetic.mean_lab_j, "J"),
        kj = pm("kinetic.mean_jar_frame_j", r.kinetic.mean_jar_frame_j, "J"),
        kr = pm("kinetic.mean_rotational_j", r.kinetic.mean_rotational_j, "J"),
        wj = pm("ledger.jar_work_j", r.ledger.jar_work_j, "J"),
        res = r.ledger.residual_j,
        rel = r.ledger.residual_relative,
    )
}
