//! Where the bias of the refitted restitution in `diagnose_coverage` comes from: the rebound
//! restitution v_out / v_in of one normal impact of the coverage tests' ball (10 mm, the paper's
//! soft steel, on a plate of the same), measured
//!
//! - in millstone's kernel (the rig world `diagnose` simulates, the paper's Hertz + δ^¼ dashpot
//!   set to e) at several time steps, over 16 phases of the first touch between two steps
//!   (mean and spread), with and without gravity during the contact;
//! - in the independent code (`diagnose::independent`, RK4) with the paper's Hertz law and
//!   with the linear spring the coverage sets use (`Contact::Hooke`, restitution e, contact as
//!   long as Hertz's at 1.5 m/s), at two RK4 steps, with and without gravity.
//!
//! `cargo run --release -p millstone-lab --features measure --example restitution_bias [e]`

use millstone_kernel::{BallInit, Coefficients, Vec3, World};
use millstone_lab::diagnose::independent::{impact_with, Contact};
use millstone_lab::diagnose::rig::RigWorld;
use millstone_lab::diagnose::{synth, ModelSpec};

/// Rebound restitution of one kernel impact at `v` onto the plate, the first touch `phase` (in
/// [0, 1)) of a step after the start; speeds at touch and at separation from the flight steps
/// before and after (energy in flight, exact up to the step's O(g dt)).
fn kernel_e(e: f64, v: f64, dt: f64, gravity: bool, phase: f64) -> f64 {
    let exp = synth::drop_experiment("bias", Coefficients { restitution: e, ..Coefficients::CALIBRATED }, &[0.3], 1.0);
    let mut cfg = exp.world_config(dt, 3.0);
    let g = if gravity { 9.81 } else { 0.0 };
    cfg.gravity = Vec3::new(0.0, 0.0, -g);
    let model = ModelSpec::baseline(Coefficients { restitution: e, ..Coefficients::CALIBRATED });
    let laws = model.laws(&cfg).unwrap();
    let mut w: Box<RigWorld> = Box::new(World::new(cfg, laws).unwrap());
    let r = exp.radius();
    let gap = (10.0 + phase) * v * dt;
    w.add_ball(BallInit { position: Vec3::new(0.0, 0.0, r + gap), velocity: Vec3::new(0.0, 0.0, -v), angular_velocity: Vec3::ZERO, radius: r }).unwrap();
    let at_r = |z: f64, vz: f64| (vz * vz + 2.0 * g * (z - r)).sqrt();
    let (mut v_in, mut touched) = (f64::NAN, false);
    for _ in 0..2_000_000 {
        let (z, vz) = (w.balls().position.get(0).z, w.balls().velocity.get(0).z);
        w.step().unwrap();
        let z1 = w.balls().position.get(0).z;
        if !touched && z1 < r {
            touched = true;
            v_in = at_r(z, vz);
        }
        if touched && z1 > r {
            return at_r(z1, w.balls().velocity.get(0).z) / v_in;
        }
    }
    panic!("no rebound");
}

fn main() {
    let e: f64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(0.42);
    let exp = synth::drop_experiment("bias", Coefficients { restitution: e, ..Coefficients::CALIBRATED }, &[0.3], 1.0);
    println!("rebound restitution / e − 1, in 1e-4, e = {e}");
    println!("{:<40} {:>9} {:>9} {:>9} {:>9}", "code", "0.1 m/s", "0.3 m/s", "1.0 m/s", "2.2 m/s");
    let speeds = [0.1, 0.3, 1.0, 2.2];
    for &dt in &[1.9e-6, 9.5e-7, 4.75e-7, 2.375e-7] {
        for gravity in [true, false] {
            let mut row = format!("{:<40}", format!("kernel dt {dt:.3e}{}", if gravity { " g" } else { " no g" }));
            for &v in &speeds {
                let es: Vec<f64> = (0..16).map(|k| (kernel_e(e, v, dt, gravity, k as f64 / 16.0) / e - 1.0) * 1e4).collect();
                let mean = es.iter().sum::<f64>() / es.len() as f64;
                let sd = (es.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (es.len() - 1) as f64).sqrt();
                row += &format!(" {mean:>5.1}±{sd:<3.1}");
            }
            println!("{row}");
        }
    }
    for (name, c) in [("independent Hertz", Contact::Hertz { restitution: e }), ("independent Hooke", Contact::Hooke { restitution: e, v_match_m_s: 1.5 })] {
        for &h in &[1e-8, 1e-9] {
            for gravity in [true, false] {
                let mut row = format!("{:<40}", format!("{name} h {h:.0e}{}", if gravity { " g" } else { " no g" }));
                for &v in &speeds {
                    let (vo, tc) = impact_with(&exp, &c, v, h, gravity);
                    row += &format!(" {:>9.2}", (vo / v / e - 1.0) * 1e4);
                    let _ = tc;
                }
                println!("{row}");
            }
        }
    }
    let mut row = format!("{:<40}", "contact time Hertz / Hooke [µs]");
    for &v in &speeds {
        let (_, th) = impact_with(&exp, &Contact::Hertz { restitution: e }, v, 1e-8, true);
        let (_, tl) = impact_with(&exp, &Contact::Hooke { restitution: e, v_match_m_s: 1.5 }, v, 1e-8, true);
        row += &format!(" {:>4.0}/{:<4.0}", th * 1e6, tl * 1e6);
    }
    println!("{row}");
}
