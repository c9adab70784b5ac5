//! The short version of `millstone reproduce`, asserting the trends that must hold whatever
//! the jar: energy per collision grows with rpm (all channels, and the tangential one; the normal
//! damping alone need not in 0.3 s at low fill with the calibrated set, where the balls ride the
//! walls — the reduced study shows it growing), the jar delivers the energy the ledger
//! dissipates, collision frequency grows with the number of balls.

use crate::common;
use millstone_lab::reproduce::{reproduce, SMOKE};
use millstone_lab::sweep::Collected;

#[test]
fn short_study_trends() {
    common::big(|| {
        let out = common::tmp("reproduce_smoke");
        let report = reproduce(&out, SMOKE, 2, true).unwrap();
        assert!(report.contains("beside the paper") && report.contains("1697.06 rpm"));
        let c: Collected = serde_json::from_str(&std::fs::read_to_string(out.join("sweep/collected.json")).unwrap()).unwrap();
        assert_eq!(c.cases.len(), 8);
        let get = |set: &str, rpm: f64, fr: f64| {
            c.cases.iter().find(|r| r.coefficient_set == set && r.rpm == rpm && (r.fill_ratio - fr).abs() < 1e-9).unwrap()
        };
        for set in ["standard", "calibrated"] {
            for fr in [0.08, 0.12] {
                let (a, b) = (get(set, 600.0, fr), get(set, 1200.0, fr));
                // All the energy dissipated per collision, and its tangential part.
                let per = |r: &millstone_lab::results::Results| r.ledger.dissipated_j / r.collisions.all.count as f64;
                assert!(per(b) > per(a), "{set} {fr}: energy per collision must grow with rpm");
                assert!(b.mean_tangential_with_sliding_j > a.mean_tangential_with_sliding_j, "{set} {fr}: Ē_t must grow with rpm");
                assert!(b.drive.mean_power_w > a.drive.mean_power_w);
            }
            for rpm in [600.0, 1200.0] {
                let (few, many) = (get(set, rpm, 0.08), get(set, rpm, 0.12));
                assert!(many.balls > few.balls);
                assert!(many.collisions.frequency_hz > few.collisions.frequency_hz, "{set} {rpm}: f_coll must grow with the ball count");
            }
        }
        for r in &c.cases {
            let l = &r.ledger;
            // The jar's work is what the balls dissipated plus what they still store.
            let stored = l.delta_kinetic_j + l.delta_potential_j + l.delta_elastic_j;
            assert!(l.jar_work_j > 0.0 && l.dissipated_j > 0.0);
            assert!((l.jar_work_j - (stored + l.dissipated_j - l.spring_term_j)).abs() < 0.01 * l.jar_work_j, "{}: {l:?}", r.scenario);
        }
        assert!(out.join("master/master.json").exists() && out.join("REPORT.md").exists());
        // The master curves evaluate between the swept fill ratios, and drive a prediction with
        // a changed fill ratio.
        let m = millstone_lab::master::load(&out.join("master")).unwrap();
        let cal = m.sets.iter().find(|c| c.set == "calibrated").unwrap();
        let f = cal.fits.f_spec.as_ref().unwrap();
        let (lo, hi) = (cal.points[0].f_spec.mean, cal.points[1].f_spec.mean);
        let mid = f.eval(0.10);
        assert!(f.covers(0.10) && mid > lo.min(hi) * 0.999 && mid < lo.max(hi) * 1.001, "{mid} not between {lo} and {hi}");
        let mut r = millstone_lab::Scenario::load(&out.join("reference.toml")).unwrap();
        r.balls.fill_ratio = Some(0.08);
        let change = millstone_lab::predict::Change { fill_ratio: Some(0.12), ..Default::default() };
        let (p, _) = millstone_lab::predict::predict(&r, &change, Some(&m)).unwrap();
        assert!(p.predicted.rpm.is_finite() && p.predicted.rpm > 0.0);
        assert!((p.energy_ratio_normal * p.energy_ratio_tangential - 1.0).abs() < 1e-9, "the geometric mean of the two is held");
    });
}

