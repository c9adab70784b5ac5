//! Scenes shared by the kernel benches.

use millstone_kernel::fill::{ball_count_for_fill, TABLE4_JAR_VOLUME_M3};
use millstone_kernel::mesh::paper;
use millstone_kernel::{Coefficients, HertzMindlin, World, WorldConfig};

pub type Mill = World<1024, 16384, HertzMindlin>;

/// A bench case: the paper's reference conditions for the speed targets.
#[derive(Clone, Copy)]
pub struct Case {
    #[allow(dead_code)] // not every program that shares this module prints it
    pub name: &'static str,
    pub fill_ratio: f64,
    pub diameter: f64,
    pub rpm: f64,
    pub coefficients: Coefficients,
}

/// The kernel issue's cases (a), (b), (c), calibrated coefficients.
pub const CASES: [Case; 3] = [
    Case { name: "a_24x10mm_600rpm", fill_ratio: 0.10, diameter: 0.010, rpm: 600.0, coefficients: Coefficients::CALIBRATED },
    Case { name: "b_191x5mm_1698rpm", fill_ratio: 0.10, diameter: 0.005, rpm: 1698.0, coefficients: Coefficients::CALIBRATED },
    Case { name: "c_764x5mm_1200rpm", fill_ratio: 0.40, diameter: 0.005, rpm: 1200.0, coefficients: Coefficients::CALIBRATED },
];

/// The cases of the LIGGGHTS timing set-up (`shared/liggghts-timing/README.md`): (a) and (b) as
/// above, (c) 24 × 10 mm with the standard set at 1200 rpm, (d) 96 × 10 mm calibrated at 600 rpm.
#[allow(dead_code)]
pub const LIGGGHTS_CASES: [(&str, Case); 4] = [
    ("a", CASES[0]),
    ("b", CASES[1]),
    ("lc", Case { name: "lc_24x10mm_standard_1200rpm", fill_ratio: 0.10, diameter: 0.010, rpm: 1200.0, coefficients: Coefficients::STANDARD }),
    ("d", Case { name: "d_96x10mm_600rpm", fill_ratio: 0.40, diameter: 0.010, rpm: 600.0, coefficients: Coefficients::CALIBRATED }),
];

/// The case of a tag: a, b, c (the kernel cases), lc, d (the LIGGGHTS-only ones).
#[allow(dead_code)]
pub fn case_by_tag(tag: &str) -> Option<&'static Case> {
    match tag {
        "a" => Some(&CASES[0]),
        "b" => Some(&CASES[1]),
        "c" => Some(&CASES[2]),
        _ => LIGGGHTS_CASES.iter().find(|(t, _)| *t == tag).map(|(_, c)| c),
    }
}

/// An empty world of the case's law, on the SIMD path `MILLSTONE_SIMD` names (default: the
/// CPU's best).
fn mill(cfg: WorldConfig, case: &Case) -> Box<Mill> {
    use millstone_kernel::simd;
    let forced = std::env::var(simd::ENV).ok();
    simd::select_from_env_value(forced.as_deref()).unwrap_or_else(|e| panic!("{}={}: {e}", simd::ENV, forced.unwrap_or_default()));
    Box::new(Mill::new(cfg, cfg.paper_laws(case.coefficients).unwrap()).unwrap())
}

/// Filled, settled 0.2 s, then driven until the ramp is over and 0.2 s more: driven steady state.
pub fn driven(case: &Case) -> Box<Mill> {
    driven_on(case, None)
}

/// [`driven`], the walls the analytic stadium (`None`) or this mesh.
fn driven_on(case: &Case, mesh: Option<&'static dyn millstone_kernel::mesh::WallMesh>) -> Box<Mill> {
    let cfg = WorldConfig { grid_every: 100, ..WorldConfig::default() };
    let mut w = mill(cfg, case);
    if let Some(m) = mesh {
        w.set_mesh(m, millstone_kernel::mesh::HistoryCarry::WithinPatch).unwrap();
    }
    let n = ball_count_for_fill(case.fill_ratio, TABLE4_JAR_VOLUME_M3, case.diameter);
    if mesh.is_some() && mesh_name() == "paper" {
        // Inside the facets (end radius R cos(π/2n)), as the lab fills the paper's jar.
        let jar = millstone_kernel::mesh::paper::fill_stadium(&cfg.jar, paper::FACETS);
        w.fill_within(&jar, n, case.diameter, 1).unwrap();
    } else {
        w.fill(n, case.diameter, 1).unwrap();
    }
    w.run((0.2 / cfg.dt) as u64).unwrap();
    w.set_rpm(case.rpm).unwrap();
    let ramp = millstone_kernel::rpm_to_rad_s(case.rpm) / cfg.max_angular_acceleration_rad_s2;
    w.run(((ramp + 0.2) / cfg.dt) as u64).unwrap();
    w.reset_statistics();
    w
}

/// Like [`driven`], but the driven state is kept in `/tmp/millstone-profile-<case>-<build>.bin`
/// (raw state bits; one file per build directory) and restored from there on later runs, so
/// profiling runs start at once.
#[allow(dead_code)]
pub fn driven_cached(case: &Case, tag: &str) -> Box<Mill> {
    cached(case, tag, false)
}

/// Like [`driven_mesh`], cached as [`driven_cached`] is (in `/tmp/millstone-profile-<tag>-mesh-<mesh_name>-<build>.bin`).
#[allow(dead_code)]
pub fn driven_mesh_cached(case: &Case, tag: &str) -> Box<Mill> {
    cached(case, tag, true)
}

