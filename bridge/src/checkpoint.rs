//! A small, self-contained checkpoint of the bridge's kernel state.
//!
//! Format (all little-endian):
//!
//! | bytes | what |
//! | --- | --- |
//! | 8 | magic `MLSTCKPT` |
//! | 4 | format version ([`VERSION`]) |
//! | 4 | reserved (0) |
//! | 8 | scenario hash of the bridge config ([`crate::config::BridgeConfig::scenario_hash`]) |
//! | 8 | ball capacity N, 8 contact capacity C |
//! | 8 | step |
//! | 8 | number of values n |
//! | 8 n | the values [`World::visit_state`] visits, in its order: `u64` as is, `f64` as its bits |
//! | 8 | FNV-1a of the value bytes |
//!
//! Written atomically ([`crate::files::write_atomic`]).

use std::path::Path;

use millstone_kernel::snapshot::{SnapshotError, StateVisitor};

use crate::config::fnv1a;
use crate::engine::{MillWorld, N_BALLS, N_PAIRS};

pub const MAGIC: &[u8; 8] = b"MLSTCKPT";
pub const VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 4 + 8 + 8 + 8 + 8 + 8;

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{file}: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}: not a millstone bridge checkpoint (bytes 0..8 are not the magic `MLSTCKPT`, or the file is shorter than a header)")]
    Magic { file: String },
    #[error("{file}: checkpoint format version {found} (bytes 8..12), this bridge reads version {VERSION}")]
    Version { file: String, found: u32 },
    #[error("{file}: checkpoint of another scenario (bytes 16..24: hash {found:#018x}, this config has {expected:#018x})")]
    Scenario { file: String, found: u64, expected: u64 },
    #[error("{file}: checkpoint capacities N = {n}, C = {c} (bytes 24..40); this bridge has N = {N_BALLS}, C = {N_PAIRS}")]
    Capacity { file: String, n: u64, c: u64 },
    #[error("{file}: truncated or corrupt checkpoint ({what})")]
    Corrupt { file: String, what: String },
    #[error("{file}: bytes {HEADER}..: {source}")]
    State { file: String, source: SnapshotError },
}

struct Writer(Vec<u8>, u64);
impl StateVisitor for Writer {
    fn f64(&mut self, x: &mut f64) {
        self.0.extend_from_slice(&x.to_bits().to_le_bytes());
        self.1 += 1;
    }
    fn u64(&mut self, x: &mut u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
        self.1 += 1;
    }
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    short: bool,
}
impl Reader<'_> {
    fn next(&mut self) -> u64 {
        match self.data.get(self.pos..self.pos + 8) {
            Some(b) => {
                self.pos += 8;
                u64::from_le_bytes(b.try_into().unwrap())
            }
            None => {
                self.short = true;
                0
            }
        }
    }
}
impl StateVisitor for Reader<'_> {
    fn f64(&mut self, x: &mut f64) {
        *x = f64::from_bits(self.next());
    }
    fn u64(&mut self, x: &mut u64) {
        *x = self.next();
    }
}

/// The checkpoint bytes of a world.
pub fn encode(world: &mut MillWorld, scenario_hash: u64) -> Result<Vec<u8>, SnapshotError> {
    let mut w = Writer(Vec::with_capacity(1 << 16), 0);
    world.visit_state(&mut w)?;
    let mut out = Vec::with_capacity(HEADER + w.0.len() + 8);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&scenario_hash.to_le_bytes());
    out.extend_from_slice(&(N_BALLS as u64).to_le_bytes());
    out.extend_from_slice(&(N_PAIRS as u64).to_le_bytes());
    out.extend_from_slice(&world.step_count().to_le_bytes());
    out.extend_from_slice(&w.1.to_le_bytes());
    out.extend_from_slice(&w.0);
    out.extend_from_slice(&fnv1a(&w.0).to_le_bytes());
    Ok(out)
}

/// Writes a checkpoint of `world` to `path` atomically.
pub fn save(path: &Path, world: &mut MillWorld, scenario_hash: u64) -> Result<(), CheckpointError> {
    let file = path.display().to_string();
    let bytes = encode(world, scenario_hash).map_err(|source| CheckpointError::State { file: file.clone(), source })?;
    crate::files::write_atomic(path, &bytes).map_err(|source| CheckpointError::Io { file, source })
}

