//! ns per ball–wall query: the shipped mesh (`MeshWall::contacts`) against the analytic stadium
//! (one ball at a time: `WallShape::surely_clear`, then `touching` for the three walls; the
//! world's wall tests now take four balls at a time with `distances_lanes`) on the
//! same points: balls touching the side wall, touching a flat face (overlap ≤ 2 % of r), and
//! clear of every wall.

use criterion::{criterion_group, Criterion, Throughput};
use millstone_kernel::mesh::{MeshContact, MeshOptions, MeshWall};
use millstone_kernel::rng::SplitMix64;
use millstone_kernel::{Stadium, Vec3, Wall, WallShape};
use std::hint::black_box;

const JAR: Stadium = Stadium::EMAX_125ML;
const STL: &[u8] = include_bytes!("../../launch_configs/jar_stadium_64.stl");
const R: f64 = 0.005;
const POINTS: usize = 1024;

type Jar64 = MeshWall<524, 32768, 524288>;

/// POINTS ball centres (jar frame) accepted by `keep`, drawn uniformly in the jar's bounds.
fn points(seed: u64, keep: impl Fn(Vec3) -> bool) -> Vec<Vec3> {
    let mut rng = SplitMix64(seed);
    let mut out = Vec::with_capacity(POINTS);
    while out.len() < POINTS {
        let p = Vec3::new(0.0355 * rng.next_signed(), 0.02 * rng.next_signed(), 0.025 * rng.next_signed());
        if JAR.side_distance(p).0 > 0.0 && keep(p) {
            out.push(p);
        }
    }
    out
}

/// Overlaps of a real contact: δ/r up to 2 % (a 5 mm steel ball at 5 m/s on the calibrated
/// soft steel reaches ~1 %); deeper balls see more triangles within r and are not the mill's.
fn touching(d: f64) -> bool {
    d < R && d > 0.98 * R
}

fn cases() -> [(&'static str, Vec<Vec3>); 3] {
    let face = |p: Vec3| 0.025 - p.z.abs();
    let side = |p: Vec3| JAR.side_distance(p).0;
    [
        ("side", points(1, |p| touching(side(p)) && face(p) > R)),
        ("face", points(2, |p| touching(face(p)) && side(p) > R)),
        ("clear", points(3, |p| face(p) > R && side(p) > R)),
    ]
}

fn analytic(ps: &[Vec3]) -> usize {
    let mut n = 0;
    for &p in ps {
        if WallShape::Jar.surely_clear(&JAR, p, R) {
            continue;
        }
        for w in Wall::ALL {
            if let Some((d, nrm)) = WallShape::Jar.touching(&JAR, w, p, R) {
                black_box((d, nrm));
                n += 1;
            }
        }
    }
    n
}

fn mesh(w: &Jar64, ps: &[Vec3]) -> usize {
    let mut out = [MeshContact::NONE; 4];
    let mut n = 0;
    for &p in ps {
        let k = w.contacts(p, R, &mut out);
        black_box(&out);
        n += k;
    }
    n
}

fn bench(c: &mut Criterion) {
    let w: Box<Jar64> = Box::new(MeshWall::from_stl(STL, &MeshOptions::new(R)).unwrap());
    let mut g = c.benchmark_group("ball_wall_query");
    g.throughput(Throughput::Elements(POINTS as u64));
    for (name, ps) in cases() {
        let (na, nm) = (analytic(&ps), mesh(&w, &ps));
        eprintln!("{name}: {POINTS} balls, contacts analytic {na}, mesh {nm}");
        g.bench_function(format!("analytic/{name}"), |b| b.iter(|| analytic(black_box(&ps))));
        g.bench_function(format!("mesh64/{name}"), |b| b.iter(|| mesh(&w, black_box(&ps))));
    }
    g.finish();
}

criterion_group!(benches, bench);

// The mesh is a ~1 MB value: build it on a thread with room for it.
fn main() {
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(|| {
            benches();
            Criterion::default().configure_from_args().final_summary();
        })
        .unwrap()
        .join()
        .unwrap();
}
