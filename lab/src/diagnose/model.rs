//! The models `diagnose` simulates: the baseline (Hertz–Mindlin, constant rolling torque) and
//! the baseline with one extension of the cause vocabulary, their fitted parameters, and the
//! extended model as a scenario fragment (`[coefficients]` and `[model]`).

use millstone_kernel::law::dynamic::{NormalModel, RollingModel};
use millstone_kernel::law::lubrication::CRITICAL_STOKES_DEFAULT;
use millstone_kernel::law::{
    AdhesiveHertz, Conventions, CoulombCap, DynLaw, FrictionLoad, Laws, LiquidBridge, LubricatedHertz, PlasticHertz, RollingLever, RollingTwist,
    ViscoelasticHertz, ViscousRolling,
};
use millstone_kernel::{Coefficients, ConfigError, Drag, WorldConfig};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Air at 20 °C and 1 atm: the density the `air_drag` candidate keeps fixed while it fits the
/// quadratic (C_d) and the linear (Stokes, 6π μ R) coefficient; still air's viscosity, for
/// comparison with the fitted μ.
pub const AIR_DENSITY_KG_M3: f64 = 1.204;
pub const AIR_VISCOSITY_PA_S: f64 = 1.81e-5;

/// The film geometry of the `lubrication` cause's liquid-bridge form, as fractions of the ball's
/// radius R (the data of a rig determine the viscous momentum a bridge takes, μ times the
/// geometry's log factors, not the geometry: only μ is fitted, and it is the effective viscosity
/// of this geometry). The bridge forms at contact (film thickness 0, as LIGGGHTS'
/// `easo/capillary/viscous`), the viscous force's smallest gap is 0.01 R (LIGGGHTS'
/// `minSeparationDistanceRatio` of 0.01 R*), and it ruptures at 0.1 R (0.5 mm for a 10 mm ball:
/// (1 + θ/2) V^{1/3} for a bridge of about 0.1 mm³, Lian et al. 1993).
pub const BRIDGE_FILM_THICKNESS_R: f64 = 0.0;
pub const BRIDGE_MIN_GAP_R: f64 = 0.01;
pub const BRIDGE_RUPTURE_DISTANCE_R: f64 = 0.1;

/// The liquid bridge of the `lubrication` cause's force-law form for a ball of radius `radius_m`:
/// viscosity μ [Pa s] with the film geometry above, no capillary force.
pub fn rig_bridge(viscosity_pa_s: f64, radius_m: f64) -> LiquidBridge {
    LiquidBridge::viscous(viscosity_pa_s, BRIDGE_FILM_THICKNESS_R * radius_m, BRIDGE_RUPTURE_DISTANCE_R * radius_m, BRIDGE_MIN_GAP_R * radius_m)
}

/// The contract's cause vocabulary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cause {
    None,
    Misfit,
    RestitutionVelocity,
    RollingViscous,
    Adhesion,
    Lubrication,
    AirDrag,
    Unexplained,
}

impl Cause {
    /// The candidates `diagnose` fits, in report order.
    pub const CANDIDATES: [Cause; 6] =
        [Cause::Misfit, Cause::RestitutionVelocity, Cause::RollingViscous, Cause::Adhesion, Cause::Lubrication, Cause::AirDrag];

    pub fn word(self) -> &'static str {
        match self {
            Cause::None => "none",
            Cause::Misfit => "misfit",
            Cause::RestitutionVelocity => "restitution_velocity",
            Cause::RollingViscous => "rolling_viscous",
            Cause::Adhesion => "adhesion",
            Cause::Lubrication => "lubrication",
            Cause::AirDrag => "air_drag",
            Cause::Unexplained => "unexplained",
        }
    }

    pub fn from_word(w: &str) -> Option<Cause> {
        [
            Cause::None,
            Cause::Misfit,
            Cause::RestitutionVelocity,
            Cause::RollingViscous,
            Cause::Adhesion,
            Cause::Lubrication,
            Cause::AirDrag,
            Cause::Unexplained,
        ]
        .into_iter()
        .find(|c| c.word() == w)
    }
}

impl fmt::Display for Cause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.word())
    }
}