/// Restores a checkpoint into `world` (built from the same scenario). `file` names it in errors.
pub fn decode(bytes: &[u8], file: &str, world: &mut MillWorld, scenario_hash: u64) -> Result<(), CheckpointError> {
    let file = file.to_string();
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap());
    if bytes.len() < HEADER + 8 || &bytes[..8] != MAGIC {
        return Err(CheckpointError::Magic { file });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    if version != VERSION {
        return Err(CheckpointError::Version { file, found: version });
    }
    let reserved = u32::from_le_bytes(bytes[12..16].try_into().unwrap());
    if reserved != 0 {
        return Err(CheckpointError::Corrupt { file, what: format!("bytes 12..16 are reserved (0), found {reserved}") });
    }
    let found = u64_at(16);
    if found != scenario_hash {
        return Err(CheckpointError::Scenario { file, found, expected: scenario_hash });
    }
    let (n, c) = (u64_at(24), u64_at(32));
    if n != N_BALLS as u64 || c != N_PAIRS as u64 {
        return Err(CheckpointError::Capacity { file, n, c });
    }
    let count = u64_at(48);
    let values = &bytes[HEADER..bytes.len() - 8];
    if count.checked_mul(8) != Some(values.len() as u64) {
        return Err(CheckpointError::Corrupt {
            file,
            what: format!("{} value bytes from byte {HEADER}, bytes 48..56 say {count} values", values.len()),
        });
    }
    if fnv1a(values) != u64_at(bytes.len() - 8) {
        return Err(CheckpointError::Corrupt { file, what: format!("checksum mismatch over bytes {HEADER}..{}", bytes.len() - 8) });
    }
    let mut r = Reader { data: values, pos: 0, short: false };
    world.visit_state(&mut r).map_err(|source| CheckpointError::State { file: file.clone(), source })?;
    if r.short || r.pos != values.len() {
        return Err(CheckpointError::Corrupt { file, what: format!("bytes {HEADER}..: {count} values, the world's state has another count") });
    }
    if world.step_count() != u64_at(40) {
        return Err(CheckpointError::Corrupt {
            file,
            what: format!("bytes 40..48 say step {}, the state is at step {}", u64_at(40), world.step_count()),
        });
    }
    Ok(())
}

/// Reads a checkpoint file into `world`.
pub fn load(path: &Path, world: &mut MillWorld, scenario_hash: u64) -> Result<(), CheckpointError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io { file: file.clone(), source })?;
    decode(&bytes, &file, world, scenario_hash)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{Engine, on_big_stack};

    #[test]
    fn round_trip_continues_bit_identically() {
        on_big_stack("t", || {
            let cfg = crate::engine::tests::small_config("");
            let h = cfg.scenario_hash();
            let mut a = Engine::new(&cfg).unwrap();
            for _ in 0..3000 {
                a.step().unwrap();
            }
            let bytes = encode(&mut a.world, h).unwrap();
            let mut b = Engine::new(&cfg).unwrap();
            decode(&bytes, "mem", &mut b.world, h).unwrap();
            assert_eq!(a.world.state_hash(), b.world.state_hash());
            for _ in 0..3000 {
                a.world.step().unwrap();
                b.world.step().unwrap();
            }
            assert_eq!(a.world.state_hash(), b.world.state_hash());
        });
    }

    #[test]
    fn the_papers_jar_round_trips_with_its_wall_contacts() {
        on_big_stack("t", || {
            let cfg = crate::engine::tests::reference_in("jar = \"paper\"");
            let h = cfg.scenario_hash();
            let mut a = Engine::new(&cfg).unwrap();
            // 0.1 s: the charge rests on the facets, so the checkpoint holds open wall contacts.
            a.world.run((0.1 / cfg.scenario.dt_s) as u64).unwrap();
            assert!(a.world.balls_on_wall() > 0, "balls on the facets at the checkpoint");
            let bytes = encode(&mut a.world, h).unwrap();
            let mut b = Engine::new(&cfg).unwrap();
            decode(&bytes, "mem", &mut b.world, h).unwrap();
            assert_eq!(a.world.state_hash(), b.world.state_hash());
            a.world.run(20_000).unwrap();
            b.world.run(20_000).unwrap();
            assert_eq!(a.world.state_hash(), b.world.state_hash());
            // The analytic jar's checkpoint is not the paper jar's.
            let analytic = crate::engine::tests::reference_in("");
            let mut c = Engine::new(&analytic).unwrap();
            assert!(decode(&bytes, "mem", &mut c.world, analytic.scenario_hash()).is_err());
        });
    }

    #[test]
    fn refuses_other_scenarios_and_damage() {
        on_big_stack("t", || {
            let cfg = crate::engine::tests::small_config("");
            let h = cfg.scenario_hash();
            let mut a = Engine::new(&cfg).unwrap();
            a.world.run(100).unwrap();
            let bytes = encode(&mut a.world, h).unwrap();
            let mut b = Engine::new(&cfg).unwrap();
            let e = decode(&bytes, "x.ckpt", &mut b.world, h ^ 1).unwrap_err().to_string();
            assert!(e.starts_with("x.ckpt: checkpoint of another scenario"), "{e}");
            let mut bad = bytes.clone();
            bad[HEADER + 80] ^= 1;
            let e = decode(&bad, "x.ckpt", &mut b.world, h).unwrap_err().to_string();
            assert!(e.contains("checksum"), "{e}");
            let e = decode(&bytes[..bytes.len() - 16], "x.ckpt", &mut b.world, h).unwrap_err().to_string();
            assert!(e.contains("corrupt"), "{e}");
        });
    }
}
