//! The viscous rolling torque (`rolling_viscous`) against its ODE: a ball rolling without slip
//! on a plate decays as (I + m R²) ω̇ = −m g R (μ_r + η_r R ω).

use crate::ext_support;
use ext_support::*;
use millstone_kernel::law::dynamic::RollingModel;
use millstone_kernel::law::{DynLaw, ViscousRolling};
use millstone_kernel::{BallInit, Coefficients, Laws, Vec3, WorldConfig};

fn rolling_ball(mu_r: f64, eta: f64, v0: f64) -> Box<W<DynLaw>> {
    let mut cfg = plate(9.5e-7, 9.81);
    cfg.limits.max_impact_speed_m_s = 1.0;
    let c = Coefficients { restitution: 0.3, sliding_friction: 0.5, rolling_friction: mu_r };
    let laws: Laws<DynLaw> =
        laws_of(&cfg, c, |p| dyn_with(p, None, Some(RollingModel::Viscous(ViscousRolling::from_props(p, eta)))));
    let mut w = Box::new(W::<DynLaw>::new(cfg, laws).unwrap());
    // Start at the static overlap's height so the contact is on from the first step.
    w.add_ball(BallInit {
        position: Vec3::new(0.0, 0.0, R + 1e-9),
        velocity: Vec3::new(v0, 0.0, 0.0),
        angular_velocity: Vec3::new(0.0, v0 / R, 0.0),
        radius: R,
    })
    .unwrap();
    w
}

/// ω(t) = (ω₀ + μ_r/(η_r R)) e^{−t/τ} − μ_r/(η_r R), τ = 7/(5 g η_r): within 0.5 % of ω₀ over
/// two time constants or until ω has fallen to 10 % of ω₀, with and without a constant part.
#[test]
fn rolling_ball_decays_as_the_ode() {
    let g = 9.81;
    for (mu_r, eta) in [(0.0, 0.5), (0.01, 0.3)] {
        let v0 = 0.2;
        let mut w = rolling_ball(mu_r, eta, v0);
        let tau = 7.0 / (5.0 * g * eta);
        // Settle the contact (the ball starts 1 nm above the plate) for 2 ms, then compare.
        w.run((2e-3 / w.dt()) as u64).unwrap();
        let (t0, om0) = (w.time(), w.balls().angular_velocity.y[0]);
        let c = mu_r / (eta * R);
        let mut worst = 0.0f64;
        for _ in 0..10 {
            w.run((0.2 * tau / w.dt()) as u64).unwrap();
            let t = w.time() - t0;
            let theory = (om0 + c) * (-t / tau).exp() - c;
            if theory < 0.1 * om0 {
                break;
            }
            let om = w.balls().angular_velocity.y[0];
            let v = w.balls().velocity.x[0];
            assert!((v - om * R).abs() < 1e-3 * v0, "the ball must roll without slip");
            worst = worst.max(((om - theory) / om0).abs());
        }
        println!("μ_r {mu_r} η_r {eta}: worst deviation {worst:.2e} of ω₀ over 2 τ = {:.3} s", 2.0 * tau);
        assert!(worst < 5e-3);
    }
}

/// With η_r = 0 the law is Eq. (16)'s constant torque, bit for bit.
#[test]
fn zero_viscosity_is_the_constant_torque() {
    let mut a = rolling_ball(0.045, 0.0, 0.1);
    let cfg = *a.config();
    let c = Coefficients { restitution: 0.3, sliding_friction: 0.5, rolling_friction: 0.045 };
    let mut b = Box::new(W::<DynLaw>::new(cfg, laws_of(&cfg, c, DynLaw::paper)).unwrap());
    b.add_ball(BallInit { position: Vec3::new(0.0, 0.0, R + 1e-9), velocity: Vec3::new(0.1, 0.0, 0.0), angular_velocity: Vec3::new(0.0, 0.1 / R, 0.0), radius: R }).unwrap();
    a.run(200_000).unwrap();
    b.run(200_000).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
    let _ = WorldConfig::default();
}
