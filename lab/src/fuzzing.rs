//! The fuzz targets of the lab's file formats (docs/robustness.md): one function per format,
//! called by the `cargo fuzz` targets in `fuzz/` and, a few thousand inputs each, by the
//! tests (`tests/fuzz.rs`). Each reads arbitrary bytes as that file would be read and checks:
//! no panic and no hang (the callers catch and time them), and
//!
//! - a rejection is one line that starts with the file's name and names the place: a line and
//!   column (`FILE:LINE:COLUMN: …`), a key (`` `key` ``, `key = value`), or a byte range;
//! - what is accepted survives its own writer: written out and read back, it is the same.
//!
//! `Ok(true)`: accepted, `Ok(false)`: refused as it should be, `Err`: a property is broken.

use crate::diagnose::experiment::Experiment;
use crate::diagnose::measured::Measured;
use crate::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The name the targets give their input (errors must start with it).
pub const FILE: &str = "fuzz-input.toml";

/// Checks that `e` is a good rejection of `file`'s content.
pub fn check_rejection(e: &str, file: &str) -> Result<bool, String> {
    if e.contains('\n') || e.contains('\r') {
        return Err(format!("a rejection on more than one line: {e:?}"));
    }
    let Some(rest) = e.strip_prefix(file) else {
        return Err(format!("a rejection that does not start with the file's name `{file}`: {e}"));
    };
    let line_column = rest.strip_prefix(':').is_some_and(|r| r.starts_with(|c: char| c.is_ascii_digit()));
    let key = rest.contains('`') || rest.contains(" = ");
    let bytes = rest.contains("byte");
    if !(line_column || key || bytes) {
        return Err(format!("a rejection that names no place (line, key or bytes): {e}"));
    }
    if e.contains("Some(") || e.contains("String(") || e.contains("Double(") || e.contains("Integer(") {
        return Err(format!("Rust debug text in a rejection: {e}"));
    }
    Ok(false)
}

/// The input as its file's text ([`crate::error::utf8`], as the loaders read it): `Err` is the
/// verdict on its refusal.
fn text<'a>(data: &'a [u8], file: &Path) -> Result<&'a str, Result<bool, String>> {
    crate::error::utf8(data, file).map_err(|e| check_rejection(&e.to_string(), &file.display().to_string()))
}

/// A folder of this process for the targets that need files beside their input (a sweep's
/// base scenario), made once.
fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("millstone-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("a temporary folder");
        std::fs::write(d.join("base.toml"), SEED_SCENARIO).expect("write the base scenario");
        d
    })
}

/// A small valid scenario (the seed of the scenario and sweep targets, a sweep's base).
pub const SEED_SCENARIO: &str = "name = \"fuzz\"\n[balls]\ndiameter_m = 0.010\nfill_ratio = 0.10\n[coefficients]\nset = \"calibrated\"\n\
[run]\nrpm = 600.0\nsettle_s = 0.01\ndrive_s = 0.02\nseed = 3\n[output]\nseries_every_s = 0.002\nplots = false\n";

/// Scenario TOML ([`Scenario::parse`]); an accepted one is written ([`Scenario::to_toml`]) and
/// read back unchanged.
pub fn scenario_toml(data: &[u8]) -> Result<bool, String> {
    let text = match text(data, Path::new(FILE)) {
        Ok(t) => t,
        Err(verdict) => return verdict,
    };
    match Scenario::parse(text, Path::new(FILE)) {
        Ok(s) => {
            let again = Scenario::parse(&s.to_toml(), Path::new(FILE)).map_err(|e| format!("its own TOML is refused: {e}"))?;
            if again != s {
                return Err(format!("written and read back it differs:\n{:?}\n{:?}", s, again));
            }
            Ok(true)
        }
        Err(e) => check_rejection(&e.to_string(), FILE),
    }
}

/// Sweep TOML ([`crate::sweep::SweepFile::parse`], then its grid expanded over a valid base).
pub fn sweep_toml(data: &[u8]) -> Result<bool, String> {
    let file = scratch().join(FILE);
    let name = file.display().to_string();
    let text = match text(data, &file) {
        Ok(t) => t,
        Err(verdict) => return verdict,
    };
    let parsed = crate::sweep::SweepFile::parse(text, &file).and_then(|s| s.expand(&file).map(|cases| (s, cases)));
    match parsed {
        Ok((s, cases)) => {
            if cases.is_empty() || cases.len() > crate::sweep::MAX_CASES {
                return Err(format!("{} cases accepted", cases.len()));
            }
            let _ = s.dir();
            Ok(true)
        }
        // The base scenario's own errors name it, not the sweep file.
        Err(e) if e.to_string().starts_with(&scratch().join("base.toml").display().to_string()) => Ok(false),
        Err(e) => check_rejection(&e.to_string(), &name),
    }
}

/// The example experiment of docs/examples/thornton_drops (what the CSV target reads against).
pub const SEED_EXPERIMENT: &str = include_str!("../../docs/examples/thornton_drops/experiment.toml");

/// diagnose's experiment TOML ([`Experiment::parse`]); an accepted one is written and read
/// back unchanged.
pub fn experiment_toml(data: &[u8]) -> Result<bool, String> {
    let text = match text(data, Path::new(FILE)) {
        Ok(t) => t,
        Err(verdict) => return verdict,
    };
    match Experiment::parse(text, Path::new(FILE)) {
        Ok(e) => {
            let again = Experiment::parse(&e.to_toml(), Path::new(FILE)).map_err(|e| format!("its own TOML is refused: {e}"))?;
            if again.to_toml() != e.to_toml() {
                return Err("written and read back it differs".into());
            }
            Ok(true)
        }
        Err(e) => check_rejection(&e.to_string(), FILE),
    }
}