/// What the baseline is extended with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Extension {
    None,
    /// Viscoelastic Hertz ([`ViscoelasticHertz`]), dissipative constant A [s]; replaces the
    /// constant-restitution dashpot of the normal force.
    RestitutionVelocity { dissipative_constant_s: f64 },
    /// Thornton's elastic–perfectly plastic contact ([`PlasticHertz`]), limiting pressure p_y
    /// [Pa]: the plastic form of `restitution_velocity` (e ∝ v^−1/4 above yield).
    RestitutionPlastic { yield_pressure_pa: f64 },
    /// Viscous rolling torque ([`ViscousRolling`]), η_r [s/m], on top of μ_r.
    RollingViscous { viscosity_s_m: f64 },
    /// JKR adhesion hysteresis ([`AdhesiveHertz`]), work of adhesion w [J/m²].
    Adhesion { work_of_adhesion_j_m2: f64 },
    /// Viscous film ([`LubricatedHertz`]), μ_f [Pa s] at critical Stokes number St_c: the
    /// restitution form of `lubrication` (the film's momentum loss set at first touch).
    Lubrication { film_viscosity_pa_s: f64, critical_stokes: f64 },
    /// A liquid bridge ([`LiquidBridge`], the world's bridge stage): the force-law form of
    /// `lubrication`, a viscous normal force 6π μ R*² V_n / d across the film before, in and
    /// after contact, until the bridge ruptures (and the capillary force, if γ > 0).
    LiquidBridge(LiquidBridge),
    /// The kernel's air drag ([`Drag`]), F = −(6π μ R + ½ ρ C_d π R² |v|) v: the quadratic
    /// coefficient C_d with air's density and the linear one through an effective viscosity μ,
    /// both free.
    AirDrag { drag_coefficient: f64, air_density_kg_m3: f64, air_viscosity_pa_s: f64 },
}

/// A model of the rig: the baseline coefficients and at most one extension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelSpec {
    pub coefficients: Coefficients,
    pub extension: Extension,
}

impl ModelSpec {
    pub fn baseline(c: Coefficients) -> ModelSpec {
        ModelSpec { coefficients: c, extension: Extension::None }
    }

    /// The candidate of `cause` at its starting point (extension parameter at `value`).
    pub fn with(c: Coefficients, cause: Cause, value: f64) -> ModelSpec {
        let extension = match cause {
            Cause::RestitutionVelocity => Extension::RestitutionVelocity { dissipative_constant_s: value },
            Cause::RollingViscous => Extension::RollingViscous { viscosity_s_m: value },
            Cause::Adhesion => Extension::Adhesion { work_of_adhesion_j_m2: value },
            Cause::Lubrication => Extension::Lubrication { film_viscosity_pa_s: value, critical_stokes: CRITICAL_STOKES_DEFAULT },
            Cause::AirDrag => Extension::AirDrag {
                drag_coefficient: value,
                air_density_kg_m3: AIR_DENSITY_KG_M3,
                air_viscosity_pa_s: 0.0,
            },
            _ => Extension::None,
        };
        ModelSpec { coefficients: c, extension }
    }

    /// Ball–ball and ball–wall laws for a world of this configuration (the mill's `DynLaw`).
    pub fn laws(&self, cfg: &WorldConfig) -> Result<Laws<DynLaw>, ConfigError> {
        let ext = self.extension;
        cfg.laws_with(self.coefficients, |p| {
            let mut l = DynLaw::paper(p);
            match ext {
                Extension::RestitutionVelocity { dissipative_constant_s } => {
                    l.normal = NormalModel::Viscoelastic(ViscoelasticHertz::from_props(p, dissipative_constant_s))
                }
                Extension::RestitutionPlastic { yield_pressure_pa } => l.normal = NormalModel::Plastic(PlasticHertz::from_props(p, yield_pressure_pa)),
                Extension::RollingViscous { viscosity_s_m } => l.rolling = RollingModel::Viscous(ViscousRolling::from_props(p, viscosity_s_m)),
                Extension::Adhesion { work_of_adhesion_j_m2 } => {
                    l.normal = NormalModel::Adhesive(AdhesiveHertz::from_props(p, work_of_adhesion_j_m2))
                }
                Extension::Lubrication { film_viscosity_pa_s, critical_stokes } => {
                    l.normal = NormalModel::Lubricated(LubricatedHertz::from_props(p, film_viscosity_pa_s, critical_stokes))
                }
                Extension::AirDrag { .. } | Extension::LiquidBridge(_) | Extension::None => {}
            }
            l
        })
    }

