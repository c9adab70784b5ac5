//! The calibration rigs' physics in the kernel: a plate, air drag.

use millstone_kernel::law::{DynLaw, Laws};
use millstone_kernel::{BallInit, Coefficients, Drag, Vec3, WallShape, World, WorldConfig};

fn plate(drag: Drag) -> WorldConfig {
    WorldConfig {
        walls: WallShape::Plate,
        amplitude_m: 0.0,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        grid_every: 0,
        drag,
        ..WorldConfig::default()
    }
}

fn dropped(cfg: WorldConfig, c: Coefficients, h: f64) -> Box<World<4, 8, DynLaw>> {
    let laws: Laws<DynLaw> = cfg.laws_with(c, DynLaw::paper).unwrap();
    let mut w = Box::new(World::new(cfg, laws).unwrap());
    w.add_ball(BallInit { position: Vec3::new(0.0, 0.0, 0.005 + h), radius: 0.005, ..BallInit::default() }).unwrap();
    w
}

/// Drop from h onto the plate: the first bounce rises to e² h (Eq. 19), and the ledger closes.
#[test]
fn plate_drop_bounces_to_e_squared() {
    let c = Coefficients { restitution: 0.5, sliding_friction: 0.3, rolling_friction: 0.0 };
    let h = 0.05;
    let mut w = dropped(plate(Drag::default()), c, h);
    let mut apex = 0.0f64;
    let mut bounced = false;
    for _ in 0..600_000 {
        w.step().unwrap();
        let b = w.balls();
        if !bounced && b.velocity.z[0] > 0.0 {
            bounced = true;
        }
        if bounced {
            apex = apex.max(b.position.z[0] - 0.005);
            if b.velocity.z[0] < 0.0 {
                break;
            }
        }
    }
    let ratio = apex / h;
    println!("bounce height ratio {ratio:.5}, e² = 0.25");
    assert!((ratio / 0.25 - 1.0).abs() < 0.01);
    let rel = w.ledger().residual() / (0.0040317 * 9.81 * h);
    assert!(rel.abs() < 1e-3, "ledger residual {rel} of the drop energy");
}

/// Stokes drag only: terminal speed m g / (6π η R); the drag channel books the energy.
#[test]
fn stokes_drag_terminal_speed_and_ledger() {
    let eta = 1.0; // a viscous medium, so the terminal speed is reached within the drop
    let cfg = plate(Drag { air_density_kg_m3: 0.0, drag_coefficient: 0.0, air_viscosity_pa_s: eta });
    let mut w = dropped(cfg, Coefficients::CALIBRATED, 1.0);
    w.run(600_000).unwrap();
    let m = w.balls().mass[0];
    let v_t = m * 9.81 / (6.0 * std::f64::consts::PI * eta * 0.005);
    let v = -w.balls().velocity.z[0];
    println!("terminal speed {v:.6} m/s, Stokes {v_t:.6} m/s");
    assert!((v / v_t - 1.0).abs() < 1e-3);
    let l = *w.ledger();
    assert!(l.total.drag > 0.0);
    let drop_energy = m * 9.81 * (1.0 - (w.balls().position.z[0] - 0.005));
    assert!((l.residual() / drop_energy).abs() < 1e-6, "residual {}", l.residual());
}
