//! Predictions: the paper's own case, other free variables, a changed fill ratio through the
//! master curves, and --verify.

use crate::common;
use millstone_lab::predict::{predict, verify, Change};
use millstone_lab::Scenario;
use std::path::Path;

fn reference() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_configs/reference.toml")).unwrap()
}

#[test]
fn paper_case_600_rpm_10_mm_to_5_mm() {
    let (p, s) = predict(&reference(), &Change { diameter_m: Some(0.005), ..Default::default() }, None).unwrap();
    assert!((p.predicted.rpm - 1697.056).abs() < 0.01, "{}", p.predicted.rpm);
    assert_eq!(p.predicted.balls, 191);
    assert!((p.energy_ratio_normal - 1.0).abs() < 1e-12 && (p.energy_ratio_tangential - 1.0).abs() < 1e-12);
    assert!((p.frequency_per_ball_ratio - 2f64.powf(1.5)).abs() < 1e-9);
    assert!(p.notes.iter().any(|n| n.contains("f_coll/n_ball")));
    assert_eq!(s.run.rpm, p.predicted.rpm);
    assert_eq!(s.ball_count(), 191);
}

#[test]
fn other_free_variables() {
    let r = reference();
    // Double the density at the same rpm: hold ρ A² d³ ω² by the amplitude: A' = A / √2.
    let (p, _) = predict(&r, &Change { density_kg_m3: Some(15400.0), solve: Some("amplitude".into()), ..Default::default() }, None).unwrap();
    assert!((p.predicted.amplitude_m - 0.017 / 2f64.sqrt()).abs() < 1e-12);
    // Halve the amplitude, solve density: ρ' = 4 ρ.
    let (p, _) = predict(&r, &Change { amplitude_m: Some(0.0085), solve: Some("density".into()), ..Default::default() }, None).unwrap();
    assert!((p.predicted.density_kg_m3 - 4.0 * 7700.0).abs() < 1e-6);
    let e = predict(&r, &Change { solve: Some("temperature".into()), ..Default::default() }, None).unwrap_err().to_string();
    assert!(e.contains("--solve") && e.contains("temperature"));
    // A changed fill ratio needs master curves.
    let e = predict(&r, &Change { fill_ratio: Some(0.2), ..Default::default() }, None).unwrap_err().to_string();
    assert!(e.contains("master"), "{e}");
}

#[test]
fn verify_measures_what_is_achieved() {
    common::big(|| {
        let dir = common::tmp("predict_verify");
        let mut r = reference();
        r.run.settle_s = 0.05;
        let (_, s) = predict(&r, &Change { diameter_m: Some(0.005), ..Default::default() }, None).unwrap();
        let v = verify(&r, &s, &dir, Some(0.1)).unwrap();
        assert!(v.reference_mean_normal_j > 0.0 && v.predicted_mean_normal_j > 0.0);
        assert!(v.deviation_normal.is_finite() && v.deviation_f_per_ball.is_finite());
        assert!((v.drive_s - 0.1).abs() < 1e-5);
        // The reference's measured window: at most the drive, at least its second half.
        assert!(v.window_s <= 0.1 + 1e-5 && v.window_s >= 0.05 - 1e-5, "{}", v.window_s);
        // Each difference carries its interval, and the report prints "x ± h %".
        let h = v.deviation_normal_half_width.expect("an interval");
        assert!(h > 0.0 && h.is_finite());
        assert!(v.deviation_f_per_ball_half_width.is_some());
        let text = millstone_lab::predict::percent(v.deviation_normal, Some(h));
        assert!(text.contains(" ± "), "{text}");
        assert!(dir.join("predicted/results.json").exists());
    });
}

fn cli(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_millstone")).args(args).output().unwrap()
}

