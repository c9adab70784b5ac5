#![allow(dead_code)]
use std::path::{Path, PathBuf};

/// A fresh temporary folder under the target dir.
pub fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A short scenario file: 24 × 10 mm, calibrated, 600 rpm.
pub fn short_scenario(dir: &Path, name: &str, settle: f64, drive: f64) -> PathBuf {
    let text = format!(
        r#"name = "{name}"
[balls]
diameter_m = 0.010
fill_ratio = 0.10
[coefficients]
set = "calibrated"
[run]
rpm = 600.0
settle_s = {settle}
drive_s = {drive}
seed = 3
[output]
series_every_s = 0.002
plots = false
"#
    );
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs on a big stack (lab worlds are large values).
pub fn big<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    millstone_lab::sim::with_big_stack(f)
}

/// xorshift64* and Box–Muller: reproducible normal deviates without a dependency.
pub struct Rng(pub u64);
impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        (-2.0 * self.uniform().ln()).sqrt() * (2.0 * std::f64::consts::PI * self.uniform()).cos()
    }
}
