//! What a world is built from: the configuration, its validation, and the initial state of a ball.

use crate::error::ConfigError;
use crate::jar::{Stadium, WallShape};
use crate::law::{HertzMindlin, Laws, LiquidBridge};
use crate::material::{effective_youngs, Coefficients, InteractionProps, Material};
use crate::math::{Vec3, PI};
use crate::timestep::{hertz_time, rayleigh_time, StepLimits};

/// Everything a world is built from, in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldConfig {
    /// Fixed time step [s] (Table 3: 9.5e-7).
    pub dt: f64,
    /// Gravity [m/s²] (default 9.81 along −y).
    pub gravity: Vec3,
    /// Jar geometry.
    pub jar: Stadium,
    /// Which walls there are: the jar (default) or a single plate (calibration rig).
    pub walls: WallShape,
    /// Orbit radius A [m] (default 0.017).
    pub amplitude_m: f64,
    /// Largest |dΩ/dt| of the rpm ramp [rad/s²] (default 500).
    pub max_angular_acceleration_rad_s2: f64,
    /// Largest rpm a setpoint may ask for (default 2000, the Emax's limit).
    pub max_rpm: f64,
    /// Ball material (all balls).
    pub ball: Material,
    /// Wall material.
    pub wall: Material,
    /// Neighbour-list skin as a fraction of the largest radius (default 0.2).
    pub skin_fraction: f64,
    /// Time-step limits.
    pub limits: StepLimits,
    /// Sample the occupancy/temperature grid every this many steps (0: never; default 100).
    pub grid_every: u32,
    /// Air drag on the balls (none by default).
    pub drag: Drag,
    /// Liquid bridges between balls and walls and between balls (none by default).
    pub bridge: LiquidBridge,
}

/// Drag of the air on a ball, relative to the air, which moves with the jar:
/// F = −(6π η R + ½ ρ_air C_d π R² |w|) w, w = v − v_jar (Stokes + quadratic form drag).
///
/// Units: η in Pa s, ρ_air in kg/m³, C_d dimensionless; F in N. Channel: air drag, booked as
/// −F·(v̄ − v_jar) dt; the jar's share F·v_jar dt goes to the jar's work (it moves the air).
/// Source: e.g. Clift, Grace & Weber, *Bubbles, Drops and Particles* (1978); for a sphere at
/// 10² < Re < 10⁵, C_d ≈ 0.4–0.5.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Drag {
    pub air_density_kg_m3: f64,
    pub drag_coefficient: f64,
    pub air_viscosity_pa_s: f64,
}

impl Drag {
    pub fn is_on(&self) -> bool {
        self.air_density_kg_m3 * self.drag_coefficient != 0.0 || self.air_viscosity_pa_s != 0.0
    }
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            dt: 9.5e-7,
            gravity: Vec3::new(0.0, -9.81, 0.0),
            jar: Stadium::EMAX_125ML,
            walls: WallShape::Jar,
            amplitude_m: 0.017,
            max_angular_acceleration_rad_s2: 500.0,
            max_rpm: 2000.0,
            ball: Material::STEEL_SOFT,
            wall: Material::STEEL_SOFT,
            skin_fraction: 0.2,
            limits: StepLimits::default(),
            grid_every: 100,
            drag: Drag::default(),
            bridge: LiquidBridge::OFF,
        }
    }
}

impl WorldConfig {
    /// The paper's model (Hertz–Mindlin, constant rolling torque) for these coefficients, the
    /// same set for ball–ball and ball–wall contacts.
    pub fn paper_laws(&self, c: Coefficients) -> Result<Laws<HertzMindlin>, ConfigError> {
        self.laws_with(c, HertzMindlin::from_props)
    }

    /// Ball–ball and ball–wall laws built by `make` from this configuration's materials and the
    /// coefficients.
    pub fn laws_with<L>(&self, c: Coefficients, make: impl Fn(&InteractionProps) -> L) -> Result<Laws<L>, ConfigError> {
        self.laws_per_kind(c, c, make)
    }

    /// As [`WorldConfig::laws_with`], with the wall contacts' own coefficients (the scenario's
    /// `[coefficients.ball_wall]`): ball–ball laws from `ball_ball`, ball–wall laws from
    /// `ball_wall`, each with its pair of materials.
    pub fn laws_per_kind<L>(
        &self,
        ball_ball: Coefficients,
        ball_wall: Coefficients,
        make: impl Fn(&InteractionProps) -> L,
    ) -> Result<Laws<L>, ConfigError> {
        let (bb, _) = self.interaction_props(ball_ball)?;
        let (_, bw) = self.interaction_props(ball_wall)?;
        Ok(Laws { ball_ball: make(&bb), ball_wall: make(&bw) })
    }