    /// The liquid bridge of the model (none unless the bridge form of `lubrication`).
    pub fn bridge(&self) -> LiquidBridge {
        match self.extension {
            Extension::LiquidBridge(b) => b,
            _ => LiquidBridge::OFF,
        }
    }

    /// The air drag of the model (none unless `air_drag`).
    pub fn drag(&self) -> Drag {
        match self.extension {
            Extension::AirDrag { drag_coefficient, air_density_kg_m3, air_viscosity_pa_s } => {
                Drag { air_density_kg_m3, drag_coefficient, air_viscosity_pa_s }
            }
            _ => Drag::default(),
        }
    }

    /// The value of a parameter.
    pub fn get(&self, p: Param) -> f64 {
        let c = &self.coefficients;
        match (p, self.extension) {
            (Param::Restitution, _) => c.restitution,
            (Param::SlidingFriction, _) => c.sliding_friction,
            (Param::RollingFriction, _) => c.rolling_friction,
            (Param::DissipativeConstant, Extension::RestitutionVelocity { dissipative_constant_s }) => dissipative_constant_s,
            (Param::YieldPressure, Extension::RestitutionPlastic { yield_pressure_pa }) => yield_pressure_pa,
            (Param::RollingViscosity, Extension::RollingViscous { viscosity_s_m }) => viscosity_s_m,
            (Param::WorkOfAdhesion, Extension::Adhesion { work_of_adhesion_j_m2 }) => work_of_adhesion_j_m2,
            (Param::FilmViscosity, Extension::Lubrication { film_viscosity_pa_s, .. }) => film_viscosity_pa_s,
            (Param::BridgeViscosity, Extension::LiquidBridge(b)) => b.viscosity_pa_s,
            (Param::DragCoefficient, Extension::AirDrag { drag_coefficient, .. }) => drag_coefficient,
            (Param::AirViscosity, Extension::AirDrag { air_viscosity_pa_s, .. }) => air_viscosity_pa_s,
            _ => f64::NAN,
        }
    }

    /// Sets a parameter (ignored when the model does not have it).
    pub fn set(&mut self, p: Param, v: f64) {
        let c = &mut self.coefficients;
        match (p, &mut self.extension) {
            (Param::Restitution, _) => c.restitution = v,
            (Param::SlidingFriction, _) => c.sliding_friction = v,
            (Param::RollingFriction, _) => c.rolling_friction = v,
            (Param::DissipativeConstant, Extension::RestitutionVelocity { dissipative_constant_s }) => *dissipative_constant_s = v,
            (Param::YieldPressure, Extension::RestitutionPlastic { yield_pressure_pa }) => *yield_pressure_pa = v,
            (Param::RollingViscosity, Extension::RollingViscous { viscosity_s_m }) => *viscosity_s_m = v,
            (Param::WorkOfAdhesion, Extension::Adhesion { work_of_adhesion_j_m2 }) => *work_of_adhesion_j_m2 = v,
            (Param::FilmViscosity, Extension::Lubrication { film_viscosity_pa_s, .. }) => *film_viscosity_pa_s = v,
            (Param::BridgeViscosity, Extension::LiquidBridge(b)) => b.viscosity_pa_s = v,
            (Param::DragCoefficient, Extension::AirDrag { drag_coefficient, .. }) => *drag_coefficient = v,
            (Param::AirViscosity, Extension::AirDrag { air_viscosity_pa_s, .. }) => *air_viscosity_pa_s = v,
            _ => {}
        }
    }

