//! Crash consistency: `millstone run` killed with SIGKILL at random moments, 50 times or more (many of
//! them while a checkpoint is being written: with a checkpoint every millisecond of simulated
//! time most of the wall time is spent writing them), each time continued from what it left.
//! After every kill each file of the output folder is whole (the checkpoint loads, series.csv
//! has only complete rows, nothing else but hidden temporaries); the run finally ends
//! bit-identical to one never killed.

use crate::common;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

unsafe extern "C" {
    fn kill(pid: i32, sig: i32) -> i32;
}
const SIGKILL: i32 = 9;
const KILLS: usize = 50;
/// On a loaded machine a child may get too little CPU in the first 50 kills' 30–300 ms to be
/// writing a checkpoint when killed: the kills go on, each 10 with a longer delay, until one
/// lands in a write (at most this many kills in all).
const MAX_KILLS: usize = 200;

/// What a kill left in `dir`: Err if a file is torn; Ok(true) if a checkpoint write was cut.
fn check_whole(dir: &Path) -> Result<bool, String> {
    let mut cut_write = false;
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let path = e.path();
        match name.as_str() {
            "checkpoint.bin" => {
                let p = path.clone();
                common::big(move || millstone_lab::checkpoint::load(&p, None).map(|_| ())).map_err(|e| format!("torn checkpoint: {e}"))?;
            }
            "series.csv" => {
                let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
                if !text.ends_with('\n') {
                    return Err("series.csv ends in the middle of a row".into());
                }
                let fields = text.lines().next().unwrap().split(',').count();
                if let Some((k, l)) = text.lines().enumerate().find(|(_, l)| l.split(',').count() != fields) {
                    return Err(format!("series.csv row {k}: {} fields, the header has {fields}: {l}", l.split(',').count()));
                }
            }
            "results.json" => {
                serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&path).unwrap()).map_err(|e| format!("torn results.json: {e}"))?;
            }
            "maps.bin" => {
                // The grid's copies for the window's maps, written atomically before each
                // checkpoint: always a whole file.
                if millstone_lab::map_window::copies_in(&std::fs::read(&path).map_err(|e| e.to_string())?).is_none() {
                    return Err("maps.bin is not a whole file of the grid's copies".into());
                }
            }
            n if n.starts_with(".checkpoint.bin.tmp.") => cut_write = true,
            n if n.starts_with('.') && n.contains(".tmp.") => {}
            other => return Err(format!("unexpected file {other}")),
        }
    }
    Ok(cut_write)
}

#[test]
fn fifty_kills_then_resume_is_bit_identical_and_no_file_is_torn() {
    let dir = common::tmp("crash_kill");
    // Long enough that 200 kills on a quiet machine (about 5 ms simulated each) do not reach its end.
    common::short_scenario(&dir, "crash", 0.01, 1.5);
    let every = ["--checkpoint-every", "0.001", "--quiet"];
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_millstone")).current_dir(&dir).args(args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let o = run(&["run", "crash.toml", "--out", "straight", "--quiet"]).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let seed = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64 | 1;
    eprintln!("kill times from seed {seed}");
    let mut rng = common::Rng(seed);
    let physics = |p: &str| {
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join(p)).unwrap()).unwrap();
        for k in ["wall_time_s", "real_time_factor"] {
            v.as_object_mut().unwrap().remove(k);
        }
        v
    };
    let same_as_straight = |what: &str| {
        assert!(std::fs::read(dir.join("x/series.csv")).unwrap() == std::fs::read(dir.join("straight/series.csv")).unwrap(), "{what}: series differ");
        assert!(physics("x/results.json") == physics("straight/results.json"), "{what}: results differ");
    };
    let (mut cut_writes, mut refused, mut chains) = (0, 0, 0);
    let mut fresh = false;
    let mut kills = 0;
    for k in 0..MAX_KILLS {
        if k >= KILLS && cut_writes > 0 {
            break;
        }
        kills += 1;
        let resume = !fresh && dir.join("x/checkpoint.bin").exists();
        fresh = false;
        let child = if resume {
            run(&["run", "--resume", "x/checkpoint.bin", every[0], every[1], every[2]])
        } else {
            // Killed before its first checkpoint: started again over what it left.
            run(&["run", "crash.toml", "--out", "x", "--force", every[0], every[1], every[2]])
        };
        let slower = 1 + k.saturating_sub(KILLS) / 10;
        let ms = (30 + (rng.uniform() * 270.0) as u64) * slower as u64;
        std::thread::sleep(Duration::from_millis(ms));
        // SAFETY: kill(2) on our child's pid, not yet waited for.
        unsafe { kill(child.id() as i32, SIGKILL) };
        let o = child.wait_with_output().unwrap();
        if o.status.success() {
            // The chain of kills reached the end before this kill (a fast machine): it must be
            // the uninterrupted run, bit for bit; the next kills start a new chain.
            check_whole(&dir.join("x")).unwrap();
            same_as_straight(&format!("chain {chains}, finished before kill {k}"));
            chains += 1;
            fresh = true;
            continue;
        }
        if o.status.code().is_some() {
            // It ended by itself: only a refusal with a clear one-line error is acceptable.
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(err.starts_with("millstone: error: ") && err.trim_end().lines().count() == 1, "kill {k}: {err}");
            refused += 1;
        }
        match check_whole(&dir.join("x")) {
            Ok(cut) => cut_writes += cut as usize,
            Err(e) => panic!("kill {k} after {ms} ms (resume: {resume}): {e}"),
        }
    }
    eprintln!("{kills} kills, {cut_writes} during a checkpoint write, {refused} refused, {chains} chain(s) finished between kills");
    assert!(cut_writes > 0, "no kill landed in a checkpoint write: the test did not test that");
    assert_eq!(refused, 0, "a resume of what a kill left was refused");
    // The rest without checkpoints (they change no bit of the run, and would take most of its time).
    let args: Vec<&str> = if !fresh && dir.join("x/checkpoint.bin").exists() {
        vec!["run", "--resume", "x/checkpoint.bin", "--quiet"]
    } else {
        vec!["run", "crash.toml", "--out", "x", "--force", "--quiet"]
    };
    let o = run(&args).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    check_whole(&dir.join("x")).unwrap();
    same_as_straight("the last chain");
}
