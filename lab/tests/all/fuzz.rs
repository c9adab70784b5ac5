//! The short version of the fuzz targets (docs/robustness.md): 10⁴ mutants of valid files
//! per format, each read as the file would be: no panic, no hang, every rejection one line
//! naming the file and the place, what is accepted read back unchanged. The documented runs of
//! 10⁶ inputs each are these tests with `MILLSTONE_FUZZ_INPUTS=1000000`; `cargo fuzz` on the
//! `fuzz/` crate is the coverage-guided kind.

use crate::common;
use millstone_lab::fuzzing;
use millstone_tests::fuzz;

const INPUTS: usize = 10_000;

fn example(rel: &str) -> Vec<u8> {
    std::fs::read(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)).unwrap()
}

/// The valid inputs each target's mutants are made from (also `cargo fuzz`'s seed corpora:
/// [`write_cargo_fuzz_seeds`]).
fn seeds(target: &str) -> Vec<Vec<u8>> {
    match target {
        "scenario_toml" => vec![fuzzing::SEED_SCENARIO.into(), example("launch_configs/reference.toml"), example("launch_configs/reference_mesh.toml")],
        "sweep_toml" => vec![
            b"name = \"s\"\nbase = \"base.toml\"\n[grid]\ncoefficients = [\"standard\", \"calibrated\"]\nrpm = [600.0, 1200.0]\nfill_ratio = [0.04, 0.1]\n[run]\nsettle_s = 0.3\ndrive_s = 1.0\n[output]\ncheckpoint_every_s = 1.0\nplots = false\n".to_vec(),
            b"name = \"t\"\nbase = \"base.toml\"\n[grid]\ncount = [10, 20]\nseed = [1, 2, 3]\ndiameter_m = [0.01]\n".to_vec(),
        ],
        "experiment_toml" => vec![fuzzing::SEED_EXPERIMENT.into()],
        "measured_csv" => {
            // The example's first 40 frames of each run: mutants of all 4118 lines cost 10×.
            let text = String::from_utf8(example("docs/examples/thornton_drops/measured.csv")).unwrap();
            let mut per_run = std::collections::BTreeMap::<&str, usize>::new();
            let head: String = text
                .lines()
                .enumerate()
                .filter(|(k, l)| {
                    let n = per_run.entry(l.split(',').next().unwrap_or("")).or_default();
                    *n += 1;
                    *k == 0 || *n <= 40
                })
                .map(|(_, l)| format!("{l}\n"))
                .collect();
            vec![head.into_bytes()]
        }
        "stl" => {
            let (ascii, bin) = box_stl();
            vec![ascii, bin]
        }
        "lab_checkpoint" => {
            // The first byte picks whether the checksum is made right again (odd).
            let ck = common::big(fuzzing::seed_checkpoint);
            vec![[&[0u8][..], &ck].concat(), [&[1u8][..], &ck].concat()]
        }
        other => panic!("no target {other}"),
    }
}

fn run(target: &str, f: fn(&[u8]) -> Result<bool, String>) -> usize {
    let s = seeds(target);
    let refs: Vec<&[u8]> = s.iter().map(Vec::as_slice).collect();
    let accepted = fuzz(target, &refs, INPUTS, f);
    assert!(accepted >= s.len(), "{target}: the seeds themselves are accepted");
    accepted
}

#[test]
fn scenario_toml() {
    run("scenario_toml", fuzzing::scenario_toml);
}

#[test]
fn sweep_toml() {
    run("sweep_toml", fuzzing::sweep_toml);
}

#[test]
fn experiment_toml() {
    run("experiment_toml", fuzzing::experiment_toml);
}

#[test]
fn measured_csv() {
    run("measured_csv", fuzzing::measured_csv);
}

/// The slowest input the scenario target has met: the reference scenario in a jar of 1.4 m
/// (6.5·10⁴ of the at most 10⁵ fill-lattice cells of its 10 mm balls). Valid, and no hang:
/// finding its lattice sites takes 0.25 s of CPU time (AMD EPYC), 4 s of wall time under a load
/// of 10 on the 2 cores, which the hang check measured before it counted CPU time.
#[test]
fn a_jar_of_many_lattice_cells_is_valid_and_no_hang() {
    let text = String::from_utf8(example("launch_configs/reference.toml")).unwrap();
    let big = text.replace("end_radius_m = 0.020\n", "end_radius_m = 0.7020\n");
    assert_ne!(big, text, "the reference's end radius is 0.020");
    let s = millstone_tests::fuzz_with("scenario_toml, a 1.4 m jar", &[big.as_bytes()], 1, millstone_tests::HANG, fuzzing::scenario_toml);
    assert_eq!(s.accepted, 1, "{s:?}");
}

