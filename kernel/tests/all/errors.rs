//! Bad input is refused with an error that says what and why; `step` never panics and reports a
//! non-finite state, a full contact table or an escaped ball with ball and step.

use millstone_kernel::law::{CohesionLaw, CohesionOutput, Composite, Kinematics, Laws, NormalOutput};
use millstone_kernel::material::Material;
use millstone_kernel::{
    BallInit, Coefficients, CommandError, ConfigError, HertzMindlin, StepError, Vec3, World, WorldConfig,
};

type Small = World<4, 2, HertzMindlin>;

fn cfg() -> WorldConfig {
    WorldConfig::default()
}
fn at(x: f64, y: f64, z: f64, r: f64) -> BallInit {
    BallInit { position: Vec3::new(0.017 + x, y, z), radius: r, ..BallInit::default() }
}

#[test]
fn ball_capacity_exceeded() {
    let c = cfg();
    let mut w = Small::new(c, c.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap();
    for k in 0..4 {
        w.add_ball(at(-0.02 + 0.012 * k as f64, 0.0, 0.0, 0.005)).unwrap();
    }
    let e = w.add_ball(at(0.0, 0.0, 0.015, 0.005)).unwrap_err();
    assert_eq!(e, ConfigError::BallCapacity { capacity: 4 });
    assert!(e.to_string().contains("at most 4 balls"));
}

#[test]
fn non_physical_parameters() {
    let c = cfg();
    let bad_coeffs = [
        (Coefficients { restitution: 0.0, ..Coefficients::CALIBRATED }, "restitution"),
        (Coefficients { restitution: 1.2, ..Coefficients::CALIBRATED }, "restitution"),
        (Coefficients { restitution: f64::NAN, ..Coefficients::CALIBRATED }, "restitution"),
        (Coefficients { sliding_friction: -0.1, ..Coefficients::CALIBRATED }, "sliding_friction"),
        (Coefficients { rolling_friction: f64::INFINITY, ..Coefficients::CALIBRATED }, "rolling_friction"),
    ];
    for (k, key) in bad_coeffs {
        let e = c.paper_laws(k).unwrap_err();
        assert!(e.to_string().contains(key), "{e}");
    }
    let bad_cfgs = [
        (WorldConfig { dt: 0.0, ..c }, "dt"),
        (WorldConfig { dt: f64::NAN, ..c }, "dt"),
        (WorldConfig { ball: Material { poisson_ratio: 0.5, ..c.ball }, ..c }, "poisson_ratio"),
        (WorldConfig { wall: Material { poisson_ratio: -0.1, ..c.wall }, ..c }, "poisson_ratio"),
        (WorldConfig { ball: Material { youngs_modulus_pa: -1.0, ..c.ball }, ..c }, "youngs_modulus_pa"),
        (WorldConfig { ball: Material { density_kg_m3: 0.0, ..c.ball }, ..c }, "density"),
        (WorldConfig { gravity: Vec3::new(0.0, f64::NAN, 0.0), ..c }, "gravity.y"),
        (WorldConfig { amplitude_m: -0.01, ..c }, "amplitude_m"),
    ];
    let laws = c.paper_laws(Coefficients::CALIBRATED).unwrap();
    for (bad, key) in bad_cfgs {
        let e = Small::new(bad, laws).err().expect("must be refused");
        assert!(e.to_string().contains(key), "expected {key} in: {e}");
    }
    let mut w = Small::new(c, laws).unwrap();
    for r in [0.0, -0.001, f64::NAN] {
        let e = w.add_ball(at(0.0, 0.0, 0.0, r)).unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
    }
    let e = w.add_ball(BallInit { velocity: Vec3::new(f64::INFINITY, 0.0, 0.0), ..at(0.0, 0.0, 0.0, 0.005) }).unwrap_err();
    assert!(e.to_string().contains("velocity"), "{e}");
}

#[test]
fn balls_that_do_not_fit() {
    let c = cfg();
    let mut w = Small::new(c, c.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap();
    // Through the floor (y = −20 mm).
    let e = w.add_ball(at(0.0, -0.017, 0.0, 0.005)).unwrap_err();
    assert_eq!(e, ConfigError::BallDoesNotFit { index: 0, overlaps_ball: None });
    // Outside the jar altogether.
    assert!(w.add_ball(at(0.1, 0.0, 0.0, 0.005)).is_err());
    w.add_ball(at(0.0, 0.0, 0.0, 0.005)).unwrap();
    let e = w.add_ball(at(0.009, 0.0, 0.0, 0.005)).unwrap_err();
    assert_eq!(e, ConfigError::BallDoesNotFit { index: 1, overlaps_ball: Some(0) });
    assert!(e.to_string().contains("overlaps ball 0"));
}

#[test]
fn paper_time_step_is_refused_for_real_steel() {
    let c = WorldConfig { ball: Material::STEEL, wall: Material::STEEL, ..cfg() };
    let mut w = Small::new(c, c.paper_laws(Coefficients::STANDARD).unwrap()).unwrap();
    for d in [0.010, 0.005] {
        let e = w.add_ball(at(0.0, 0.0, 0.0, 0.5 * d)).unwrap_err();
        let msg = e.to_string();
        println!("{d} m at 205 GPa: {msg}");
        assert!(matches!(e, ConfigError::TimeStepTooLarge { .. }));
        assert!(msg.contains("Rayleigh time") && msg.contains("Hertz contact time"), "{msg}");
        let e2 = w.fill(1, d, 0).unwrap_err();
        assert!(matches!(e2, ConfigError::TimeStepTooLarge { .. }));
    }
    // The paper's lowered modulus (2.05 GPa) is accepted with the same step.
    let ok = cfg();
    let mut w = Small::new(ok, ok.paper_laws(Coefficients::STANDARD).unwrap()).unwrap();
    w.add_ball(at(0.0, 0.0, 0.0, 0.0025)).unwrap();
    // And real steel with a step small enough too.
    let fine = WorldConfig { dt: 5e-8, ..c };
    let mut w = Small::new(fine, fine.paper_laws(Coefficients::STANDARD).unwrap()).unwrap();
    w.add_ball(at(0.0, 0.0, 0.0, 0.0025)).unwrap();
}

#[test]
fn bad_rpm_commands_change_nothing() {
    let c = cfg();
    let mut w = Small::new(c, c.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap();
    w.set_rpm(600.0).unwrap();
    for (rpm, expect) in [
        (f64::NAN, CommandError::NotFinite { rpm: f64::NAN }),
        (-1.0, CommandError::OutOfRange { rpm: -1.0, min: 0.0, max: 2000.0 }),
        (2000.5, CommandError::OutOfRange { rpm: 2000.5, min: 0.0, max: 2000.0 }),
    ] {
        let e = w.set_rpm(rpm).unwrap_err();
        assert_eq!(std::mem::discriminant(&e), std::mem::discriminant(&expect));
        assert!((w.jar().omega_setpoint - 600.0 * std::f64::consts::TAU / 60.0).abs() < 1e-12);
    }
}

#[test]
fn contact_table_full_is_reported() {
    let c = cfg();
    let mut w = Small::new(c, c.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap();
    for k in 0..4 {
        w.add_ball(at(-0.0153 + 0.0102 * k as f64, 0.0, 0.0, 0.005)).unwrap();
    }
    match w.step() {
        Err(StepError::ContactCapacity { needed: 3, capacity: 2, step: 1 }) => {}
        other => panic!("{other:?}"),
    }
    assert_eq!(w.step(), Err(StepError::Poisoned));
}

#[test]
fn escaped_ball_is_reported() {
    let c = cfg();
    let mut w = Small::new(c, c.paper_laws(Coefficients::CALIBRATED).unwrap()).unwrap();
    w.add_ball(BallInit { velocity: Vec3::new(0.0, -5000.0, 0.0), ..at(0.0, -0.0149, 0.0, 0.005) }).unwrap();
    let mut r = Ok(());
    for _ in 0..20 {
        r = w.step();
        if r.is_err() {
            break;
        }
    }
    match r {
        Err(StepError::Escaped { ball: 0, .. }) => {}
        other => panic!("{other:?}"),
    }
}

/// A cohesion law that returns NaN, to show a non-finite state is caught with ball and step.
#[derive(Clone, Copy, Debug, Default)]
struct Poison;
impl CohesionLaw for Poison {
    type History = ();
    fn force(&self, _h: &mut (), _k: &Kinematics, _n: &NormalOutput) -> CohesionOutput {
        CohesionOutput { f: f64::NAN, ..CohesionOutput::default() }
    }
}

#[test]
fn non_finite_state_is_reported_with_ball_and_step() {
    let c = WorldConfig { gravity: Vec3::ZERO, ..cfg() };
    let (bb, bw) = c.interaction_props(Coefficients::CALIBRATED).unwrap();
    let make = |p| {
        let h = HertzMindlin::from_props(p);
        Composite { normal: h.normal, cohesion: Poison, tangential: h.tangential, rolling: h.rolling }
    };
    let laws = Laws { ball_ball: make(&bb), ball_wall: make(&bw) };
    let mut w = World::<4, 8, _>::new(c, laws).unwrap();
    w.add_ball(at(0.0, 0.0, 0.0, 0.005)).unwrap();
    w.add_ball(BallInit { velocity: Vec3::new(0.0, -1.0, 0.0), ..at(0.0, -0.0149, 0.0, 0.005) }).unwrap();
    let mut r = Ok(());
    for _ in 0..1000 {
        r = w.step();
        if r.is_err() {
            break;
        }
    }
    match r {
        Err(e @ StepError::NonFinite { ball: 1, step }) => {
            assert!(step >= 1);
            assert!(e.to_string().contains("ball 1"));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(w.failure().map(|_| ()), Some(()));
}