/// diagnose's measured CSV ([`Measured::parse`] against the example experiment); an accepted
/// one is written ([`Measured::to_csv`]) and read back with the same frames.
pub fn measured_csv(data: &[u8]) -> Result<bool, String> {
    static EXP: OnceLock<Experiment> = OnceLock::new();
    let exp = EXP.get_or_init(|| Experiment::parse(SEED_EXPERIMENT, Path::new("experiment.toml")).expect("the example experiment parses"));
    let file = "fuzz-input.csv";
    let text = match text(data, Path::new(file)) {
        Ok(t) => t,
        Err(verdict) => return verdict,
    };
    match Measured::parse(text, Path::new(file), exp, Path::new("experiment.toml")) {
        Ok(m) => {
            let again = Measured::parse(&m.to_csv(), Path::new(file), exp, Path::new("experiment.toml")).map_err(|e| format!("its own CSV is refused: {e}"))?;
            if again.frames() != m.frames() {
                return Err(format!("written and read back: {} frames, then {}", m.frames(), again.frames()));
            }
            Ok(true)
        }
        Err(e) => check_rejection(&e.to_string(), file),
    }
}

/// Triangles of the STL target's mesh (the lab's [`crate::mesh::MAX_TRIANGLES`] is the same
/// code at a larger capacity).
pub const STL_TRIANGLES: usize = 512;

/// STL, ASCII or binary: read, validated and indexed as a scenario's `jar.mesh_file` is
/// (`TriMesh::from_stl`, `MeshWall::from_mesh`, for 10 mm balls). Needs a large stack: call on
/// [`crate::sim::with_big_stack`]'s thread.
pub fn stl(data: &[u8]) -> Result<bool, String> {
    use millstone_kernel::mesh::{MeshOptions, MeshWall, TriMesh};
    let opts = MeshOptions::new(0.005 * 1.2);
    let file = "fuzz-input.stl";
    let refused = |e: millstone_kernel::mesh::MeshError| check_rejection(&format!("{file}: `jar.mesh_file`: {e}"), file);
    let mesh = match TriMesh::<STL_TRIANGLES>::from_stl(data, &opts) {
        Ok(m) => m,
        Err(e) => return refused(e),
    };
    let (lo, hi) = mesh.bounds();
    if !(lo.x <= hi.x && lo.y <= hi.y && lo.z <= hi.z) || mesh.is_empty() {
        return Err(format!("an accepted mesh with bounds {lo:?}..{hi:?} and {} triangles", mesh.len()));
    }
    match MeshWall::<STL_TRIANGLES, 4096, 65536>::from_mesh(mesh, &opts) {
        Ok(w) => {
            drop(w);
            Ok(true)
        }
        Err(e) => refused(e),
    }
}

/// A valid lab checkpoint (the seed of the checkpoint target): the seed scenario run a few
/// hundred steps. Needs a large stack.
pub fn seed_checkpoint() -> Vec<u8> {
    let dir = scratch().join("seed-checkpoint");
    let scen = dir.join("s.toml");
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    std::fs::write(&scen, SEED_SCENARIO).expect("write the seed scenario");
    let opts = crate::run::RunOptions { out: Some(dir.clone()), quiet: true, force: true, interrupt_after_steps: Some(300), ..Default::default() };
    crate::run::run(Some(&scen), &opts).expect("the seed scenario runs");
    std::fs::read(dir.join("checkpoint.bin")).expect("the seed checkpoint")
}

/// Lab checkpoints ([`crate::checkpoint::load_bytes`]): truncated, bit-flipped, of another
/// version, or with a valid checksum over changed content (the first byte of the input picks:
/// odd, the checksum is recomputed, so that what follows it is read). An accepted one, written
/// again and read back, is written to the same bytes once more. Needs a large stack.
pub fn lab_checkpoint(data: &[u8]) -> Result<bool, String> {
    let Some((&mode, rest)) = data.split_first() else { return Ok(false) };
    let mut bytes = rest.to_vec();
    if mode & 1 == 1 && bytes.len() >= 8 {
        let n = bytes.len() - 8;
        let sum = crate::scenario::fnv1a(&bytes[..n]);
        bytes[n..].copy_from_slice(&sum.to_le_bytes());
    }
    let file = "fuzz-input.bin";
    // The last accepted input's run, restored into when the next is of the same scenario (as a
    // new world would be: every value is overwritten), the other kept fresh for the read-back.
    static SPARE: std::sync::Mutex<(Option<crate::sim::Run>, Option<crate::sim::Run>)> = std::sync::Mutex::new((None, None));
    let mut spare = SPARE.lock().unwrap_or_else(|p| p.into_inner());
    match crate::checkpoint::load_bytes_with(&bytes, Path::new(file), None, &mut spare.0) {
        Ok((mut run, lab)) => {
            let written = crate::checkpoint::encode(&mut run, lab).map_err(|e| format!("an accepted checkpoint cannot be written again: {e}"))?;
            let (mut r2, lab2) = crate::checkpoint::load_bytes_with(&written, Path::new(file), None, &mut spare.1).map_err(|e| format!("written again it is refused: {e}"))?;
            if crate::checkpoint::encode(&mut r2, lab2)? != written {
                return Err("written again and read back it differs".into());
            }
            *spare = (Some(run), Some(r2));
            Ok(true)
        }
        Err(e) => check_rejection(&e.to_string(), file),
    }
}