    /// The scenario fragment `millstone run` needs for this model: `[coefficients]` and, with an
    /// extension, `[model]` in the schema of [`ModelSection`].
    pub fn fragment(&self) -> ScenarioFragment {
        let c = self.coefficients;
        let mut m = ModelSection::default();
        match self.extension {
            Extension::None => {}
            Extension::RestitutionVelocity { dissipative_constant_s } => {
                m.normal = Some(NormalSection::Viscoelastic { dissipative_constant_s })
            }
            Extension::RestitutionPlastic { yield_pressure_pa } => m.normal = Some(NormalSection::Plastic { yield_pressure_pa }),
            Extension::RollingViscous { viscosity_s_m } => m.rolling = Some(RollingSection::Viscous { viscosity_s_m }),
            Extension::Adhesion { work_of_adhesion_j_m2 } => m.normal = Some(NormalSection::Adhesive { work_of_adhesion_j_m2 }),
            Extension::Lubrication { film_viscosity_pa_s, critical_stokes } => {
                m.normal = Some(NormalSection::Lubricated { film_viscosity_pa_s, critical_stokes })
            }
            Extension::AirDrag { drag_coefficient, air_density_kg_m3, air_viscosity_pa_s } => {
                m.drag = Some(DragSection { air_density_kg_m3, drag_coefficient, air_viscosity_pa_s })
            }
            Extension::LiquidBridge(b) => m.bridge = Some(BridgeSection::of(&b)),
        }
        ScenarioFragment {
            coefficients: FragmentCoefficients {
                restitution: c.restitution,
                sliding_friction: c.sliding_friction,
                rolling_friction: c.rolling_friction,
            },
            model: if m == ModelSection::default() { None } else { Some(m) },
        }
    }
}

/// A fitted parameter of a candidate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Param {
    Restitution,
    SlidingFriction,
    RollingFriction,
    DissipativeConstant,
    RollingViscosity,
    WorkOfAdhesion,
    FilmViscosity,
    DragCoefficient,
    /// The linear drag's effective viscosity μ (F = −6π μ R v).
    AirViscosity,
    /// Thornton's limiting contact pressure p_y.
    YieldPressure,
    /// The liquid bridge's viscosity μ (its force-law form of `lubrication`).
    BridgeViscosity,
}

impl Param {
    pub const ALL: [Param; 11] = [
        Param::Restitution,
        Param::SlidingFriction,
        Param::RollingFriction,
        Param::DissipativeConstant,
        Param::RollingViscosity,
        Param::WorkOfAdhesion,
        Param::FilmViscosity,
        Param::DragCoefficient,
        Param::AirViscosity,
        Param::YieldPressure,
        Param::BridgeViscosity,
    ];