#[allow(dead_code)]
fn cached(case: &Case, tag: &str, mesh: bool) -> Box<Mill> {
    use millstone_kernel::snapshot::StateVisitor;
    struct Save(Vec<u64>);
    impl StateVisitor for Save {
        fn f64(&mut self, x: &mut f64) {
            self.0.push(x.to_bits());
        }
        fn u64(&mut self, x: &mut u64) {
            self.0.push(*x);
        }
    }
    /// Reads the saved values in order; a file of another length (another build's state
    /// layout, say another worktree's) is refused and the state made afresh.
    struct Load(Vec<u64>, usize);
    impl Load {
        fn next(&mut self) -> u64 {
            let v = self.0.get(self.1).copied().unwrap_or(0);
            self.1 += 1;
            v
        }
    }
    impl StateVisitor for Load {
        fn f64(&mut self, x: &mut f64) {
            *x = f64::from_bits(self.next());
        }
        fn u64(&mut self, x: &mut u64) {
            *x = self.next();
        }
    }
    // One cache per build directory: worktrees with other state layouts do not share it.
    let build = std::env::current_exe().ok().and_then(|p| p.parent().map(|d| d.to_string_lossy().into_owned())).unwrap_or_default();
    let key = build.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3)) as u32;
    let path = if mesh { format!("/tmp/millstone-profile-{tag}-mesh-{}-{key:08x}.bin", mesh_name()) } else { format!("/tmp/millstone-profile-{tag}-{key:08x}.bin") };
    if let Ok(bytes) = std::fs::read(&path) {
        let vals: Vec<u64> = bytes.chunks(8).map(|c| u64::from_le_bytes(c.try_into().unwrap())).collect();
        let cfg = WorldConfig { grid_every: 100, ..WorldConfig::default() };
        let mut w = mill(cfg, case);
        if mesh {
            w.set_mesh(jar_mesh(case.diameter), millstone_kernel::mesh::HistoryCarry::WithinPatch).unwrap();
        }
        let n = vals.len();
        let mut load = Load(vals, 0);
        if w.visit_state(&mut load).is_ok() && load.1 == n {
            return w;
        }
    }
    let mut w = if mesh { driven_mesh(case) } else { driven(case) };
    let mut t = Save(Vec::new());
    w.visit_state(&mut t).unwrap();
    let bytes: Vec<u8> = t.0.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&path, bytes).unwrap();
    w
}

/// The shipped stadium mesh (64 segments per semicircle, 524 triangles), indexed for balls of
/// `diameter` with the per-ball lists' skin (0.2 R), leaked: the world holds it as `&'static`.
#[allow(dead_code)]
pub fn jar_mesh(diameter: f64) -> &'static dyn millstone_kernel::mesh::WallMesh {
    use millstone_kernel::mesh::{MeshOptions, MeshWall};
    if mesh_name() == "paper" {
        // The paper's rules (each flat facet its own smooth patch), as the lab's and the
        // bridge's paper jar.
        const T: usize = paper::triangles(paper::FACETS);
        let opts = paper::options(paper::reach(diameter));
        let jar = WorldConfig::default().jar;
        let tri = millstone_kernel::mesh::stadium::<T>(&jar, paper::FACETS, &opts).unwrap();
        return Box::leak(Box::new(MeshWall::<T, 4096, 131072>::from_mesh(tri, &opts).unwrap()));
    }
    let opts = MeshOptions::new(0.6 * diameter);
    let stl = include_bytes!("../../../launch_configs/jar_stadium_64.stl");
    Box::leak(Box::new(MeshWall::<524, 4096, 131072>::from_stl(stl, &opts).unwrap()))
}

/// The mesh of the mesh benches: `stadium64`, the shipped 64-segment stadium (524 triangles,
/// the default), or with `MILLSTONE_BENCH_MESH=paper` the paper's jar of Table 1's faceting
/// (the bench jar's stadium with 12 facets per semicircle, 108 triangles, as `[jar] shape =
/// "paper"` builds it; `launch_configs/jar_paper_12.stl` is the same of the lab's jar).
#[allow(dead_code)]
pub fn mesh_name() -> &'static str {
    match std::env::var("MILLSTONE_BENCH_MESH").as_deref() {
        Ok("paper") => "paper",
        Ok("stadium64") | Err(_) => "stadium64",
        Ok(other) => panic!("MILLSTONE_BENCH_MESH={other}: expected stadium64 or paper"),
    }
}

/// Like [`driven`], with the jar's walls the shipped mesh (history carried within a patch).
#[allow(dead_code)]
pub fn driven_mesh(case: &Case) -> Box<Mill> {
    driven_on(case, Some(jar_mesh(case.diameter)))
}

/// The ball pairs (i < j, in key order) of `b` closer than R_i + R_j + `skin`, each with whether
/// it overlaps (closer than R_i + R_j): by every pair, for the programs that lay out contacts of
/// their own (`floor`, `gather_cost`).
#[allow(dead_code)]
pub fn pairs_within(b: &millstone_kernel::state::Balls<1024>, skin: f64) -> Vec<(usize, usize, bool)> {
    let p = &b.position;
    let mut pairs = Vec::new();
    for i in 0..b.len {
        for j in i + 1..b.len {
            let d2 = (p.x[i] - p.x[j]).powi(2) + (p.y[i] - p.y[j]).powi(2) + (p.z[i] - p.z[j]).powi(2);
            let rsum = b.radius[i] + b.radius[j];
            if d2 < (rsum + skin).powi(2) {
                pairs.push((i, j, d2 < rsum * rsum));
            }
        }
    }
    pairs
}
