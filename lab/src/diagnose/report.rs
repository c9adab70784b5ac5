//! report.json of the contract (`baseline`, `verdict`, `cause`, `evidence`, `extended`, `gain`,
//! `candidates`), with further fields: the noise estimate, the test, the signatures, the
//! parameters' uncertainties, information criteria, the held-out split, timings.

use super::data::DataIssue;
use super::select::Selection;
use super::signatures::Signature;
use super::stats::{NoiseEstimate, VarianceTest};
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Serialize)]
pub struct BaselineReport {
    /// RMS distance between measured and simulated centre over every frame of every run [m].
    pub rmse_m: f64,
    /// The same over the held-out runs only [m].
    pub heldout_rmse_m: f64,
    /// The same over the runs the candidates are fitted on [m].
    pub fit_rmse_m: f64,
    pub parameters: BTreeMap<String, f64>,
    /// The test of the verdict.
    pub test: VarianceTest,
}

#[derive(Clone, Debug, Serialize)]
pub struct ExtendedReport {
    pub cause: String,
    pub rmse_m: f64,
    pub heldout_rmse_m: f64,
    pub fit_rmse_m: f64,
    /// Fitted values (on the fit runs) of the parameters the candidate fits.
    pub parameters: BTreeMap<String, f64>,
    /// Their standard errors √(statistical² + numerical²).
    pub uncertainties: BTreeMap<String, f64>,
    /// From the fit's covariance σ² (JᵀJ)⁻¹ (σ = 1 in noise units; inflated by χ²/ν > 1).
    pub statistical_uncertainties: BTreeMap<String, f64>,
    /// The simulation's own error: twice the shift of the solution when it is refitted with the
    /// fit runs simulated at dt/2.
    pub numerical_uncertainties: BTreeMap<String, f64>,
    /// Parameters kept at their baseline or fixed value (not determined by this rig's data,
    /// or fixed by the candidate's definition).
    pub fixed: BTreeMap<String, f64>,
    /// Derived quantities (e.g. the critical impact speed of a film).
    pub derived: BTreeMap<String, f64>,
    /// The test of the extended model's held-out residual against the noise.
    pub heldout_test: Option<VarianceTest>,
    /// The step its parameters were fitted at [s] (finer than `numerics.dt_s` when the
    /// simulation's own error in them exceeded their statistical error there).
    pub time_step_s: f64,
    /// Per run: the written model's RMSE and the baseline's (every run, fit and held-out).
    pub runs: Vec<RunRmse>,
}

/// One run's RMSE under the extended model and the baseline [m].
#[derive(Clone, Debug, Serialize)]
pub struct RunRmse {
    pub run: u64,
    pub heldout: bool,
    pub rmse_m: f64,
    pub baseline_rmse_m: f64,
}