/// A file that is not UTF-8 text (Latin-1, say) is refused at the line and column of its first
/// bad byte, by every text format's loader.
#[test]
fn text_that_is_not_utf8_is_refused_at_its_line_and_column() {
    let dir = std::env::temp_dir().join(format!("millstone-utf8-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("latin1.toml");
    std::fs::write(&file, b"name = \"caf\xe9\"\n").unwrap();
    let e = millstone_lab::scenario::Scenario::load(&file).unwrap_err().to_string();
    assert_eq!(e, format!("{}:1:12: not UTF-8 text (byte 0xe9 at offset 11)", file.display()));
    let e = millstone_lab::sweep::SweepFile::load(&file).unwrap_err().to_string();
    assert!(e.ends_with("latin1.toml:1:12: not UTF-8 text (byte 0xe9 at offset 11)"), "{e}");
    assert_eq!(millstone_lab::error::utf8("é".as_bytes(), &file).unwrap(), "é");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A closed box, ASCII and binary.
fn box_stl() -> (Vec<u8>, Vec<u8>) {
    let (x, y, z) = (0.03, 0.02, 0.01);
    let c = |i: usize| [if i & 1 == 0 { -x } else { x }, if i & 2 == 0 { -y } else { y }, if i & 4 == 0 { -z } else { z }];
    // Faces of the box, wound so that the normals point inward (into the jar).
    let quads = [[1, 3, 2, 0], [6, 7, 5, 4], [4, 5, 1, 0], [3, 7, 6, 2], [2, 6, 4, 0], [5, 7, 3, 1]];
    let mut tris = Vec::new();
    for q in quads {
        tris.push([c(q[0]), c(q[1]), c(q[2])]);
        tris.push([c(q[0]), c(q[2]), c(q[3])]);
    }
    let mut ascii = String::from("solid box\n");
    let mut bin = vec![0u8; 80];
    bin.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in &tris {
        ascii += "facet normal 0 0 0\nouter loop\n";
        bin.extend_from_slice(&[0u8; 12]);
        for v in t {
            ascii += &format!("vertex {} {} {}\n", v[0], v[1], v[2]);
            for k in v {
                bin.extend_from_slice(&(*k as f32).to_le_bytes());
            }
        }
        ascii += "endloop\nendfacet\n";
        bin.extend_from_slice(&[0u8; 2]);
    }
    ascii += "endsolid box\n";
    (ascii.into_bytes(), bin)
}

#[test]
fn stl_ascii_and_binary() {
    common::big(|| run("stl", fuzzing::stl));
}

#[test]
fn lab_checkpoint() {
    let seeds = seeds("lab_checkpoint");
    common::big(move || {
        let ck = &seeds[0][1..];
        // Every 97th truncation, with and without its checksum made right, and the format
        // versions around this one: refused, one line each.
        for n in (0..ck.len()).step_by(97).chain([ck.len() - 1]) {
            for mode in [0u8, 1] {
                let r = fuzzing::lab_checkpoint(&[&[mode][..], &ck[..n]].concat()).unwrap();
                assert!(!r, "a checkpoint cut at {n} of {} bytes was accepted", ck.len());
            }
        }
        for v in [0u32, 3, 4, 6, u32::MAX] {
            let mut x = seeds[1].clone();
            x[9..13].copy_from_slice(&v.to_le_bytes());
            let r = fuzzing::lab_checkpoint(&x);
            assert!(r.is_ok(), "version {v}: {r:?}");
        }
        run("lab_checkpoint", fuzzing::lab_checkpoint);
    });
}

/// Writes every target's seeds into `fuzz/seeds/<target>/` (the seed corpora of the cargo fuzz
/// runs, docs/robustness.md): `cargo test --release -p millstone-lab --test all fuzz:: -- --ignored`.
#[test]
#[ignore = "writes the cargo-fuzz seed corpora into fuzz/seeds/ (a tool, run by .ci/run with the long tests)"]
fn write_cargo_fuzz_seeds() {
    for t in ["scenario_toml", "sweep_toml", "experiment_toml", "measured_csv", "stl", "lab_checkpoint"] {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/seeds").join(t);
        std::fs::create_dir_all(&dir).unwrap();
        for (k, s) in seeds(t).iter().enumerate() {
            std::fs::write(dir.join(format!("seed-{k}")), s).unwrap();
        }
    }
}