/// What a new user hit: a bad value on the command line blamed the reference file, a negative
/// one was read as a flag, a diameter that leaves no balls said "0 balls" and exited 0, and a
/// second prediction replaced the first without a word.
#[test]
fn command_line_values_are_checked_as_such() {
    let dir = common::tmp("predict_cli");
    let reference = concat!(env!("CARGO_MANIFEST_DIR"), "/../launch_configs/reference.toml");
    let out = dir.to_str().unwrap();
    for (value, expect) in [("nan", "--diameter-m"), ("-0.005", "--diameter-m"), ("0", "--diameter-m")] {
        let o = cli(&["predict", reference, "--diameter-m", value, "--out", out]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{value}: {e}");
        assert!(e.contains("<command line>") && e.contains(expect) && e.to_lowercase().contains(value), "{value}: {e}");
    }
    // A value that is a number but gives an impossible scenario: the error says it is the
    // predicted scenario from this change, not the reference file.
    for value in ["1e-6", "0.06"] {
        let o = cli(&["predict", reference, "--diameter-m", value, "--out", out]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{value}: {e}");
        let given: f64 = value.parse().unwrap();
        assert!(e.contains("the predicted scenario") && e.contains(&format!("--diameter-m {given}")), "{value}: {e}");
    }
    let o = cli(&["predict", reference, "--diameter-m", "0.005", "--out", out]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("replacing"));
    let o = cli(&["predict", reference, "--diameter-m", "0.006", "--out", out]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("replacing the earlier prediction"), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A changed fill ratio through weighted master curves: the intervals `predict` gives for the
/// rpm and the ratios are those of the curves' coefficient covariance, checked against the
/// spread of predictions made with coefficients drawn from that covariance (Monte Carlo).
#[test]
fn master_curve_uncertainty_reaches_the_prediction() {
    use millstone_lab::fit::PolyFit;
    use millstone_lab::master::{Fits, Master, MasterCurves};
    let r = reference();
    let fills = [0.04, 0.06, 0.08, 0.10, 0.12, 0.16, 0.20, 0.30, 0.40];
    let mut rng = common::Rng(5);
    let mut curve = |f: &dyn Fn(f64) -> f64, rel: f64| {
        let pts: Vec<(f64, f64, f64)> = fills.iter().map(|&x| (x, f(x) * (1.0 + rel * rng.normal()), rel * f(x))).collect();
        PolyFit::fit_weighted(&pts, 3, true).unwrap()
    };
    let fits = Fits {
        p_spec_normal: Some(curve(&|x| 2e-3 * (1.0 + 3.0 * x), 0.06)),
        p_spec_tangential: None,
        p_spec_tangential_with_sliding: Some(curve(&|x| 5e-3 * (1.0 + x), 0.04)),
        f_spec: Some(curve(&|x| 30.0 * (1.0 - 0.8 * x), 0.05)),
        ratio_t_n: None,
    };
    let set = |fits: Fits| MasterCurves { set: r.coefficient_label(), effective_restitution: 0.5, points: Vec::new(), fits, unsettled: Vec::new() };
    let master = |fits: Fits| Master { note: String::new(), include_unsettled: false, sets: vec![set(fits.clone())], universal: set(fits) };
    let change = Change { fill_ratio: Some(0.2), ..Default::default() };
    let (p, _) = predict(&r, &change, Some(&master(fits.clone()))).unwrap();
    let u = p.uncertainty.clone().expect("weighted curves give an interval");
    assert!(u.solved_half_width > 0.0 && u.energy_ratio_normal_half_width > 0.0);
    let text = millstone_lab::predict::report(&p);
    assert!(text.contains(&format!("± {:.2} rpm", u.solved_half_width)) && !text.contains("NaN"), "{text}");

    // Draw each fit's coefficients from N(c, C) (Cholesky) and predict with them.
    let draw = |f: &PolyFit, rng: &mut common::Rng| -> PolyFit {
        let p = f.coefficients.len();
        let c = &f.covariance;
        let mut l = vec![0.0; p * p];
        for i in 0..p {
            for j in 0..=i {
                let s: f64 = (0..j).map(|k| l[i * p + k] * l[j * p + k]).sum();
                l[i * p + j] = if i == j { (c[i * p + i] - s).sqrt() } else { (c[i * p + j] - s) / l[j * p + j] };
            }
        }
        let z: Vec<f64> = (0..p).map(|_| rng.normal()).collect();
        let mut g = f.clone();
        for i in 0..p {
            g.coefficients[i] += (0..=i).map(|k| l[i * p + k] * z[k]).sum::<f64>();
        }
        g
    };
    let n = 4000;
    let mut samples = Vec::new();
    for _ in 0..n {
        let f = Fits {
            p_spec_normal: Some(draw(fits.p_spec_normal.as_ref().unwrap(), &mut rng)),
            p_spec_tangential: None,
            p_spec_tangential_with_sliding: Some(draw(fits.p_spec_tangential_with_sliding.as_ref().unwrap(), &mut rng)),
            f_spec: Some(draw(fits.f_spec.as_ref().unwrap(), &mut rng)),
            ratio_t_n: None,
        };
        let (q, _) = predict(&r, &change, Some(&master(f))).unwrap();
        samples.push([q.predicted.rpm, q.energy_ratio_normal, q.energy_ratio_tangential, q.frequency_per_ball_ratio]);
    }
    for (k, (name, want)) in [
        ("rpm", u.solved_half_width),
        ("energy ratio normal", u.energy_ratio_normal_half_width),
        ("energy ratio tangential", u.energy_ratio_tangential_half_width),
        ("f per ball ratio", u.frequency_per_ball_ratio_half_width),
    ]
    .into_iter()
    .enumerate()
    {
        let m = samples.iter().map(|s| s[k]).sum::<f64>() / n as f64;
        let sd = (samples.iter().map(|s| (s[k] - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        let got = 1.96 * sd;
        assert!((got / want - 1.0).abs() < 0.08, "{name}: Monte Carlo {got:.4e}, propagated {want:.4e}");
    }
    // At an unchanged fill ratio no curve enters: no interval, and it says so.
    let (p, _) = predict(&r, &Change { diameter_m: Some(0.005), ..Default::default() }, Some(&master(fits))).unwrap();
    assert!(p.uncertainty.is_none());
    assert!(millstone_lab::predict::report(&p).contains("no fitted curve enters"));
}

/// master::write of synthetic curves: tables and plots with no `NaN` anywhere in the headings
/// or tables (the universal curves have no single ε), a plot per quantity and group.
#[test]
fn master_tables_and_plots_have_no_nan() {
    use millstone_lab::fit::PolyFit;
    use millstone_lab::master::{Fits, Master, MasterCurves, MasterPoint, Stat};
    let mut rng = common::Rng(8);
    let points: Vec<MasterPoint> = [0.04, 0.06, 0.08, 0.10, 0.12, 0.16, 0.20, 0.30, 0.40]
        .iter()
        .map(|&x| {
            let mut st = |y: f64| Stat { mean: y * (1.0 + 0.05 * rng.normal()), std: 0.1 * y, half_width: 0.08 * y };
            MasterPoint {
                fill_ratio: x,
                configurations: 2,
                p_spec_normal: st(2e-3 * (1.0 + 3.0 * x)),
                p_spec_tangential: st(2e-5 * (1.0 + x)),
                p_spec_tangential_with_sliding: st(5e-3 * (1.0 + x)),
                f_spec: st(30.0 * (1.0 - 0.8 * x)),
                ratio_t_n: st(0.01),
                unsettled: 0,
            }
        })
        .collect();
    let fit = |f: fn(&MasterPoint) -> Stat| PolyFit::fit_weighted(&points.iter().map(|p| (p.fill_ratio, f(p).mean, f(p).half_width / 1.96)).collect::<Vec<_>>(), 3, true);
    let fits = Fits {
        p_spec_normal: fit(|p| p.p_spec_normal),
        p_spec_tangential: fit(|p| p.p_spec_tangential),
        p_spec_tangential_with_sliding: fit(|p| p.p_spec_tangential_with_sliding),
        f_spec: fit(|p| p.f_spec),
        ratio_t_n: fit(|p| p.ratio_t_n),
    };
    let set = MasterCurves { set: "calibrated".into(), effective_restitution: 0.42, points: points.clone(), fits: fits.clone(), unsettled: Vec::new() };
    let universal = MasterCurves { set: "universal".into(), effective_restitution: f64::NAN, points, fits, unsettled: Vec::new() };
    let m = Master { note: "synthetic".into(), include_unsettled: false, sets: vec![set], universal };
    let out = common::tmp("master_plots");
    millstone_lab::master::write(&out, &m).unwrap();
    let md = std::fs::read_to_string(out.join("master.md")).unwrap();
    assert!(!md.to_lowercase().contains("nan"), "{md}");
    assert!(md.contains("## universal (every set"), "{md}");
    for q in ["p_spec_normal", "p_spec_tangential", "p_spec_tangential_sliding", "f_spec", "ratio_t_n"] {
        for g in ["sets", "universal"] {
            let svg = std::fs::read_to_string(out.join(format!("plots/{g}_{q}.svg"))).unwrap();
            assert!(!svg.contains("NaN") && svg.contains("[dimensionless]"), "{g}_{q}");
            assert!(out.join(format!("plots/{g}_{q}.png")).exists());
        }
    }
}

/// A case whose window never became stationary is left out of the master curves' means and
/// fits (listed in master.md, drawn as crosses) unless `include_unsettled`, and a prediction
/// through those curves says so.
#[test]
fn master_leaves_out_unsettled_cases_unless_told() {
    use millstone_lab::results::Results;
    let r = reference();
    let case = |name: &str, fill: f64, k: f64, stationary: bool| {
        let mut x = Results { scenario: name.into(), coefficient_set: r.coefficient_label(), fill_ratio: fill, ..Results::default() };
        x.master.p_spec_normal = 2e-3 * (1.0 + 3.0 * fill) * k;
        x.master.p_spec_tangential = 2e-5 * k;
        x.master.p_spec_tangential_with_sliding = 5e-3 * (1.0 + fill) * k;
        x.master.f_spec = 30.0 * (1.0 - 0.8 * fill) * k;
        x.steady_state.stationary = stationary;
        x.steady_state.note = if stationary { String::new() } else { "drive power drifts (p = 0.001)".into() };
        x
    };
    let mut cases = Vec::new();
    for (j, &fill) in [0.04, 0.08, 0.10, 0.16, 0.20, 0.30].iter().enumerate() {
        cases.push(case(&format!("a{j}"), fill, 1.0, true));
        // One configuration at 10 % never settles, its value ten times below its neighbours'.
        let bad = fill == 0.10;
        cases.push(case(&format!("b{j}"), fill, if bad { 0.1 } else { 1.02 }, !bad));
    }
    let c = millstone_lab::sweep::Collected { name: "t".into(), cases, missing: Vec::new(), unsettled: vec!["b2".into()] };
    let left_out = millstone_lab::master::build(&c, false);
    let kept = millstone_lab::master::build(&c, true);
    let at = |m: &millstone_lab::master::Master| m.sets[0].points.iter().find(|p| p.fill_ratio == 0.10).unwrap().clone();
    assert_eq!((at(&left_out).configurations, at(&left_out).unsettled), (1, 0));
    assert_eq!((at(&kept).configurations, at(&kept).unsettled), (2, 1));
    assert!((at(&left_out).p_spec_normal.mean / (2e-3 * 1.3) - 1.0).abs() < 1e-12, "the unsettled case is not in the mean");
    assert!(at(&kept).p_spec_normal.mean < 0.6 * at(&left_out).p_spec_normal.mean);
    let u = &left_out.sets[0].unsettled;
    assert_eq!(u.len(), 1);
    assert!(u[0].case == "b2" && !u[0].included && u[0].note.contains("drifts"));
    assert!(kept.sets[0].unsettled[0].included);
    // The fit of the settled cases goes through their values; with the unsettled one kept it
    // is pulled down at 10 %.
    let f = |m: &millstone_lab::master::Master| m.sets[0].fits.p_spec_normal.as_ref().unwrap().eval(0.10);
    assert!((f(&left_out) / (2e-3 * 1.3) - 1.0).abs() < 0.05, "{}", f(&left_out));
    assert!(f(&kept) < 0.9 * f(&left_out));
    // master.md and the plots say so.
    let out = common::tmp("master_unsettled");
    millstone_lab::master::write(&out, &left_out).unwrap();
    let md = std::fs::read_to_string(out.join("master.md")).unwrap();
    assert!(md.contains("left out of the means and fits") && md.contains("b2 (f_r 0.10)") && md.contains("--include-unsettled"), "{md}");
    let svg = std::fs::read_to_string(out.join("plots/sets_p_spec_normal.svg")).unwrap();
    assert!(svg.contains("not stationary, left out"), "the plot's legend names the crosses");
    millstone_lab::master::write(&out, &kept).unwrap();
    let md = std::fs::read_to_string(out.join("master.md")).unwrap();
    assert!(md.contains("kept in the means and fits") && md.contains("2 (1 not stationary)"), "{md}");
    // A prediction through these curves names what they left out.
    let (p, _) = predict(&r, &Change { fill_ratio: Some(0.2), ..Default::default() }, Some(&left_out)).unwrap();
    assert!(p.notes.iter().any(|n| n.contains("leave out 1 case") && n.contains("b2")), "{:?}", p.notes);
}
