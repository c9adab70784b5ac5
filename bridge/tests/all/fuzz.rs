//! The short version of the bridge's fuzz targets (docs/robustness.md): 10⁴ mutants of valid
//! inputs each: no panic, no hang, every rejection one line naming the input and the place.
//! The documented runs of 10⁶ inputs each are these tests with `MILLSTONE_FUZZ_INPUTS=1000000`;
//! `cargo fuzz` on the `fuzz/` crate is the coverage-guided kind.

use millstone_bridge::fuzzing;
use millstone_tests::fuzz;

const INPUTS: usize = 10_000;

/// The valid inputs each target's mutants are made from (also `cargo fuzz`'s seed corpora:
/// [`write_cargo_fuzz_seeds`]).
fn seeds(target: &str) -> Vec<Vec<u8>> {
    let example = |rel: &str| std::fs::read(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)).unwrap();
    match target {
        "bridge_config" => vec![
            fuzzing::SEED_CONFIG.into(),
            example("launch_configs/bridge.toml"),
            // The paper's jar, with a facet count of its own (the keys only it accepts).
            fuzzing::SEED_CONFIG.replacen("[scenario]\n", "[scenario]\njar = \"paper\"\nfacets_per_semicircle = 24\n", 1).into(),
        ],
        // One argument per line.
        "ros_args" => vec![
            b"-r\n__ns:=/left\n-r\n__node:=mill_2\n-p\nrpm:=900.0\n-p\nuse_sim_time:=true".to_vec(),
            b"-r\n~/jar_pose:=/pose\n-p\nrpm:=1200\n--params-file\nx.yaml".to_vec(),
            b"--remap\nclock:=/sim/clock\n--param\nrpm:=600".to_vec(),
        ],
        "params_yaml" => vec![
            b"/mill:\n  ros__parameters:\n    rpm: 900.0\n    use_sim_time: true\n".to_vec(),
            b"/**:\n  ros__parameters:\n    rpm: 600\n    nested:\n      a: [1, 2]\nlab:\n  mill:\n    ros__parameters:\n      rpm: 1\n".to_vec(),
        ],
        "bridge_checkpoint" => {
            // The first byte picks whether the checksum is made right again (odd).
            let ck = millstone_bridge::engine::on_big_stack("seed", fuzzing::seed_checkpoint);
            vec![[&[0u8][..], &ck].concat(), [&[1u8][..], &ck].concat()]
        }
        "command_log" => vec![fuzzing::seed_command_log().into_bytes()],
        other => panic!("no target {other}"),
    }
}

fn run(target: &str, f: fn(&[u8]) -> Result<bool, String>) {
    let s = seeds(target);
    let refs: Vec<&[u8]> = s.iter().map(Vec::as_slice).collect();
    let accepted = fuzz(target, &refs, INPUTS, f);
    // The ros_args seed with --params-file names a file that is not there: refused.
    let refused_seeds = usize::from(target == "ros_args");
    assert!(accepted + refused_seeds >= s.len(), "{target}: the seeds themselves are accepted");
}

#[test]
fn bridge_config() {
    run("bridge_config", fuzzing::bridge_config);
}

#[test]
fn ros_args() {
    run("ros_args", fuzzing::ros_args);
}

#[test]
fn params_yaml() {
    run("params_yaml", fuzzing::params_yaml);
}

#[test]
fn bridge_checkpoint() {
    let seeds = seeds("bridge_checkpoint");
    let ck = seeds[0][1..].to_vec();
    // Every 61st truncation, with and without its checksum made right: refused.
    for n in (0..ck.len()).step_by(61) {
        for mode in [0u8, 1] {
            assert_eq!(fuzzing::bridge_checkpoint(&[&[mode][..], &ck[..n]].concat()), Ok(false), "cut at {n}");
        }
    }
    run("bridge_checkpoint", fuzzing::bridge_checkpoint);
}

#[test]
fn command_log() {
    run("command_log", fuzzing::command_log);
}

/// What the 10⁶-input runs found (docs/robustness.md), refused in one line now: a control
/// character in a TOML value the library quotes (its "unknown variant" message) and in a
/// `-p` argument, both escaped; a YAML key or an argument holding ` { ` is the user's text,
/// quoted, not debug text;
/// the namespace `//` panicked (out of bounds) where it is refused.
#[test]
fn the_long_runs_findings() {
    let config = fuzzing::SEED_CONFIG.replace("\"calibrated\"", "\"calib\\rated\"");
    assert_ne!(config, fuzzing::SEED_CONFIG);
    assert_eq!(fuzzing::bridge_config(config.as_bytes()), Ok(false));
    assert_eq!(fuzzing::ros_args(b"--remap\nclock:=/sim/clock\n--param\n\rrpm:=600"), Ok(false));
    assert_eq!(fuzzing::params_yaml(b"/miLl { ros__parameters:\n    rpm: 900.0\n    use_sim_time: true"), Ok(false));
    assert_eq!(fuzzing::ros_args(b"-r\n__ns:=//"), Ok(false));
    assert_eq!(fuzzing::ros_args(b"{ { "), Ok(false));
    assert!(fuzzing::check_rejection("x.yaml: `k`: Foo { a: 1 }", "x.yaml").is_err(), "debug text outside quotes is found");
    // Inputs that are not UTF-8: refused at their line and column, or naming the argument.
    assert_eq!(fuzzing::bridge_config(b"[scenario]\nrpm = \"\xff\""), Ok(false));
    let e = millstone_bridge::config::text_of(b"[scenario]\nrpm = \"\xff\"", std::path::Path::new("c.toml")).unwrap_err();
    assert_eq!(e.to_string(), "c.toml:2:8: not UTF-8 text (byte 0xff at offset 18)");
    assert_eq!(fuzzing::params_yaml(b"/mill:\n  \xff"), Ok(false));
    assert_eq!(fuzzing::command_log(b"{\xff"), Ok(false));
    assert_eq!(fuzzing::ros_args(b"-p\nrpm:=\xff"), Ok(false));
}

/// Writes every target's seeds into `fuzz/seeds/<target>/` (the seed corpora of the cargo fuzz
/// runs, docs/robustness.md): `cargo test --release -p millstone-bridge --test all fuzz:: -- --ignored`.
#[test]
#[ignore = "writes the cargo-fuzz seed corpora into fuzz/seeds/ (a tool, run by .ci/run with the long tests)"]
fn write_cargo_fuzz_seeds() {
    for t in ["bridge_config", "ros_args", "params_yaml", "bridge_checkpoint", "command_log"] {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/seeds").join(t);
        std::fs::create_dir_all(&dir).unwrap();
        for (k, s) in seeds(t).iter().enumerate() {
            std::fs::write(dir.join(format!("seed-{k}")), s).unwrap();
        }
    }
}
