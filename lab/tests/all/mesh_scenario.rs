//! `[jar] mesh_file`: the mesh keys checked with errors naming the file, the key and the value;
//! the mesh's own errors (an open mesh, a jar in the wrong units, balls too large) surfaced the
//! same way; a run on the shipped mesh.

use crate::common;
use common::{big, tmp};
use millstone_lab::sim::{build_world, Run};
use millstone_lab::Scenario;
use std::path::{Path, PathBuf};

const SHIPPED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../launch_configs/jar_stadium_64.stl");

fn scenario(dir: &Path, jar_extra: &str, diameter: f64) -> PathBuf {
    let text = format!(
        r#"name = "m"
[jar]
straight_length_m = 0.03108
end_radius_m = 0.020
depth_m = 0.050
amplitude_m = 0.017
ramp_rad_s2 = 500.0
{jar_extra}
[balls]
diameter_m = {diameter}
count = 24
[coefficients]
set = "calibrated"
[run]
rpm = 600.0
settle_s = 0.01
drive_s = 0.02
seed = 3
[output]
series_every_s = 0.002
plots = false
"#
    );
    let p = dir.join("m.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn load_err(p: &Path) -> String {
    Scenario::load(p).err().expect("must be refused").to_string()
}

fn build_err(p: &Path) -> String {
    let p = p.to_path_buf();
    big(move || {
        let s = Scenario::load(&p).unwrap();
        build_world(&s, &p).err().expect("must be refused").to_string()
    })
}

#[test]
fn bad_mesh_keys_name_file_key_and_value() {
    let d = tmp("mesh_keys");
    std::fs::copy(SHIPPED, d.join("jar.stl")).unwrap();
    for (extra, key, value) in [
        ("mesh_file = \"nowhere.stl\"", "jar.mesh_file", "nowhere.stl"),
        ("mesh_file = \"jar.stl\"\nmesh_scale = -1.0", "jar.mesh_scale", "-1"),
        ("mesh_file = \"jar.stl\"\nmesh_scale = 0.0", "jar.mesh_scale", "0"),
        ("mesh_file = \"jar.stl\"\nmesh_history = \"sometimes\"", "jar.mesh_history", "sometimes"),
        ("mesh_file = \"jar.stl\"\nmesh_smooth_angle_deg = 200.0", "jar.mesh_smooth_angle_deg", "200"),
        ("mesh_scale = 0.001", "jar.mesh_scale", "given"),
        ("mesh_history = \"reset\"", "jar.mesh_history", "given"),
        ("mesh_file = \"jar.stl\"\nmesh_edges = \"all\"", "jar.mesh_edges", "all"),
        ("mesh_edges = \"liggghts\"", "jar.mesh_edges", "given"),
    ] {
        let e = load_err(&scenario(&d, extra, 0.01));
        assert!(e.contains("m.toml") && e.contains(key) && e.contains(value), "expected {key} = {value} in: {e}");
    }
    // Relative to the scenario's folder, kept absolute.
    let s = Scenario::load(&scenario(&d, "mesh_file = \"jar.stl\"\nmesh_history = \"reset\"", 0.01)).unwrap();
    assert_eq!(s.jar.mesh_file.as_deref(), Some(d.join("jar.stl").canonicalize().unwrap().as_path()));
}

#[test]
fn mesh_construction_errors_name_the_key_and_the_triangle() {
    let d = tmp("mesh_build");
    let text = std::fs::read_to_string(SHIPPED).unwrap();
    // An open mesh: the last facet removed.
    let cut = text[..text.rfind("  facet").unwrap()].to_string() + "endsolid\n";
    std::fs::write(d.join("open.stl"), cut).unwrap();
    let e = build_err(&scenario(&d, "mesh_file = \"open.stl\"", 0.01));
    assert!(e.contains("m.toml") && e.contains("jar.mesh_file") && e.contains("open.stl") && e.contains("open"), "{e}");
    assert!(e.contains("triangle") && e.contains("line"), "{e}");
    // Metres read as millimetres: the mesh is 1000 times too small for the stadium.
    std::fs::copy(SHIPPED, d.join("jar.stl")).unwrap();
    let e = build_err(&scenario(&d, "mesh_file = \"jar.stl\"\nmesh_scale = 0.001", 0.01));
    assert!(e.contains("jar.mesh_file") && e.contains("bounds") && e.contains("mesh_scale = 0.001"), "{e}");
}

#[test]
fn the_shipped_mesh_scenario_builds_on_the_mesh() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_configs/reference_mesh.toml");
    let (balls, mesh) = big(move || {
        let s = Scenario::load(&p).unwrap();
        assert!(s.jar.mesh_file.as_ref().unwrap().ends_with("jar_stadium_64.stl"));
        let w = build_world(&s, &p).unwrap();
        (w.balls().len, w.mesh().is_some())
    });
    assert_eq!((balls, mesh), (24, true));
}

