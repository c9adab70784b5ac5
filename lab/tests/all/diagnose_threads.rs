//! The diagnosis does not depend on the thread count: the fit runs of one residual evaluation
//! are simulated side by side when a fit runs alone (misfit first, the winner's refinement),
//! the candidates side by side otherwise; the residuals are joined in run order, so every
//! number of the report is the same bit for bit with one thread and with two.

use crate::diagnose_support;
use diagnose_support::*;
use millstone_kernel::Coefficients;
use millstone_lab::diagnose::independent::{self, Contact, Drag, Physics};
use millstone_lab::diagnose::{diagnose_files, synth, Options};

#[test]
fn one_thread_and_two_give_the_same_report() {
    let exp = synth::drop_experiment("threads", Coefficients { restitution: 0.3, ..Coefficients::CALIBRATED }, &[0.1, 0.2], 0.3);
    let physics = Physics { contact: Contact::Hooke { restitution: 0.42, v_match_m_s: 1.5 }, drag: Drag::default() };
    let meas = independent::record(&exp, &physics, &camera(7, 1e-3));
    let dir = tmp("threads");
    let (e, m) = synth::write_files(&dir, &exp, &meas).unwrap();
    let run = |threads: usize| diagnose_files(&e, &m, &Options { threads, ..Options::default() }).unwrap();
    let (a, b) = (run(1), run(2));
    assert_eq!(a.cause, b.cause);
    assert_eq!(a.extended.parameters, b.extended.parameters);
    assert_eq!(a.extended.uncertainties, b.extended.uncertainties);
    assert_eq!(a.extended.time_step_s, b.extended.time_step_s);
    let chi2 = |r: &millstone_lab::diagnose::Report| r.candidates.iter().map(|c| (c.cause.clone(), c.fit_chi2.map(f64::to_bits))).collect::<Vec<_>>();
    assert_eq!(chi2(&a), chi2(&b));
    assert!(a.extended.parameters.contains_key("restitution"), "a refitted restitution: {:?}", a.extended.parameters);
}
