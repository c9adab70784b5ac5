//! `millstone diagnose EXPERIMENT MEASURED --json --plots --model-out` end to end: the report
//! has the contract's fields, the plots are written, and the extended model is a scenario
//! fragment (`[coefficients]` and `[model]`) that `millstone run` accepts and runs.

use crate::diagnose_support;
use diagnose_support::*;
use millstone_kernel::law::DynLaw;
use millstone_kernel::{Coefficients, World};
use millstone_lab::diagnose::model::ScenarioFragment;
use millstone_lab::diagnose::{synth, Cause, ModelSpec};
use millstone_lab::Scenario;

#[test]
fn command_writes_report_plots_and_the_extended_model() {
    let base = Coefficients::CALIBRATED;
    let exp = synth::drop_experiment("cli drops", base, &[0.1, 0.2, 0.3], 0.4);
    let truth = ModelSpec::with(base, Cause::RestitutionVelocity, 2.5e-5);
    let meas = synth::record(&exp, &truth, &camera(11, 1e-3), None).unwrap();
    let dir = tmp("cli");
    let (e, m) = synth::write_files(&dir, &exp, &meas).unwrap();
    let (json, plots, model) = (dir.join("out/report.json"), dir.join("plots"), dir.join("extended.toml"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_millstone"))
        .args(["diagnose", e.to_str().unwrap(), m.to_str().unwrap()])
        .args(["--json", json.to_str().unwrap(), "--plots", plots.to_str().unwrap(), "--model-out", model.to_str().unwrap()])
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    println!("{stdout}\n{stderr}");
    assert!(out.status.success());
    assert!(stdout.contains("cause restitution_velocity"));

    // The contract's fields.
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for k in ["rmse_m", "heldout_rmse_m"] {
        assert!(r["baseline"][k].as_f64().unwrap() > 0.0);
        assert!(r["extended"][k].as_f64().unwrap() > 0.0);
    }
    assert_eq!(r["verdict"], "discrepancy");
    assert_eq!(r["cause"], "restitution_velocity");
    assert!(r["evidence"].as_str().unwrap().len() > 20);
    assert!(r["extended"]["parameters"]["dissipative_constant_s"].as_f64().unwrap() > 0.0);
    // The former figure, under its own name; the gain on the excess over the noise with its interval.
    let rmse_gain = r["rmse_gain"].as_f64().unwrap();
    let expected = 1.0 - r["extended"]["heldout_rmse_m"].as_f64().unwrap() / r["baseline"]["heldout_rmse_m"].as_f64().unwrap();
    assert!((rmse_gain - expected).abs() < 1e-12);
    let gain = r["gain"].as_f64().unwrap();
    let interval: Vec<f64> = r["gain_interval"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!(interval[0] <= gain && gain <= interval[1] && r["gain_sigma"].as_f64().unwrap() > 0.0, "gain {gain} {interval:?}");
    assert!(gain > rmse_gain, "the excess gain {gain} against the RMSE ratio {rmse_gain}");
    assert!(r["gain_all_runs"].as_f64().unwrap() > 0.5);
    assert_eq!(r["extended"]["runs"].as_array().unwrap().len(), 3);
    let cands = r["candidates"].as_array().unwrap();
    assert_eq!(cands.len(), 6);
    for c in cands {
        assert!(c["cause"].is_string() && c["parameters"].is_object() && c["score"].is_number());
        assert!(c.get("heldout_rmse_m").is_some());
    }

    // Plots: per run height and residual, and the summary, as PNG and SVG.
    for name in ["run1_height", "run2_residual", "summary"] {
        for ext in ["png", "svg"] {
            let p = plots.join(format!("{name}.{ext}"));
            assert!(std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false), "{} missing", p.display());
        }
    }

    // The extended model.
    let text = std::fs::read_to_string(&model).unwrap();
    println!("{text}");
    let frag: ScenarioFragment = toml::from_str(&text).unwrap();
    let section = frag.model.clone().expect("a [model] table for an extension");
    section.validate().unwrap();
    // The whole fragment in a scenario: `millstone run` reads [coefficients] and [model].
    let scenario_text = format!(
        "name = \"extended\"\n[balls]\ndiameter_m = 0.010\ncount = 8\n[run]\nrpm = 600.0\nsettle_s = 0.0\ndrive_s = 0.02\n[output]\nplots = false\n{text}"
    );
    let sc = Scenario::parse(&scenario_text, std::path::Path::new("extended.toml")).unwrap();
    let c = sc.coefficient_values(std::path::Path::new("extended.toml")).unwrap();
    assert_eq!(c.restitution, frag.coefficients.restitution);
    // The viscoelastic law replaces the restitution dashpot; the tangential damping keeps the
    // lab's restitution.
    assert_eq!(c.restitution, exp.model.restitution);
    assert_eq!(sc.model.as_ref(), Some(&section));
    // [model] builds the mill's laws; the mill runs with them.
    let cfg = sc.world_config();
    let laws = section.laws(&cfg, c).unwrap();
    assert!(matches!(laws.ball_wall.normal, millstone_kernel::law::dynamic::NormalModel::Viscoelastic(_)));
    let mut w = Box::new(World::<16, 256, DynLaw>::new(cfg, laws).unwrap());
    w.fill(8, 0.010, 3).unwrap();
    w.set_rpm(600.0).unwrap();
    w.run(20_000).unwrap();
    assert!(w.collisions_with_open().ball_wall.count > 0);
    // And the command itself.
    let scen = dir.join("extended_scenario.toml");
    std::fs::write(&scen, &scenario_text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_millstone"))
        .args(["run", scen.to_str().unwrap(), "--quiet", "--out", dir.join("run").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dir.join("run/results.json").exists());
}
