//! Checkpoints: N + resume + N steps equal 2N straight, bit for bit; a killed run loses at most
//! one checkpoint interval; bad checkpoints are refused with the file and the key.

use crate::common;
use common::*;
use millstone_lab::run::{run, RunOptions};

#[test]
fn resume_is_bit_identical() {
    big(|| {
        let dir = tmp("ckpt_resume");
        let scen = short_scenario(&dir, "ck", 0.01, 0.03);
        let quiet = RunOptions { quiet: true, ..RunOptions::default() };
        // 2N straight.
        let straight = run(Some(&scen), &RunOptions { out: Some(dir.join("straight")), ..quiet.clone() }).unwrap();
        // N, "killed" right after a checkpoint, then resumed for the rest.
        let total = straight.steps;
        let half = total / 2;
        let dt = 9.5e-7;
        let every = half as f64 * dt;
        let a = run(
            Some(&scen),
            &RunOptions { out: Some(dir.join("split")), checkpoint_every_s: Some(every), stop_after_steps: Some(half), ..quiet.clone() },
        )
        .unwrap();
        assert!(a.results.is_none() && a.steps == half);
        let b = run(
            None,
            &RunOptions { out: Some(dir.join("split")), resume: Some(dir.join("split/checkpoint.bin")), ..quiet.clone() },
        )
        .unwrap();
        assert_eq!(b.steps, total);
        assert_eq!(b.state_hash, straight.state_hash, "resumed run differs from the straight run");
        // The results agree too, and so does the series file.
        let (ra, rb) = (straight.results.unwrap(), b.results.unwrap());
        assert_eq!(ra.collisions, rb.collisions);
        assert_eq!(ra.ledger, rb.ledger);
        let sa = std::fs::read_to_string(dir.join("straight/series.csv")).unwrap();
        let sb = std::fs::read_to_string(dir.join("split/series.csv")).unwrap();
        assert_eq!(sa, sb);
    });
}

/// As Ctrl-C does it (`interrupt_after_steps` takes the same path as the signal's flag): at a
/// random step, with no --checkpoint-every, twice; the resumed run is the straight one bit for
/// bit, its series too, and its wall time adds the parts.
#[test]
fn an_interrupt_at_a_random_step_resumes_bit_identically() {
    big(|| {
        let dir = tmp("ckpt_interrupt");
        let scen = short_scenario(&dir, "int", 0.01, 0.03);
        let quiet = RunOptions { quiet: true, ..RunOptions::default() };
        let straight = run(Some(&scen), &RunOptions { out: Some(dir.join("straight")), ..quiet.clone() }).unwrap();
        let seed = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64 | 1;
        let mut rng = Rng(seed);
        let first = 1 + (rng.uniform() * (straight.steps - 2) as f64) as u64;
        let second = 1 + (rng.uniform() * (straight.steps - first - 1) as f64) as u64;
        eprintln!("seed {seed}: interrupted after {first}, then {second} more steps");
        let out = dir.join("cut");
        let a = run(Some(&scen), &RunOptions { out: Some(out.clone()), interrupt_after_steps: Some(first), ..quiet.clone() }).unwrap();
        assert_eq!((a.steps, a.interrupted.as_deref()), (first, Some(out.join("checkpoint.bin").as_path())));
        let ck = out.join("checkpoint.bin");
        let b = run(None, &RunOptions { resume: Some(ck.clone()), interrupt_after_steps: Some(second), ..quiet.clone() }).unwrap();
        assert_eq!(b.steps, first + second);
        assert!(b.results.is_none() && b.interrupted.is_some());
        let (_, lab) = millstone_lab::checkpoint::load(&ck, None).unwrap();
        let c = run(None, &RunOptions { resume: Some(ck), ..quiet.clone() }).unwrap();
        assert_eq!(c.steps, straight.steps);
        assert_eq!(c.state_hash, straight.state_hash, "resumed run differs from the straight run");
        let (ra, rc) = (straight.results.unwrap(), c.results.unwrap());
        assert_eq!(ra.collisions, rc.collisions);
        assert_eq!(ra.ledger, rc.ledger);
        assert_eq!(ra.steady_state, rc.steady_state);
        assert!(rc.wall_time_s > lab.wall_time_s && lab.wall_time_s > 0.0, "{} after {}", rc.wall_time_s, lab.wall_time_s);
        let sa = std::fs::read_to_string(dir.join("straight/series.csv")).unwrap();
        let sc = std::fs::read_to_string(out.join("series.csv")).unwrap();
        assert_eq!(sa, sc);
    });
}

/// A resume refuses a series.csv that is not the one its checkpoint was written with.
#[test]
fn a_resume_refuses_another_runs_series() {
    big(|| {
        let dir = tmp("ckpt_other_series");
        let scen = short_scenario(&dir, "os", 0.005, 0.01);
        let quiet = RunOptions { quiet: true, ..RunOptions::default() };
        run(Some(&scen), &RunOptions { out: Some(dir.join("a")), interrupt_after_steps: Some(20_000), ..quiet.clone() }).unwrap();
        let series = dir.join("a/series.csv");
        let mut text = std::fs::read(&series).unwrap();
        let at = text.len() - 10;
        text[at] = if text[at] == b'1' { b'2' } else { b'1' };
        std::fs::write(&series, &text).unwrap();
        let e = run(None, &RunOptions { resume: Some(dir.join("a/checkpoint.bin")), ..quiet }).err().unwrap().to_string();
        assert!(e.contains("a/series.csv") && e.contains("not the series the checkpoint was written with"), "{e}");
        assert_eq!(std::fs::read(&series).unwrap(), text, "the refused resume changed the series");
    });
}