/// `reproduce --attribute`, short: one row per variant, every effect the paired mean difference
/// of the seeds' own results against the row's reference (the paper's conventions, or the mesh
/// wall for the counting rule) with a t interval, and the choices reach the runs (LIGGGHTS'
/// preset and the mesh change the numbers, the paper's baseline is the plain reference scenario,
/// the mesh rows run the shipped mesh written into the study's folder).
#[test]
fn attribution_rows_are_paired_differences_over_seeds() {
    common::big(|| {
        let out = common::tmp("attribute_smoke");
        let report = millstone_lab::attribute::attribute(&out, 2, 0.05, 0.15, 2, true).unwrap();
        assert!(report.contains("Ē_n") && !report.contains("pending"), "{report}");
        let a: millstone_lab::attribute::Attribution =
            serde_json::from_str(&std::fs::read_to_string(out.join("attribution.json")).unwrap()).unwrap();
        assert_eq!(a.seeds, vec![1, 2]);
        let keys: Vec<&str> = a.rows.iter().map(|r| r.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "friction_load_total",
                "coulomb_cap_spring",
                "rolling_lever_reduced",
                "rolling_twist_none",
                "liggghts",
                "mesh_wall",
                "paper_jar",
                "paper_jar_13",
                "paper_jar_14",
                "paper_jar_16",
                "paper_jar_24",
                "paper_jar_patches",
                "paper_jar_reset",
                "paper_jar_friction_total",
                "paper_jar_cap_spring",
                "paper_jar_edem",
                "paper_jar_all",
                "mesh_counting"
            ]
        );
        // Against what each row is measured: the paper's jar's own variants against the paper's jar.
        let against = |k: &str| match k {
            "mesh_counting" => "mesh_wall",
            "paper_jar" | "paper_jar_edem" | "paper_jar_all" => "paper",
            k if k.starts_with("paper_jar_") => "paper_jar",
            _ => "paper",
        };
        let read = |v: &str, s: u64| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(out.join(format!("{v}/seed-{s}/results.json"))).unwrap()).unwrap()
        };
        let en = |r: &serde_json::Value| r["collisions"]["all"]["mean_normal_j"].as_f64().unwrap();
        for row in &a.rows {
            assert!(row.pending.is_empty(), "{}: {}", row.key, row.pending);
            assert_eq!(row.against, against(&row.key), "{}", row.key);
            let e = &row.effects[0];
            assert_eq!(e.path, "collisions.all.mean_normal_j");
            let d: Vec<f64> = (1..=2).map(|s| en(&read(&row.key, s)) - en(&read(&row.against, s))).collect();
            let mean = 0.5 * (d[0] + d[1]);
            assert!((e.difference.value - mean).abs() <= 1e-12 * mean.abs().max(1e-12), "{}: {} vs {mean}", row.key, e.difference.value);
            let h = 12.706 * (d[0] - d[1]).abs() / 2.0; // t_1 s/√2 with s = |d0 − d1|/√2
            assert!((e.difference.half_width - h).abs() <= 1e-3 * h.max(1e-30), "{}: {} vs {h}", row.key, e.difference.half_width);
        }
        let row = |k: &str| a.rows.iter().find(|r| r.key == k).unwrap();
        assert!(row("liggghts").effects[0].difference.value != 0.0, "LIGGGHTS' preset must change Ē_n");
        assert!(row("mesh_wall").effects[0].difference.value != 0.0, "the mesh wall must change Ē_n");
        let sc = std::fs::read_to_string(out.join("liggghts/seed-1/scenario.toml")).unwrap();
        assert!(sc.contains("conventions = \"liggghts\""), "{sc}");
        let mesh_file = out.canonicalize().unwrap().join("jar_stadium_64.stl");
        assert_eq!(std::fs::read_to_string(&mesh_file).unwrap(), std::fs::read_to_string("../launch_configs/jar_stadium_64.stl").unwrap());
        for (v, history) in [("mesh_wall", "carry"), ("mesh_counting", "reset")] {
            let sc = std::fs::read_to_string(out.join(format!("{v}/seed-1/scenario.toml"))).unwrap();
            assert!(sc.contains(&format!("{}", mesh_file.display())) && sc.contains(&format!("mesh_history = \"{history}\"")), "{sc}");
        }
        assert!(!std::fs::read_to_string(out.join("paper/seed-1/scenario.toml")).unwrap().contains("[model]"));
        // The paper's jar and its facet counts reach the runs; the gap shares are reported.
        for (v, facets) in [("paper_jar", None), ("paper_jar_13", Some(13)), ("paper_jar_24", Some(24))] {
            let sc = std::fs::read_to_string(out.join(format!("{v}/seed-1/scenario.toml"))).unwrap();
            assert!(sc.contains("shape = \"paper\""), "{sc}");
            assert_eq!(sc.contains("facets_per_semicircle"), facets.is_some(), "{sc}");
            if let Some(n) = facets {
                assert!(sc.contains(&format!("facets_per_semicircle = {n}")), "{sc}");
            }
        }
        assert!(row("paper_jar").effects[5].difference.value != 0.0, "the paper's jar must change f_coll/n_ball");
        assert!(report.contains("How much of each gap") && report.contains("| paper_jar_all |"), "{report}");
    });
}
