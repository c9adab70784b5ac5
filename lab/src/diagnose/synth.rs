//! Measured data made with the kernel, for tests, benches and examples: a hidden model
//! simulated in the rig at the mill's time step, sampled like a camera (evenly spaced frames,
//! some dropped), with Gaussian tracking noise. Only the frames leave this module.

use super::error::DiagnoseError;
use super::experiment::Experiment;
use super::measured::{Measured, RunFrames};
use super::model::ModelSpec;
use super::rig::{simulate, SimSettings};
use millstone_kernel::rng::SplitMix64;
use std::path::{Path, PathBuf};

/// How the "camera" records.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Frame interval [s].
    pub frame_dt_s: f64,
    /// Tracking noise per coordinate [m].
    pub noise_m: f64,
    /// Fraction of frames lost.
    pub drop_fraction: f64,
    pub seed: u64,
    /// Time step of the simulation that makes the data [s] (the mill's 9.5e-7 by default).
    pub sim_dt_s: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Camera { frame_dt_s: 1e-3, noise_m: 2e-4, drop_fraction: 0.02, seed: 1, sim_dt_s: 9.5e-7 }
    }
}

/// Standard normal deviates (Box–Muller).
pub struct Gauss(SplitMix64);

impl Gauss {
    pub fn new(seed: u64) -> Gauss {
        Gauss(SplitMix64(seed))
    }
    pub fn next(&mut self) -> f64 {
        let u = self.0.next_f64().max(1e-300);
        let v = self.0.next_f64();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
    pub fn uniform(&mut self) -> f64 {
        self.0.next_f64()
    }
}

/// Simulates every run of `exp` under the hidden `truth` and records it with `cam`.
/// `world` may alter the truth's world beyond the model (an effect outside the vocabulary).
pub fn record(exp: &Experiment, truth: &ModelSpec, cam: &Camera, world: Option<&dyn Fn(&mut Experiment)>) -> Result<Measured, DiagnoseError> {
    let mut truth_exp = exp.clone();
    if let Some(f) = world {
        f(&mut truth_exp);
    }
    let mut g = Gauss::new(cam.seed);
    let settings = SimSettings { dt: cam.sim_dt_s, max_impact_speed: truth_exp.max_impact_speed() };
    let mut runs = vec![];
    for (k, run) in exp.runs.iter().enumerate() {
        let n = (run.duration_s / cam.frame_dt_s).floor() as usize;
        let all: Vec<f64> = (0..=n).map(|i| i as f64 * cam.frame_dt_s).collect();
        let kept: Vec<f64> = all.into_iter().enumerate().filter(|(i, _)| *i == 0 || g.uniform() >= cam.drop_fraction).map(|(_, t)| t).collect();
        let sim = simulate(&truth_exp, truth, k, &kept, settings, None, Path::new("<synthetic>"))?;
        let pos: Vec<[f64; 3]> = sim.at_frames.iter().map(|p| [p[0] + cam.noise_m * g.next(), p[1] + cam.noise_m * g.next(), p[2] + cam.noise_m * g.next()]).collect();
        runs.push(RunFrames { id: run.id, lines: vec![0; kept.len()], t: kept, pos });
    }
    Ok(Measured { file: PathBuf::from("<synthetic>"), runs })
}

/// Writes `experiment.toml` and `measured.csv` into `dir`; returns their paths.
pub fn write_files(dir: &Path, exp: &Experiment, meas: &Measured) -> Result<(PathBuf, PathBuf), DiagnoseError> {
    std::fs::create_dir_all(dir).map_err(super::error::io(dir))?;
    let e = dir.join("experiment.toml");
    let m = dir.join("measured.csv");
    std::fs::write(&e, exp.to_toml()).map_err(super::error::io(&e))?;
    meas.write_csv(&m)?;
    Ok((e, m))
}

/// Radius of the synthetic rigs' ball [m] (10 mm, the paper's).
const RIG_BALL_RADIUS_M: f64 = 0.005;

/// An experiment with one 10 mm ball of the paper's soft steel against a wall of the same, on
/// `rig`, judged against `baseline`; each run starts at rest at a position from `starts`.
fn soft_steel_experiment(
    name: &str,
    rig: super::experiment::Rig,
    gravity_m_s2: [f64; 3],
    jar: Option<super::experiment::JarSpec>,
    baseline: millstone_kernel::Coefficients,
    starts: impl Iterator<Item = [f64; 3]>,
    duration_s: f64,
) -> Experiment {
    use super::experiment::*;
    Experiment {
        name: name.into(),
        rig,
        gravity_m_s2,
        ball: BallSpec { diameter_m: 2.0 * RIG_BALL_RADIUS_M, density_kg_m3: 7700.0, youngs_modulus_pa: 2.05e9, poisson_ratio: 0.235 },
        wall: WallSpec { youngs_modulus_pa: 2.05e9, poisson_ratio: 0.235 },
        model: BaselineSpec {
            restitution: baseline.restitution,
            sliding_friction: baseline.sliding_friction,
            rolling_friction: baseline.rolling_friction,
        },
        jar,
        runs: starts
            .enumerate()
            .map(|(k, position_m)| RunSpec {
                id: k as u64 + 1,
                position_m,
                velocity_m_s: [0.0; 3],
                angular_velocity_rad_s: [0.0; 3],
                duration_s,
            })
            .collect(),
    }
}

/// A drop experiment: balls of the paper's soft steel dropped from `heights_m` (of the ball's
/// bottom over the plate), each run `duration_s` long.
pub fn drop_experiment(name: &str, baseline: millstone_kernel::Coefficients, heights_m: &[f64], duration_s: f64) -> Experiment {
    let r = RIG_BALL_RADIUS_M;
    let starts = heights_m.iter().map(|h| [0.0, 0.0, r + h]);
    soft_steel_experiment(name, super::experiment::Rig::Plate, [0.0, 0.0, -9.81], None, baseline, starts, duration_s)
}

/// A wall-release experiment in the upright Emax jar (gravity along −x, the straight walls
/// vertical): the ball released at rest next to the midpoint of a straight wall (x = `x0_m`,
/// 10 µm from the wall), runs of `duration_s`.
pub fn wall_release_experiment(name: &str, baseline: millstone_kernel::Coefficients, releases: &[(f64, f64)], duration_s: f64) -> Experiment {
    let r = RIG_BALL_RADIUS_M;
    let jar = super::experiment::JarSpec { straight_length_m: 0.03108, end_radius_m: 0.020, depth_m: 0.050 };
    let starts = releases.iter().map(|&(x0, side)| [x0, side * (jar.end_radius_m - r - 1e-5), 0.0]);
    soft_steel_experiment(name, super::experiment::Rig::Jar, [-9.81, 0.0, 0.0], Some(jar), baseline, starts, duration_s)
}