#[test]
fn a_run_on_the_shipped_mesh_closes_its_ledger() {
    let d = tmp("mesh_run");
    let p = scenario(&d, &format!("mesh_file = \"{SHIPPED}\"\nmesh_history = \"reset\""), 0.01);
    let (wall, residual, work) = big(move || {
        let s = Scenario::load(&p).unwrap();
        let mut run = Run::new(s, &p).unwrap();
        assert!(run.world.mesh().is_some());
        let n = run.total_steps();
        run.advance(n).unwrap();
        let c = run.world.collisions().ball_wall.count;
        let l = run.world.ledger();
        (c, l.residual(), l.total.jar_work)
    });
    assert!(wall > 10, "ball-wall collisions {wall}");
    assert!(work > 0.0 && residual.abs() < 2e-3 * work, "residual {residual:e} of W_jar {work:e} J");
}

/// `--collisions` on a mesh: a wall collision is named by the slot it held (`mesh:S`), not by the
/// analytic jar's walls.
#[test]
fn collisions_csv_names_mesh_walls_by_slot() {
    let d = tmp("mesh_collisions");
    let p = scenario(&d, &format!("mesh_file = \"{SHIPPED}\"\nmesh_history = \"reset\""), 0.01);
    let csv = d.join("collisions.csv");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_millstone"))
        .arg("run")
        .arg(&p)
        .arg("--out")
        .arg(d.join("out"))
        .arg("--collisions")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let walls: Vec<&str> = text.lines().skip(1).filter(|l| l.starts_with("ball_wall,")).map(|l| l.split(',').nth(2).unwrap()).collect();
    assert!(walls.len() > 10, "{} wall collisions", walls.len());
    let slot = |o: &str| o.strip_prefix("mesh:").and_then(|s| s.parse::<usize>().ok());
    assert!(walls.iter().all(|o| slot(o).is_some_and(|s| s < millstone_kernel::contacts::WALL_SLOTS)), "{walls:?}");
}