#[test]
fn a_killed_run_loses_at_most_one_interval() {
    big(|| {
        let dir = tmp("ckpt_kill");
        let scen = short_scenario(&dir, "kill", 0.005, 0.02);
        let dt = 9.5e-7;
        let every_steps = 4000u64;
        let killed_at = 3 * every_steps + 2500;
        let a = run(
            Some(&scen),
            &RunOptions {
                quiet: true,
                out: Some(dir.clone()),
                checkpoint_every_s: Some(every_steps as f64 * dt),
                stop_after_steps: Some(killed_at),
                ..RunOptions::default()
            },
        )
        .unwrap();
        assert_eq!(a.steps, killed_at);
        let (r, _) = millstone_lab::checkpoint::load(&dir.join("checkpoint.bin"), None).unwrap();
        let saved = r.world.step_count();
        assert!(killed_at - saved <= every_steps, "checkpoint at {saved}, killed at {killed_at}");
        assert_eq!(saved, 3 * every_steps);
    });
}

#[test]
fn bad_checkpoints_are_refused() {
    big(|| {
        let dir = tmp("ckpt_bad");
        let scen = short_scenario(&dir, "bad", 0.002, 0.004);
        let other = short_scenario(&dir, "other", 0.002, 0.004);
        std::fs::write(&other, std::fs::read_to_string(&other).unwrap().replace("rpm = 600.0", "rpm = 900.0")).unwrap();
        run(Some(&scen), &RunOptions { quiet: true, out: Some(dir.clone()), checkpoint_every_s: Some(0.001), ..RunOptions::default() }).unwrap();
        let ck = dir.join("checkpoint.bin");
        // Another scenario.
        let s = millstone_lab::Scenario::load(&other).unwrap();
        let e = millstone_lab::checkpoint::load(&ck, Some(&s)).err().unwrap().to_string();
        assert!(e.contains("checkpoint.bin") && e.contains("scenario_fingerprint") && e.contains("other"), "{e}");
        // Truncated.
        let bytes = std::fs::read(&ck).unwrap();
        let cut = dir.join("cut.bin");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let e = millstone_lab::checkpoint::load(&cut, None).err().unwrap().to_string();
        assert!(e.contains("cut.bin") && e.contains("checksum"), "{e}");
        // Another version of the format: the one before (four wall slots per ball).
        let mut v = bytes.clone();
        v[8] = 3;
        let n = v.len();
        let sum = millstone_lab::scenario::fnv1a(&v[..n - 8]);
        v[n - 8..].copy_from_slice(&sum.to_le_bytes());
        let ver = dir.join("ver.bin");
        std::fs::write(&ver, &v).unwrap();
        let e = millstone_lab::checkpoint::load(&ver, None).err().unwrap().to_string();
        assert!(e.contains("ver.bin") && e.contains("`format_version` = 3: expected 4 to 5"), "{e}");
        // Not a checkpoint at all.
        let e = millstone_lab::checkpoint::load(&scen, None).err().unwrap().to_string();
        assert!(e.contains("not a millstone checkpoint"), "{e}");
        // The good one still loads, nothing was overwritten.
        assert!(millstone_lab::checkpoint::load(&ck, None).is_ok());
    });
}

/// The maps average the measured window, not the whole drive: on a drive of 12 revolutions
/// they start where the window starts (the end of a revolution) and hold the grid's samples of
/// the window alone; a run stopped after a checkpoint in the middle of its drive and resumed
/// into another folder (its copies of the grid read from beside the checkpoint) gives the same
/// maps bit for bit.
#[test]
fn the_maps_average_the_window_also_after_a_resume() {
    big(|| {
        let dir = tmp("ckpt_maps");
        let scen = short_scenario(&dir, "maps", 0.02, 1.2);
        let quiet = RunOptions { quiet: true, ..RunOptions::default() };
        let straight = run(Some(&scen), &RunOptions { out: Some(dir.join("straight")), ..quiet.clone() }).unwrap();
        let r = straight.results.unwrap();
        let ss = &r.steady_state;
        let window_from = ss.start_s - ss.drive_start_s;
        assert!(window_from > 0.05, "the window starts at driving ({window_from} s): nothing to tell apart");
        assert!((r.maps.from_s - window_from).abs() < 1e-6, "maps from {} s, window from {window_from} s", r.maps.from_s);
        // To the end of the drive (the last series row may come before it).
        assert!((r.maps.to_s - 1.2).abs() < 1e-5 && r.maps.to_s >= ss.end_s - ss.drive_start_s, "maps to {} s", r.maps.to_s);
        // The grid samples every `grid_every_steps` (100) steps of 9.5e-7 s.
        let expected = (r.maps.to_s - r.maps.from_s) / (100.0 * 9.5e-7);
        assert!((r.maps.samples as f64 - expected).abs() <= 1.0, "{} samples in the window, expected {expected:.1}", r.maps.samples);
        let total: f64 = r.maps.occupancy.iter().flatten().sum();
        assert!((total - 1.0).abs() < 1e-9, "occupancy sums to {total}");
        // Stopped after a checkpoint at 60 % of the run, resumed into another folder.
        let stop = straight.steps * 6 / 10;
        let a = run(
            Some(&scen),
            &RunOptions { out: Some(dir.join("first")), checkpoint_every_s: Some(stop as f64 * 9.5e-7), stop_after_steps: Some(stop), ..quiet.clone() },
        )
        .unwrap();
        assert!(a.results.is_none() && dir.join("first/maps.bin").exists());
        let b = run(None, &RunOptions { out: Some(dir.join("second")), resume: Some(dir.join("first/checkpoint.bin")), ..quiet.clone() }).unwrap();
        assert_eq!(b.state_hash, straight.state_hash);
        assert!(b.results.unwrap().maps == r.maps, "the resumed run's maps differ from the straight run's");
    });
}
