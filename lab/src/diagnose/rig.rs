//! The calibration rigs in the kernel: one ball in the plate or the jar at rest, under the
//! mill's run-time laws (`DynLaw`), sampled at the measured frame times.

use super::error::DiagnoseError;
use super::experiment::{Experiment, RunSpec};
use super::model::ModelSpec;
use millstone_kernel::law::DynLaw;
use millstone_kernel::{BallInit, Vec3, World};
use std::path::Path;

/// A rig world: one ball, a few contacts.
pub type RigWorld = World<1, 8, DynLaw>;

/// How the rigs are integrated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSettings {
    /// Time step [s].
    pub dt: f64,
    /// The impact speed the kernel checks the time step against [m/s].
    pub max_impact_speed: f64,
}

impl SimSettings {
    pub fn for_experiment(exp: &Experiment, dt: f64) -> SimSettings {
        SimSettings { dt, max_impact_speed: exp.max_impact_speed() }
    }
}

/// A ball whose speed and surface speed |ω| R stay below this for [`REST_WINDOW_S`] is at rest:
/// the rest of the run is its current position (it cannot move more than 1e-5 m/s × the run,
/// micrometres, while a flight changes the speed by g × 10 ms = 0.1 m/s and a swing passes its
/// turning point in far less than 10 ms). This saves the steps of a ball lying still.
pub const REST_SPEED_M_S: f64 = 1e-5;
pub const REST_WINDOW_S: f64 = 0.01;

/// The ball's centre at the frame times, and (optionally) every `dense_every_s`.
#[derive(Clone, Debug, Default)]
pub struct Trajectory {
    pub at_frames: Vec<[f64; 3]>,
    pub dense_t: Vec<f64>,
    pub dense: Vec<[f64; 3]>,
}

/// Builds the world of one run: the rig, the model's laws and drag, the ball's initial state.
pub fn world(exp: &Experiment, model: &ModelSpec, run: &RunSpec, k: usize, s: SimSettings, file: &Path) -> Result<Box<RigWorld>, DiagnoseError> {
    let mut cfg = exp.world_config(s.dt, s.max_impact_speed);
    cfg.drag = model.drag();
    cfg.bridge = model.bridge();
    let kernel = |key: String, e: &dyn std::fmt::Display| DiagnoseError::Kernel { file: file.to_path_buf(), key, message: e.to_string() };
    let laws = model.laws(&cfg).map_err(|e| kernel("model".into(), &e))?;
    let mut w = Box::new(RigWorld::new(cfg, laws).map_err(|e| kernel("ball".into(), &e))?);
    w.add_ball(BallInit {
        position: Vec3::from_array(run.position_m),
        velocity: Vec3::from_array(run.velocity_m_s),
        angular_velocity: Vec3::from_array(run.angular_velocity_rad_s),
        radius: exp.radius(),
    })
    .map_err(|e| kernel(format!("run[{k}] (id = {})", run.id), &e))?;
    Ok(w)
}

/// Simulates run `k` under `model` and samples the centre at `times` (sorted, within the run)
/// by linear interpolation between steps, and every `dense_every_s` if given.
pub fn simulate(
    exp: &Experiment,
    model: &ModelSpec,
    k: usize,
    times: &[f64],
    s: SimSettings,
    dense_every_s: Option<f64>,
    file: &Path,
) -> Result<Trajectory, DiagnoseError> {
    let run = &exp.runs[k];
    let mut w = world(exp, model, run, k, s, file)?;
    let mut out = Trajectory { at_frames: Vec::with_capacity(times.len()), ..Trajectory::default() };
    let t_end = times.last().copied().unwrap_or(0.0).max(if dense_every_s.is_some() { run.duration_s } else { 0.0 });
    let mut prev = w.balls().position.get(0);
    let mut prev_t = 0.0;
    let mut next_frame = 0;
    let mut next_dense = 0.0;
    let sample = |p0: Vec3, t0: f64, p1: Vec3, t1: f64, t: f64| -> [f64; 3] {
        let f = if t1 > t0 { ((t - t0) / (t1 - t0)).clamp(0.0, 1.0) } else { 1.0 };
        (p0 + (p1 - p0) * f).to_array()
    };
    // Frames at t = 0 are the initial position.
    while next_frame < times.len() && times[next_frame] <= 0.0 {
        out.at_frames.push(prev.to_array());
        next_frame += 1;
    }
    if let Some(every) = dense_every_s {
        out.dense_t.push(0.0);
        out.dense.push(prev.to_array());
        next_dense = every;
    }
    let r = exp.radius();
    let mut quiet_since: Option<f64> = None;
    while next_frame < times.len() || (dense_every_s.is_some() && next_dense <= t_end) {
        if let Some(t0) = quiet_since {
            if w.time() - t0 >= REST_WINDOW_S {
                // At rest: every remaining sample is the current position.
                let p = w.balls().position.get(0).to_array();
                out.at_frames.resize(times.len(), p);
                if let Some(every) = dense_every_s {
                    while next_dense <= t_end {
                        out.dense_t.push(next_dense);
                        out.dense.push(p);
                        next_dense += every;
                    }
                }
                break;
            }
        }
        w.step().map_err(|e| DiagnoseError::Kernel {
            file: file.to_path_buf(),
            key: format!("run[{k}] (id = {})", run.id),
            message: format!("simulation failed at t = {:.6} s: {e}", w.time()),
        })?;
        let (t, p) = (w.time(), w.balls().position.get(0));
        let b = w.balls();
        let still = b.velocity.get(0).norm2() < REST_SPEED_M_S * REST_SPEED_M_S
            && b.angular_velocity.get(0).norm2() * r * r < REST_SPEED_M_S * REST_SPEED_M_S;
        quiet_since = if still { quiet_since.or(Some(t)) } else { None };
        while next_frame < times.len() && times[next_frame] <= t {
            out.at_frames.push(sample(prev, prev_t, p, t, times[next_frame]));
            next_frame += 1;
        }
        if let Some(every) = dense_every_s {
            while next_dense <= t && next_dense <= t_end {
                out.dense_t.push(next_dense);
                out.dense.push(sample(prev, prev_t, p, t, next_dense));
                next_dense += every;
            }
        }
        prev = p;
        prev_t = t;
    }
    Ok(out)
}
