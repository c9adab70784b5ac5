//! The diagnose report of a small hidden-restitution case, bit for bit: report.json (every line
//! but the `wall_time_s` ones, which are clocks) against lab/tests/data/diagnose_reference_report.json,
//! written by `millstone diagnose` on the same files before `build_report` and `fit_form` were
//! split (branch issue28 at 4019664). A change of any number, note, order or key fails: the
//! report holds six causes, three with two forms, a skipped cause and the winner's refinement.

use crate::diagnose_support;
use diagnose_support::*;
use millstone_kernel::Coefficients;
use millstone_lab::diagnose::{synth, Cause, ModelSpec};

/// The lines of a report without its clocks.
fn without_clocks(text: &str) -> Vec<&str> {
    text.lines().filter(|l| !l.trim_start().starts_with("\"wall_time_s\"")).collect()
}

#[test]
fn report_is_the_stored_one_bit_for_bit() {
    let base = Coefficients::CALIBRATED;
    let exp = synth::drop_experiment("report bits", base, &[0.1, 0.2, 0.3], 0.35);
    let truth = ModelSpec::with(base, Cause::RestitutionVelocity, 2.5e-5);
    let (_, dir) = hidden("report_bits", &exp, &truth, &camera(11, 1e-3), None);
    let json = dir.join("report.json");
    let got = std::fs::read_to_string(&json).unwrap();
    let stored_path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/diagnose_reference_report.json");
    let stored = std::fs::read_to_string(&stored_path).unwrap_or_else(|e| panic!("{}: {e}", stored_path.display()));
    let (got, stored) = (without_clocks(&got), without_clocks(&stored));
    for (i, (a, b)) in got.iter().zip(&stored).enumerate() {
        assert_eq!(a, b, "line {} of {} (clocks left out) differs from {}", i + 1, json.display(), stored_path.display());
    }
    assert_eq!(got.len(), stored.len(), "{} lines against the stored {}", got.len(), stored.len());
}
