//! Bad scenarios: a wrong key, unit or value → an error naming the file, the key and what was
//! expected.

use millstone_lab::Scenario;
use std::path::Path;

const GOOD: &str = r#"name = "t"
[balls]
diameter_m = 0.010
fill_ratio = 0.10
[coefficients]
set = "calibrated"
[run]
rpm = 600.0
settle_s = 0.1
drive_s = 0.1
"#;

fn err(text: &str) -> String {
    Scenario::parse(text, Path::new("bad.toml")).err().expect("must be refused").to_string()
}

#[test]
fn good_scenario_parses() {
    let s = Scenario::parse(GOOD, Path::new("good.toml")).unwrap();
    assert_eq!(s.ball_count(), 24);
    assert_eq!(s.run.dt_s, 9.5e-7);
}

#[test]
fn launch_configs_parse() {
    for f in ["reference.toml"] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_configs").join(f);
        Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn wrong_keys_units_and_values() {
    // Unknown key (a unit the schema does not have).
    let e = err(&GOOD.replace("diameter_m", "diameter_mm"));
    assert!(e.contains("bad.toml") && e.contains("diameter_mm"), "{e}");
    let e = err(&GOOD.replace("[run]", "[run]\ntemperature_k = 300"));
    assert!(e.contains("bad.toml") && e.contains("temperature_k"), "{e}");
    // Values.
    for (from, to, key) in [
        ("fill_ratio = 0.10", "fill_ratio = 0.9", "balls.fill_ratio"),
        ("fill_ratio = 0.10", "fill_ratio = -0.1", "balls.fill_ratio"),
        ("rpm = 600.0", "rpm = 2500.0", "run.rpm"),
        ("drive_s = 0.1", "drive_s = 0.0", "run.drive_s"),
        ("set = \"calibrated\"", "set = \"wet\"", "coefficients.set"),
        ("set = \"calibrated\"", "restitution = 0.5", "coefficients.sliding_friction"),
        ("set = \"calibrated\"", "set = \"calibrated\"\nrestitution = 1.5", "coefficients.restitution"),
        ("diameter_m = 0.010", "diameter_m = 0.0", "balls.diameter_m"),
        ("[run]", "[run]\ndt_s = 1e-5", "run.dt_s"),
    ] {
        let e = err(&GOOD.replace(from, to));
        assert!(e.contains("bad.toml") && e.contains(key), "expected {key} in: {e}");
    }
    // A step too large names both times.
    let e = err(&GOOD.replace("[run]", "[run]\ndt_s = 5e-6"));
    assert!(e.contains("Rayleigh") && e.contains("Hertz"), "{e}");
    // Both fill ratio and count.
    let e = err(&GOOD.replace("fill_ratio = 0.10", "fill_ratio = 0.10\ncount = 3"));
    assert!(e.contains("balls.count"), "{e}");
    // Not TOML at all: line and column, on one line.
    let e = err("name = \n");
    assert!(e.contains("bad.toml:1:8: ") && !e.contains('\n'), "{e}");
}

/// What a new user hit: balls too large for the fill ratio gave a run with zero balls; a fill
/// ratio inside the old documented range (0.74) could not be placed; `grid_every_steps = 0`
/// gave empty maps. All three are errors naming the key, and the placeable fill is stated.
#[test]
fn unplaceable_charges_and_empty_maps_are_refused() {
    let e = err(&GOOD.replace("diameter_m = 0.010", "diameter_m = 0.060").replace("fill_ratio = 0.10", "fill_ratio = 0.05"));
    assert!(e.contains("bad.toml") && e.contains("balls.fill_ratio") && e.contains("0 balls"), "{e}");
    let e = err(&GOOD.replace("fill_ratio = 0.10", "fill_ratio = 0.74"));
    assert!(e.contains("bad.toml") && e.contains("balls.fill_ratio") && e.contains("at most"), "{e}");
    // The bound it states is placeable, and just above it is not.
    let most: f64 = e.split("fill_ratio ≤ ").nth(1).unwrap().split(')').next().unwrap().parse().unwrap();
    assert!(most > 0.3 && most < 0.74, "{most}");
    assert!(Scenario::parse(&GOOD.replace("fill_ratio = 0.10", &format!("fill_ratio = {}", most - 0.002)), Path::new("ok.toml")).is_ok());
    let e = err(&GOOD.replace("fill_ratio = 0.10", "count = 2000"));
    assert!(e.contains("balls.count") && e.contains("at most 1024"), "{e}");
    let e = err(&format!("{GOOD}[output]\ngrid_every_steps = 0\n"));
    assert!(e.contains("bad.toml") && e.contains("output.grid_every_steps"), "{e}");
}

/// `[model]` conventions: the preset, explicit keys over it, and bad words named with file,
/// key and value; `[coefficients.ball_wall]` overrides per key.
#[test]
fn conventions_and_wall_coefficients() {
    use millstone_kernel::law::{Conventions, CoulombCap, FrictionLoad, RollingLever, RollingTwist};
    let parse = |t: &str| Scenario::parse(t, Path::new("c.toml")).unwrap_or_else(|e| panic!("{e}"));
    let file = Path::new("c.toml");
    assert_eq!(parse(GOOD).conventions(file).unwrap(), Conventions::PAPER);
    let l = parse(&format!("{GOOD}[model]\nconventions = \"liggghts\"\n"));
    assert_eq!(l.conventions(file).unwrap(), Conventions::LIGGGHTS);
    let mixed = parse(&format!("{GOOD}[model]\nconventions = \"liggghts\"\nrolling_lever = \"radius\"\n"));
    assert_eq!(mixed.conventions(file).unwrap(), Conventions { rolling_lever: RollingLever::Radius, ..Conventions::LIGGGHTS });
    let one = parse(&format!("{GOOD}[model]\nfriction_load = \"total\"\ncoulomb_cap = \"spring\"\n"));
    assert_eq!(
        one.conventions(file).unwrap(),
        Conventions { friction_load: FrictionLoad::Total, coulomb_cap: CoulombCap::Spring, rolling_lever: RollingLever::Radius, ..Conventions::PAPER }
    );
    let twist = parse(&format!("{GOOD}[model]\nrolling_twist = \"none\"\n"));
    assert_eq!(twist.conventions(file).unwrap(), Conventions { rolling_twist: RollingTwist::None, ..Conventions::PAPER });
    let resist = parse(&format!("{GOOD}[model]\nconventions = \"liggghts\"\nrolling_twist = \"resist\"\n"));
    assert_eq!(resist.conventions(file).unwrap(), Conventions { rolling_twist: RollingTwist::Resist, ..Conventions::LIGGGHTS });
    for (key, word) in [("conventions", "edem"), ("friction_load", "normal"), ("coulomb_cap", "none"), ("rolling_lever", "r_star"), ("rolling_twist", "torsion")] {
        let e = err(&format!("{GOOD}[model]\n{key} = \"{word}\"\n"));
        assert!(e.contains("bad.toml") && e.contains(&format!("model.{key}")) && e.contains(word), "{e}");
    }
    // Wall coefficients: each key over the ball–ball value.
    let w = parse(&GOOD.replace("set = \"calibrated\"", "set = \"calibrated\"\n[coefficients.ball_wall]\nsliding_friction = 0.2"));
    let (bb, bw) = (w.coefficient_values(file).unwrap(), w.wall_coefficient_values(file).unwrap());
    assert_eq!(bw.sliding_friction, 0.2);
    assert_eq!((bw.restitution, bw.rolling_friction), (bb.restitution, bb.rolling_friction));
    assert_eq!(w.coefficient_label(), "explicit");
    assert_eq!(parse(GOOD).wall_coefficient_values(file).unwrap(), parse(GOOD).coefficient_values(file).unwrap());
    for (k, v) in [("restitution", "1.5"), ("sliding_friction", "-0.1"), ("rolling_friction", "nan")] {
        let e = err(&GOOD.replace("set = \"calibrated\"", &format!("set = \"calibrated\"\n[coefficients.ball_wall]\n{k} = {v}")));
        assert!(e.contains("bad.toml") && e.contains(&format!("coefficients.ball_wall.{k}")), "{e}");
    }
    let e = err(&GOOD.replace("set = \"calibrated\"", "set = \"calibrated\"\n[coefficients.ball_wall]\nfriction = 0.2"));
    assert!(e.contains("bad.toml") && e.contains("friction"), "{e}");
    // The laws built: wall contacts get the wall's μ, the preset reaches the kernel's laws.
    let cfg = l.world_config();
    let laws = millstone_lab::sim::scenario_laws(&w, &cfg, file).unwrap();
    let mu = |l: &millstone_kernel::law::DynLaw| match l.tangential {
        millstone_kernel::law::dynamic::TangentialModel::Mindlin(m) => (m.mu_s, m.friction_load),
        _ => unreachable!(),
    };
    assert_eq!(mu(&laws.ball_wall).0, 0.2);
    assert_eq!(mu(&laws.ball_ball).0, bb.sliding_friction);
    let laws = millstone_lab::sim::scenario_laws(&l, &cfg, file).unwrap();
    assert_eq!(mu(&laws.ball_ball).1, FrictionLoad::Total);
    assert_eq!(mu(&laws.ball_wall).1, FrictionLoad::Total);
}

/// Existing scenarios keep their fingerprint (no new key is written when absent).
#[test]
fn absent_conventions_keep_the_fingerprint() {
    let s = Scenario::parse(GOOD, Path::new("good.toml")).unwrap();
    assert!(!s.to_toml().contains("conventions") && !s.to_toml().contains("ball_wall"));
}

/// `[model.bridge]`: liquid bridges in the mill. A scenario with one parses into the world's
/// bridge, the mill runs with it (bridges form between balls and with the walls), a bad value is
/// refused naming its key, and a mesh wall with bridges is refused naming both keys.
#[test]
fn liquid_bridges_in_the_mill() {
    use millstone_kernel::law::DynLaw;
    use millstone_kernel::World;
    let bridge = "[model.bridge]\nviscosity_pa_s = 0.05\nfilm_thickness_m = 1e-4\nrupture_distance_m = 5e-4\nmin_gap_m = 5e-5\n";
    let text = format!("{GOOD}{bridge}");
    let s = Scenario::parse(&text, Path::new("wet.toml")).unwrap();
    let cfg = s.world_config();
    assert!(cfg.bridge.is_on() && cfg.bridge.rupture_distance_m == 5e-4, "{:?}", cfg.bridge);
    let c = s.coefficient_values(Path::new("wet.toml")).unwrap();
    let laws = s.model.as_ref().unwrap().laws(&cfg, c).unwrap();
    let mut w = Box::new(World::<64, 1024, DynLaw>::new(cfg, laws).unwrap());
    w.fill(24, 0.010, 3).unwrap();
    w.set_rpm(600.0).unwrap();
    let mut most = (0, 0);
    for _ in 0..40 {
        w.run(1000).unwrap();
        let (p, b) = w.bridge_count();
        most = (most.0.max(p), most.1.max(b));
    }
    println!("bridges at most: {} ball pairs, {} ball–wall", most.0, most.1);
    assert!(most.0 > 0 && most.1 > 0, "{most:?}");
    assert!(w.ledger().total.ball_wall.cohesion > 0.0);
    let e = err(&format!("{GOOD}{}", bridge.replace("min_gap_m = 5e-5", "min_gap_m = 0.0")));
    assert!(e.contains("bad.toml") && e.contains("model.bridge.min_gap_m"), "{e}");
    let e = err(&format!("{GOOD}{}", bridge.replace("rupture_distance_m = 5e-4", "rupture_distance_m = 5e-5")));
    assert!(e.contains("model.bridge.rupture_distance_m"), "{e}");
    // The mesh file must exist (the path is resolved when the scenario is parsed).
    let dir = std::env::temp_dir().join(format!("millstone-scenario-bridge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("jar.stl"), b"solid jar\nendsolid jar\n").unwrap();
    let meshed = format!("{}{bridge}", GOOD.replace("[balls]", "[jar]\nstraight_length_m = 0.03108\nend_radius_m = 0.02\ndepth_m = 0.05\namplitude_m = 0.017\nramp_rad_s2 = 500.0\nmesh_file = \"jar.stl\"\n[balls]"));
    let e = Scenario::parse(&meshed, &dir.join("wet.toml")).err().expect("a mesh wall with bridges must be refused").to_string();
    assert!(e.contains("wet.toml") && e.contains("model.bridge") && e.contains("mesh_file"), "{e}");
}
