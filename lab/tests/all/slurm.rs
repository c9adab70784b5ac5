//! A sweep as a Slurm job array on a real one-node cluster on localhost (Debian's slurm-wlm
//! and munge, started by tests/slurm/), collected, and compared with the same sweep run here.

use crate::common;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const MILLSTONE: &str = env!("CARGO_BIN_EXE_millstone");

fn harness(script: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/slurm").join(script)
}

struct Cluster {
    state: PathBuf,
    conf: String,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash").arg(harness("stop.sh")).arg(&self.state).status();
        let _ = std::fs::remove_dir_all(&self.state);
    }
}

fn start_cluster() -> Cluster {
    let st = Command::new("bash").arg(harness("install.sh")).status().unwrap();
    assert!(st.success(), "installing slurm-wlm and munge failed");
    // A short path: the munge socket path must stay under ~100 bytes.
    let state = PathBuf::from(format!("/tmp/msl-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&state);
    std::fs::create_dir_all(&state).unwrap();
    let o = Command::new("bash")
        .arg(harness("start.sh"))
        .arg(&state)
        .env("SLURM_HARNESS_CTLD_PORT", "26817")
        .env("SLURM_HARNESS_SLURMD_PORT", "26818")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "start.sh failed:\n{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let conf = stdout.trim().strip_prefix("export SLURM_CONF=").expect("start.sh prints the SLURM_CONF line").to_string();
    Cluster { state, conf }
}

fn sweep_file(dir: &Path) -> PathBuf {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_configs/reference.toml");
    let text = format!(
        "name = \"slurmtest\"\nbase = \"{}\"\n[grid]\ncoefficients = [\"standard\", \"calibrated\"]\nfill_ratio = [0.04, 0.08]\n[run]\nsettle_s = 0.01\ndrive_s = 0.02\n",
        base.display()
    );
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn without_timing(mut v: serde_json::Value) -> serde_json::Value {
    if let Some(o) = v.as_object_mut() {
        o.remove("wall_time_s");
        o.remove("real_time_factor");
    }
    v
}

#[test]
fn sweep_as_slurm_job_array_matches_local_run() {
    let dir = common::tmp("slurm_sweep");
    let file = sweep_file(&dir);
    // Locally.
    let local = dir.join("local");
    let st = Command::new(MILLSTONE).args(["sweep"]).arg(&file).arg("--out").arg(&local).arg("--quiet").status().unwrap();
    assert!(st.success());
    // On the cluster.
    let cluster = start_cluster();
    let remote = dir.join("remote");
    let o = Command::new(MILLSTONE).arg("sweep").arg(&file).args(["--emit", "slurm"]).arg(&remote).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let job = remote.join("job.sbatch");
    assert!(std::fs::read_to_string(&job).unwrap().contains("#SBATCH --array=0-3"));
    let o = Command::new("sbatch").arg("--parsable").arg(&job).env("SLURM_CONF", &cluster.conf).output().unwrap();
    assert!(o.status.success(), "sbatch: {}", String::from_utf8_lossy(&o.stderr));
    let id = String::from_utf8_lossy(&o.stdout).trim().split(';').next().unwrap().to_string();
    let t0 = Instant::now();
    loop {
        let q = Command::new("squeue").args(["-h", "-j", &id]).env("SLURM_CONF", &cluster.conf).output().unwrap();
        if String::from_utf8_lossy(&q.stdout).trim().is_empty() {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(300), "job array {id} did not finish in 300 s");
        std::thread::sleep(Duration::from_millis(500));
    }
    let info = Command::new("scontrol").args(["-o", "show", "job", &id]).env("SLURM_CONF", &cluster.conf).output().unwrap();
    let info = String::from_utf8_lossy(&info.stdout).to_string();
    assert_eq!(info.lines().filter(|l| l.contains("JobState=COMPLETED") && l.contains("ExitCode=0:0")).count(), 4, "{info}");
    let o = Command::new(MILLSTONE).arg("collect").arg(&remote).output().unwrap();
    assert!(o.status.success(), "collect: {}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    // Same results, case by case (all but the wall time).
    let read = |d: &Path| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(d.join("collected.json")).unwrap()).unwrap() };
    let (a, b) = (read(&local), read(&remote));
    let (ca, cb) = (a["cases"].as_array().unwrap(), b["cases"].as_array().unwrap());
    assert_eq!(ca.len(), 4);
    assert_eq!(cb.len(), 4);
    for (x, y) in ca.iter().zip(cb) {
        assert_eq!(without_timing(x.clone()), without_timing(y.clone()), "case {} differs", x["scenario"]);
    }
}