/// `[jar] shape = "paper"`: the keys checked (errors name the file, the key and the value), Table
/// 1's criteria give 12 facets (15°; 13 for 0.261 rad read literally), the charge starts inside
/// the facets, the ledger closes, and the paper's jar is the shipped jar_paper_12.stl: a run on
/// that file with the paper's contact rule gives the same bits.
#[test]
fn the_paper_jar() {
    use millstone_lab::mesh::{facets_for_criteria, PAPER_FACETS, PAPER_MAX_ANGLE_RAD};
    let pi = std::f64::consts::PI;
    assert_eq!(facets_for_criteria(0.020, pi / 12.0, 1.0), PAPER_FACETS);
    assert_eq!(facets_for_criteria(0.020, PAPER_MAX_ANGLE_RAD, 1.0), 13);
    // The deviation criterion binds only below the 12-facet sagitta R (1 − cos(π/24)) = 0.171 mm.
    assert_eq!(facets_for_criteria(0.020, pi / 12.0, 0.172e-3), 12);
    assert_eq!(facets_for_criteria(0.020, pi / 12.0, 0.170e-3), 13);
    assert_eq!(facets_for_criteria(0.020, pi / 12.0, 0.1e-3), 16);

    let d = tmp("paper_jar");
    std::fs::copy(SHIPPED, d.join("jar.stl")).unwrap();
    for (extra, key, value) in [
        ("shape = \"cad\"", "jar.shape", "cad"),
        ("shape = \"paper\"\nmesh_file = \"jar.stl\"", "jar.shape", "paper"),
        ("facets_per_semicircle = 12", "jar.facets_per_semicircle", "12"),
        ("shape = \"paper\"\nfacets_per_semicircle = 2", "jar.facets_per_semicircle", "2"),
        ("shape = \"paper\"\nmesh_scale = 0.001", "jar.mesh_scale", "given"),
        ("shape = \"analytic\"\nmesh_history = \"reset\"", "jar.mesh_history", "given"),
    ] {
        let e = load_err(&scenario(&d, extra, 0.01));
        assert!(e.contains("m.toml") && e.contains(key) && e.contains(value), "expected {key} = {value} in: {e}");
    }

    let paper = scenario(&d, "shape = \"paper\"", 0.01);
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_configs/jar_paper_12.stl");
    let (hash_shape, hash_file, inside, wall, residual, work) = big(move || {
        let s = Scenario::load(&paper).unwrap();
        let mut run = Run::new(s.clone(), &paper).unwrap();
        // The fill lattice lies inside the facets: every ball clear of the mesh at the start.
        let r_in = 0.020 * (pi / 24.0).cos();
        let b = run.world.balls();
        let origin = run.world.jar_position();
        let inside = (0..b.len).all(|i| {
            let p = b.position.get(i) - origin;
            let x = (p.x.abs() - 0.5 * 0.03108).max(0.0);
            (x * x + p.y * p.y).sqrt() + 0.005 <= r_in
        });
        let n = run.total_steps();
        run.advance(n).unwrap();
        let l = run.world.ledger();
        let (residual, work) = (l.residual(), l.total.jar_work);
        let wall = run.world.collisions().ball_wall.count;
        // The same jar from the shipped file, the paper's contact rule, the same start.
        let mut f = s.clone();
        f.jar.shape = None;
        f.jar.mesh_file = Some(shipped.canonicalize().unwrap());
        f.jar.mesh_smooth_angle_deg = Some(millstone_lab::mesh::PAPER_SMOOTH_ANGLE_DEG);
        let cfg = f.world_config();
        let laws = millstone_lab::sim::scenario_laws(&f, &cfg, &paper).unwrap();
        let mut w = Box::new(millstone_lab::sim::LabWorld::new(cfg, laws).unwrap());
        let (mesh, carry) = millstone_lab::mesh::load(&f, &paper).unwrap().unwrap();
        w.set_mesh(mesh, carry).unwrap();
        w.fill_within(&millstone_lab::mesh::fill_stadium(&s), s.ball_count(), s.balls.diameter_m, s.run.seed).unwrap();
        let (settle_steps, ramp_steps, drive_steps) = millstone_lab::sim::phase_steps(&f);
        let mut from_file = Run { scenario: f, world: w, settle_steps, ramp_steps, drive_steps };
        from_file.advance(n).unwrap();
        (run.world.state_hash(), from_file.world.state_hash(), inside, wall, residual, work)
    });
    assert!(inside, "a ball starts in a facet's sagitta");
    assert!(wall > 10, "ball-wall collisions {wall}");
    assert!(work > 0.0 && residual.abs() < 2e-3 * work, "residual {residual:e} of W_jar {work:e} J");
    assert_eq!(hash_shape, hash_file, "shape = \"paper\" and jar_paper_12.stl differ");
}