    /// Ball–ball and ball–wall interaction properties for these coefficients (validated).
    pub fn interaction_props(&self, c: Coefficients) -> Result<(InteractionProps, InteractionProps), ConfigError> {
        c.validate("coefficients")?;
        self.ball.validate("ball")?;
        self.wall.validate("wall")?;
        Ok((InteractionProps::new(&self.ball, &self.ball, c), InteractionProps::new(&self.ball, &self.wall, c)))
    }

    /// The impact speed the Hertz-time check uses [m/s].
    pub fn max_impact_speed(&self) -> f64 {
        if self.limits.max_impact_speed_m_s > 0.0 {
            self.limits.max_impact_speed_m_s
        } else {
            2.0 * self.amplitude_m * crate::jar::rpm_to_rad_s(self.max_rpm) + 1.0
        }
    }

    /// Checks the time step against a ball of radius r: dt ≤ f_R T_R and t_H / dt ≥ n_min, for
    /// ball–ball and ball–wall impacts at the largest expected speed.
    pub fn check_time_step(&self, radius: f64) -> Result<(), ConfigError> {
        let b = &self.ball;
        let t_r = rayleigh_time(radius, b.density_kg_m3, b.shear_modulus(), b.poisson_ratio);
        let m = b.density_kg_m3 * 4.0 / 3.0 * PI * radius * radius * radius;
        let v = self.max_impact_speed();
        let t_bb = hertz_time(0.5 * m, 0.5 * radius, effective_youngs(b, b), v);
        let t_bw = hertz_time(m, radius, effective_youngs(b, &self.wall), v);
        let t_h = if t_bb < t_bw { t_bb } else { t_bw };
        let l = &self.limits;
        if !(self.dt <= l.max_rayleigh_fraction * t_r && t_h / self.dt >= l.min_steps_per_contact) {
            return Err(ConfigError::TimeStepTooLarge {
                dt: self.dt,
                rayleigh_time: t_r,
                max_rayleigh_fraction: l.max_rayleigh_fraction,
                hertz_time: t_h,
                min_steps_per_contact: l.min_steps_per_contact,
                impact_speed: v,
            });
        }
        Ok(())
    }

    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        let pos = |key, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::Invalid { what: "world", key, value: v, expected: "finite and > 0" })
            }
        };
        pos("dt", self.dt)?;
        if !(self.amplitude_m.is_finite() && self.amplitude_m >= 0.0) {
            return Err(ConfigError::Invalid {
                what: "world",
                key: "amplitude_m",
                value: self.amplitude_m,
                expected: "finite and >= 0",
            });
        }
        pos("max_angular_acceleration_rad_s2", self.max_angular_acceleration_rad_s2)?;
        pos("max_rpm", self.max_rpm)?;
        pos("skin_fraction", self.skin_fraction)?;
        pos("max_rayleigh_fraction", self.limits.max_rayleigh_fraction)?;
        pos("min_steps_per_contact", self.limits.min_steps_per_contact)?;
        let v = self.limits.max_impact_speed_m_s;
        if !(v.is_finite() && v >= 0.0) {
            return Err(ConfigError::Invalid {
                what: "world",
                key: "max_impact_speed_m_s",
                value: v,
                expected: "finite and >= 0",
            });
        }
        for (key, g) in [("gravity.x", self.gravity.x), ("gravity.y", self.gravity.y), ("gravity.z", self.gravity.z)] {
            if !g.is_finite() {
                return Err(ConfigError::Invalid { what: "world", key, value: g, expected: "finite" });
            }
        }
        for (key, v) in [
            ("drag.air_density_kg_m3", self.drag.air_density_kg_m3),
            ("drag.drag_coefficient", self.drag.drag_coefficient),
            ("drag.air_viscosity_pa_s", self.drag.air_viscosity_pa_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::Invalid { what: "world", key, value: v, expected: "finite and >= 0" });
            }
        }
        self.bridge.validate()?;
        self.jar.validate()?;
        self.ball.validate("ball")?;
        pos("ball.density_kg_m3", self.ball.density_kg_m3)?;
        self.wall.validate("wall")?;
        Ok(())
    }
}

/// Initial state of one ball.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BallInit {
    /// Centre [m], lab frame.
    pub position: Vec3,
    pub velocity: Vec3,
    pub angular_velocity: Vec3,
    pub radius: f64,
}