    /// The report's key (unit in the name).
    pub fn key(self) -> &'static str {
        match self {
            Param::Restitution => "restitution",
            Param::SlidingFriction => "sliding_friction",
            Param::RollingFriction => "rolling_friction",
            Param::DissipativeConstant => "dissipative_constant_s",
            Param::RollingViscosity => "rolling_viscosity_s_m",
            Param::WorkOfAdhesion => "work_of_adhesion_j_m2",
            Param::FilmViscosity => "film_viscosity_pa_s",
            Param::DragCoefficient => "drag_coefficient",
            Param::AirViscosity => "air_viscosity_pa_s",
            Param::YieldPressure => "yield_pressure_pa",
            Param::BridgeViscosity => "bridge_viscosity_pa_s",
        }
    }

    /// A natural scale: the fit works in units of it, identifiability is judged against it.
    pub fn scale(self) -> f64 {
        match self {
            Param::Restitution => 0.05,
            Param::SlidingFriction => 0.05,
            Param::RollingFriction => 0.005,
            Param::DissipativeConstant => 1e-5,
            Param::RollingViscosity => 0.05,
            Param::WorkOfAdhesion => 50.0,
            Param::FilmViscosity => 0.05,
            Param::DragCoefficient => 2.0,
            Param::AirViscosity => 0.002,
            Param::YieldPressure => 1e6,
            Param::BridgeViscosity => 0.05,
        }
    }

    /// Physical bounds.
    pub fn bounds(self) -> (f64, f64) {
        match self {
            Param::Restitution => (0.01, 1.0),
            Param::SlidingFriction => (0.0, 3.0),
            Param::RollingFriction => (0.0, 1.0),
            Param::DissipativeConstant => (0.0, 1e-3),
            Param::RollingViscosity => (0.0, 20.0),
            Param::WorkOfAdhesion => (0.0, 1e5),
            Param::FilmViscosity => (0.0, 100.0),
            Param::DragCoefficient => (0.0, 5000.0),
            Param::AirViscosity => (0.0, 10.0),
            Param::YieldPressure => (1e5, 1e9),
            Param::BridgeViscosity => (0.0, 100.0),
        }
    }

    /// Values a coarse scan tries before the least-squares fit starts (extension parameters).
    pub fn scan(self) -> &'static [f64] {
        match self {
            Param::DissipativeConstant => &[3e-6, 1e-5, 2.5e-5, 5e-5, 1e-4, 2e-4],
            Param::RollingViscosity => &[0.02, 0.08, 0.25, 0.8, 2.5],
            Param::WorkOfAdhesion => &[30.0, 100.0, 250.0, 500.0, 1000.0, 2500.0],
            Param::FilmViscosity => &[0.02, 0.06, 0.15, 0.3, 0.6, 1.5],
            Param::DragCoefficient => &[1.0, 4.0, 12.0, 35.0, 100.0, 300.0],
            Param::AirViscosity => &[3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1],
            Param::YieldPressure => &[3e6, 6e6, 1.2e7, 2.5e7, 5e7, 1e8],
            Param::BridgeViscosity => &[0.01, 0.03, 0.1, 0.3, 1.0, 3.0],
            _ => &[],
        }
    }
}

/// The parameters of an extension (its own, beyond the lab's coefficients).
pub fn extension_params_of(e: &Extension) -> Vec<Param> {
    match e {
        Extension::RestitutionPlastic { .. } => vec![Param::YieldPressure],
        Extension::RestitutionVelocity { .. } => vec![Param::DissipativeConstant],
        Extension::RollingViscous { .. } => vec![Param::RollingViscosity],
        Extension::Adhesion { .. } => vec![Param::WorkOfAdhesion],
        Extension::Lubrication { .. } => vec![Param::FilmViscosity],
        Extension::LiquidBridge(_) => vec![Param::BridgeViscosity],
        Extension::AirDrag { .. } => vec![Param::DragCoefficient, Param::AirViscosity],
        Extension::None => vec![],
    }
}

/// The extension parameters of a cause in its first form (none for `misfit`): air drag has a
/// quadratic and a linear coefficient, each free (either alone, or both, is a physical form);
/// `restitution_velocity` has a second, plastic form ([`Extension::RestitutionPlastic`]).
pub fn extension_params(cause: Cause) -> Vec<Param> {
    match cause {
        Cause::RestitutionVelocity => vec![Param::DissipativeConstant],
        Cause::RollingViscous => vec![Param::RollingViscosity],
        Cause::Adhesion => vec![Param::WorkOfAdhesion],
        Cause::Lubrication => vec![Param::FilmViscosity],
        Cause::AirDrag => vec![Param::DragCoefficient, Param::AirViscosity],
        _ => vec![],
    }
}

/// The baseline coefficients a candidate refits along with its extension: all three, except the
/// restitution when the extension replaces the constant-restitution dashpot.
pub fn refitted_coefficients(cause: Cause) -> Vec<Param> {
    match cause {
        Cause::RestitutionVelocity => vec![Param::SlidingFriction, Param::RollingFriction],
        _ => vec![Param::Restitution, Param::SlidingFriction, Param::RollingFriction],
    }
}

// ----------------------------------------------------------------------------------- fragment

/// The scenario fragment `--model-out` writes: `[coefficients]` (what `millstone run` reads
/// today) and `[model]` (the extension, in the schema this module proposes for the scenario).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFragment {
    pub coefficients: FragmentCoefficients,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelSection>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FragmentCoefficients {
    pub restitution: f64,
    pub sliding_friction: f64,
    pub rolling_friction: f64,
}