/// One form of a cause with several (air drag linear or quadratic, `lubrication` as a
/// restitution law or a liquid bridge, `restitution_velocity` viscoelastic or plastic).
#[derive(Clone, Debug, Serialize)]
pub struct FormReport {
    pub form: String,
    pub heldout_rmse_m: f64,
    pub fit_chi2: f64,
    pub parameters: BTreeMap<String, f64>,
    /// The form that stands for the cause.
    pub chosen: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct CandidateReport {
    pub cause: String,
    pub heldout_rmse_m: Option<f64>,
    pub rmse_m: Option<f64>,
    pub fit_rmse_m: Option<f64>,
    pub parameters: BTreeMap<String, f64>,
    pub uncertainties: BTreeMap<String, f64>,
    pub statistical_uncertainties: BTreeMap<String, f64>,
    pub numerical_uncertainties: BTreeMap<String, f64>,
    pub fixed: BTreeMap<String, f64>,
    /// The selection's confidence for the winner, 0 for the others.
    pub score: f64,
    /// χ² of the fit runs, its number of residuals, the number of fitted parameters.
    pub fit_chi2: Option<f64>,
    pub heldout_chi2: Option<f64>,
    pub n_parameters: usize,
    /// AIC = χ² + 2k, BIC = χ² + k ln N on the fit runs (σ known from the noise estimate).
    pub aic: Option<f64>,
    pub bic: Option<f64>,
    /// Parameters of new physics beyond the lab's coefficients (misfit: 0).
    pub added_parameters: usize,
    /// Integrated autocorrelation time of its fit residuals (the covariance is inflated by it).
    pub autocorrelation_time: Option<f64>,
    /// A cause of its own (its added parameters distinguishable from zero).
    pub eligible: bool,
    /// Within the held-out uncertainty of the best candidate.
    pub tied_with_best: bool,
    pub note: String,
    /// Starts of the multi-start fit.
    pub starts: usize,
    pub evaluations: usize,
    /// `evaluations` by stage of the fit (scan, LM, σ_num's grids and refit, refinement).
    pub evaluations_by_stage: BTreeMap<String, usize>,
    pub wall_time_s: f64,
    /// The forms fitted for this cause, when it has several.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub forms: Vec<FormReport>,
}

/// What `gain` means.
pub const GAIN_DEFINITION: &str = "g = (MSE_base − MSE_ext) / (MSE_base − 3σ_tot²) over the held-out frames (each run on the pooled noise): the \
fraction of the baseline's excess over the noise that the extended model removes, 1 when it leaves only noise, 0 when it is no better than the \
baseline; σ and the 95 % interval by the delta method (the paired standard error of the difference, the noise estimate's and the frames' share \
of the baseline's excess)";

#[derive(Clone, Debug, Serialize)]
pub struct Split {
    pub fit_runs: Vec<u64>,
    pub heldout_runs: Vec<u64>,
    pub rule: &'static str,
}

#[derive(Clone, Debug, Serialize)]
pub struct Numerics {
    pub dt_s: f64,
    /// RMS of one coordinate between the baseline at dt and at dt/2, doubled (first-order
    /// Richardson estimate of the simulation's own error) [m].
    pub numerical_error_m: f64,
    pub threads: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub experiment: String,
    pub rig: String,
    pub runs: usize,
    pub frames: usize,
    pub baseline: BaselineReport,
    /// "consistent" | "discrepancy".
    pub verdict: String,
    pub cause: String,
    /// How sure the named cause is, in [0, 1] (docs/diagnose.md): the selection's Φ of its
    /// smallest margin, times the fraction of the baseline's excess variance it removes when its
    /// held-out residual is still significant; for `none` from the test's p (or, for a
    /// significant excess within the tolerance, 1 − excess/tolerance); for `unexplained` the
    /// fraction of the excess the best candidate leaves.
    pub confidence: f64,
    pub evidence: String,
    pub extended: ExtendedReport,
    /// The gain on the excess over the noise of the written model on the held-out runs
    /// ([`GAIN_DEFINITION`]): 1 when it leaves only noise there, 0 when it is no better than the
    /// baseline.
    pub gain: f64,
    /// Its standard error and 95 % interval.
    pub gain_sigma: f64,
    pub gain_interval: [f64; 2],
    pub gain_definition: &'static str,
    /// The same gain over every run, fit and held-out, of the written model.
    pub gain_all_runs: f64,
    /// The former figure, 1 − extended.heldout_rmse / baseline.heldout_rmse (at most about
    /// 1 − √3 σ / baseline.heldout_rmse, however good the model).
    pub rmse_gain: f64,
    pub candidates: Vec<CandidateReport>,
    /// How the candidates were compared and which won (docs/diagnose.md, "Selection").
    pub selection: Selection,
    /// Problems of the data, found and handled before the verdict (empty: none found).
    pub data_issues: Vec<DataIssue>,
    pub signatures: Vec<Signature>,
    pub noise: NoiseEstimate,
    pub split: Split,
    pub numerics: Numerics,
    pub wall_time_s: f64,
}