/// `[model]`: the contact laws and body forces beyond the paper's, for a scenario. Proposed
/// addition to `Scenario` (`#[serde(default)] pub model: Option<ModelSection>`); every slot
/// left out keeps the paper's law.
///
/// ```toml
/// [model.normal]            # law = "hertz" | "viscoelastic" | "plastic" | "lubricated" | "adhesive"
/// law = "viscoelastic"
/// dissipative_constant_s = 3.1e-5
/// [model.rolling]           # law = "constant" | "viscous"
/// law = "viscous"
/// viscosity_s_m = 0.4
/// [model.drag]
/// air_density_kg_m3 = 1.204
/// drag_coefficient = 0.47
/// air_viscosity_pa_s = 1.81e-5
/// [model.bridge]            # liquid bridges ([`BridgeSection`])
/// viscosity_pa_s = 0.05
/// film_thickness_m = 0.0
/// rupture_distance_m = 5e-4
/// min_gap_m = 5e-5
/// ```
///
/// and the contact conventions (`millstone_kernel::law::Conventions`, each documented on the law
/// that implements it), as a preset and per key, an explicit key overriding the preset:
///
/// ```toml
/// [model]
/// conventions = "liggghts"             # "paper" (default) | "liggghts"
/// friction_load = "elastic"            # "elastic" (K_n δ) | "total" (|F_n| with damping)
/// coulomb_cap = "spring_and_damping"   # "spring_and_damping" | "spring"
/// rolling_lever = "radius"             # "radius" (R_i) | "reduced_radius" (R*)
/// rolling_twist = "resist"             # "resist" (twisting braked too) | "none" (rolling part only)
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSection {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conventions: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_load: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coulomb_cap: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_lever: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_twist: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<NormalSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling: Option<RollingSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag: Option<DragSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bridge: Option<BridgeSection>,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "snake_case", deny_unknown_fields)]
pub enum NormalSection {
    /// The paper's Hertz law (restitution from `[coefficients]`).
    Hertz,
    /// [`ViscoelasticHertz`].
    Viscoelastic { dissipative_constant_s: f64 },
    /// [`PlasticHertz`] (Thornton's elastic–perfectly plastic contact).
    Plastic { yield_pressure_pa: f64 },
    /// [`LubricatedHertz`] (dry restitution from `[coefficients]`).
    Lubricated { film_viscosity_pa_s: f64, critical_stokes: f64 },
    /// [`AdhesiveHertz`] (restitution from `[coefficients]`).
    Adhesive { work_of_adhesion_j_m2: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "snake_case", deny_unknown_fields)]
pub enum RollingSection {
    /// Eq. (16) (μ_r from `[coefficients]`).
    Constant,
    /// [`ViscousRolling`] (μ_r from `[coefficients]`).
    Viscous { viscosity_s_m: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DragSection {
    pub air_density_kg_m3: f64,
    pub drag_coefficient: f64,
    pub air_viscosity_pa_s: f64,
}

/// `[model.bridge]`: liquid bridges between the balls and the walls and between balls
/// ([`LiquidBridge`]; the world's bridge stage, analytic walls only). Every key in SI units;
/// the capillary keys may be left out (no capillary force).
///
/// | key | meaning | bounds |
/// | --- | --- | --- |
/// | `viscosity_pa_s` | liquid viscosity μ | ≥ 0 |
/// | `film_thickness_m` | gap at which a bridge forms on approach (0: at contact) | ≥ 0, ≤ `rupture_distance_m` |
/// | `rupture_distance_m` | gap at which it breaks, ≈ (1 + θ/2) V^{1/3} | > 0 |
/// | `min_gap_m` | smallest gap of the viscous force (roughness; also in contact) | > 0 |
/// | `surface_tension_n_m` | γ of the capillary force (default 0: none) | ≥ 0 |
/// | `contact_angle_rad` | θ (default 0) | [0, π/2] |
/// | `liquid_volume_m3` | V of one bridge (needed with γ > 0) | > 0 |
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeSection {
    pub viscosity_pa_s: f64,
    pub film_thickness_m: f64,
    pub rupture_distance_m: f64,
    pub min_gap_m: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub surface_tension_n_m: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub contact_angle_rad: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub liquid_volume_m3: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl BridgeSection {
    pub fn of(b: &LiquidBridge) -> BridgeSection {
        BridgeSection {
            viscosity_pa_s: b.viscosity_pa_s,
            film_thickness_m: b.film_thickness_m,
            rupture_distance_m: b.rupture_distance_m,
            min_gap_m: b.min_gap_m,
            surface_tension_n_m: b.surface_tension_n_m,
            contact_angle_rad: b.contact_angle_rad,
            liquid_volume_m3: b.liquid_volume_m3,
        }
    }

    pub fn bridge(&self) -> LiquidBridge {
        LiquidBridge {
            viscosity_pa_s: self.viscosity_pa_s,
            film_thickness_m: self.film_thickness_m,
            rupture_distance_m: self.rupture_distance_m,
            min_gap_m: self.min_gap_m,
            surface_tension_n_m: self.surface_tension_n_m,
            contact_angle_rad: self.contact_angle_rad,
            liquid_volume_m3: self.liquid_volume_m3,
        }
    }
}

impl ModelSection {
    /// Checks every value; `Err((key, message))`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, v: f64, ok: bool, e: &str| -> Result<(), (String, String)> {
            if v.is_finite() && ok { Ok(()) } else { Err((format!("model.{k}"), format!("{v} is not {e}"))) }
        };
        match self.normal {
            Some(NormalSection::Viscoelastic { dissipative_constant_s: a }) => bad("normal.dissipative_constant_s", a, a >= 0.0, "finite and >= 0")?,
            Some(NormalSection::Plastic { yield_pressure_pa: y }) => bad("normal.yield_pressure_pa", y, y > 0.0, "finite and > 0")?,
            Some(NormalSection::Lubricated { film_viscosity_pa_s: m, critical_stokes: s }) => {
                bad("normal.film_viscosity_pa_s", m, m >= 0.0, "finite and >= 0")?;
                bad("normal.critical_stokes", s, s > 0.0, "finite and > 0")?;
            }
            Some(NormalSection::Adhesive { work_of_adhesion_j_m2: w }) => bad("normal.work_of_adhesion_j_m2", w, w >= 0.0, "finite and >= 0")?,
            Some(NormalSection::Hertz) | None => {}
        }
        if let Some(RollingSection::Viscous { viscosity_s_m: v }) = self.rolling {
            bad("rolling.viscosity_s_m", v, v >= 0.0, "finite and >= 0")?;
        }
        if let Some(d) = self.drag {
            bad("drag.air_density_kg_m3", d.air_density_kg_m3, d.air_density_kg_m3 >= 0.0, "finite and >= 0")?;
            bad("drag.drag_coefficient", d.drag_coefficient, d.drag_coefficient >= 0.0, "finite and >= 0")?;
            bad("drag.air_viscosity_pa_s", d.air_viscosity_pa_s, d.air_viscosity_pa_s >= 0.0, "finite and >= 0")?;
        }
        if let Some(b) = self.bridge {
            if let Err(millstone_kernel::ConfigError::Invalid { key, value, expected, .. }) = b.bridge().validate() {
                return Err((format!("model.bridge.{key}"), format!("{value} is not {expected}")));
            }
            if !b.bridge().is_on() {
                return Err(("model.bridge".into(), "a bridge needs viscosity_pa_s > 0 or surface_tension_n_m > 0".into()));
            }
        }
        Ok(())
    }

    /// The contact conventions: the preset, then each explicit key over it.
    /// `Err((key, value, expected))` for a word that is not one of the key's.
    pub fn conventions(&self) -> Result<Conventions, (String, String, String)> {
        fn pick<T: Copy>(key: &str, v: &Option<String>, words: &[(&str, T)], dflt: T) -> Result<T, (String, String, String)> {
            let Some(w) = v else { return Ok(dflt) };
            words.iter().find(|(n, _)| n == w).map(|(_, t)| *t).ok_or_else(|| {
                let expected = words.iter().map(|(n, _)| format!("\"{n}\"")).collect::<Vec<_>>().join(" or ");
                (format!("model.{key}"), format!("\"{w}\""), expected)
            })
        }
        let base = pick("conventions", &self.conventions, &[("paper", Conventions::PAPER), ("liggghts", Conventions::LIGGGHTS)], Conventions::PAPER)?;
        Ok(Conventions {
            friction_load: pick("friction_load", &self.friction_load, &[("elastic", FrictionLoad::Elastic), ("total", FrictionLoad::Total)], base.friction_load)?,
            coulomb_cap: pick(
                "coulomb_cap",
                &self.coulomb_cap,
                &[("spring_and_damping", CoulombCap::SpringAndDamping), ("spring", CoulombCap::Spring)],
                base.coulomb_cap,
            )?,
            rolling_lever: pick(
                "rolling_lever",
                &self.rolling_lever,
                &[("radius", RollingLever::Radius), ("reduced_radius", RollingLever::ReducedRadius)],
                base.rolling_lever,
            )?,
            rolling_twist: pick("rolling_twist", &self.rolling_twist, &[("resist", RollingTwist::Resist), ("none", RollingTwist::None)], base.rolling_twist)?,
        })
    }

    /// The run-time laws of this model for a world configuration and coefficients (the same
    /// for both kinds of contact).
    pub fn laws(&self, cfg: &WorldConfig, c: Coefficients) -> Result<Laws<DynLaw>, ConfigError> {
        self.laws_per_kind(cfg, c, c)
    }

    /// The run-time laws of this model with the wall contacts' own coefficients, with its
    /// conventions (the paper's when a word is not valid: [`ModelSection::conventions`] is
    /// checked when the scenario is read).
    pub fn laws_per_kind(&self, cfg: &WorldConfig, c: Coefficients, c_wall: Coefficients) -> Result<Laws<DynLaw>, ConfigError> {
        let (normal, rolling) = (self.normal, self.rolling);
        let conv = self.conventions().unwrap_or_default();
        cfg.laws_per_kind(c, c_wall, |p| {
            let mut l = DynLaw::paper(p);
            match normal {
                Some(NormalSection::Viscoelastic { dissipative_constant_s }) => {
                    l.normal = NormalModel::Viscoelastic(ViscoelasticHertz::from_props(p, dissipative_constant_s))
                }
                Some(NormalSection::Plastic { yield_pressure_pa }) => l.normal = NormalModel::Plastic(PlasticHertz::from_props(p, yield_pressure_pa)),
                Some(NormalSection::Lubricated { film_viscosity_pa_s, critical_stokes }) => {
                    l.normal = NormalModel::Lubricated(LubricatedHertz::from_props(p, film_viscosity_pa_s, critical_stokes))
                }
                Some(NormalSection::Adhesive { work_of_adhesion_j_m2 }) => {
                    l.normal = NormalModel::Adhesive(AdhesiveHertz::from_props(p, work_of_adhesion_j_m2))
                }
                Some(NormalSection::Hertz) | None => {}
            }
            if let Some(RollingSection::Viscous { viscosity_s_m }) = rolling {
                l.rolling = RollingModel::Viscous(ViscousRolling::from_props(p, viscosity_s_m));
            }
            l.with_conventions(conv)
        })
    }

    /// The liquid bridges of this model (none unless `[model.bridge]`).
    pub fn bridge(&self) -> LiquidBridge {
        self.bridge.map(|b| b.bridge()).unwrap_or(LiquidBridge::OFF)
    }

    /// The body force of this model (no drag unless `[model.drag]`).
    pub fn drag(&self) -> Drag {
        self.drag
            .map(|d| Drag { air_density_kg_m3: d.air_density_kg_m3, drag_coefficient: d.drag_coefficient, air_viscosity_pa_s: d.air_viscosity_pa_s })
            .unwrap_or_default()
    }
}

impl ScenarioFragment {
    /// The fragment as TOML with a comment header.
    pub fn to_toml(&self, header: &str) -> String {
        let body = toml::to_string(self).expect("a fragment serialises to TOML");
        let mut s = String::new();
        for l in header.lines() {
            s.push_str("# ");
            s.push_str(l);
            s.push('\n');
        }
        s.push('\n');
        s.push_str(&body);
        s
    }
}
