//! Shared by the mesh tests: the shipped STL, stadium meshes, an STL writer and a seeded RNG.
#![allow(dead_code)]

use millstone_kernel::mesh::{stadium, MeshOptions, MeshWall};
use millstone_kernel::{Stadium, Vec3};

pub const JAR: Stadium = Stadium::EMAX_125ML;
/// The shipped mesh (64 segments per semicircle, 524 triangles).
pub const SHIPPED: &[u8] = include_bytes!("../../../../launch_configs/jar_stadium_64.stl");

/// 16, 64, 256 segments: 140, 524, 2060 triangles.
pub type Wall16 = MeshWall<140, 4096, 131072>;
pub type Wall64 = MeshWall<524, 4096, 131072>;
pub type Wall256 = MeshWall<2060, 4096, 524288>;

pub const BALL_R: f64 = 0.005;

pub fn opts() -> MeshOptions {
    MeshOptions::new(BALL_R)
}

pub fn wall<const T: usize, const G: usize, const R: usize>(segments: usize) -> Box<MeshWall<T, G, R>> {
    Box::new(MeshWall::from_mesh(stadium::<T>(&JAR, segments, &opts()).unwrap(), &opts()).unwrap())
}

/// Runs f on a thread with a stack large enough for meshes held by value.
pub fn big_stack<F: FnOnce() + Send + 'static>(f: F) {
    std::thread::Builder::new().stack_size(256 << 20).spawn(f).unwrap().join().unwrap();
}

/// Sagitta of a chord of an n-segment semicircle of radius r: r (1 − cos(π/2n)).
pub fn sagitta(r: f64, n: usize) -> f64 {
    r * (1.0 - (std::f64::consts::PI / (2.0 * n as f64)).cos())
}

/// The facets of an ASCII STL as (vertices, normal) by a naive reader independent of the kernel's.
pub fn facets_of_ascii(text: &str) -> Vec<([Vec3; 3], Vec3)> {
    let mut out = Vec::new();
    let mut nrm = Vec3::ZERO;
    let mut vs = Vec::new();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        let num = |i: usize| w[i].parse::<f64>().unwrap();
        match w.first().copied() {
            Some("facet") => nrm = Vec3::new(num(2), num(3), num(4)),
            Some("vertex") => vs.push(Vec3::new(num(1), num(2), num(3))),
            Some("endfacet") => {
                out.push(([vs[0], vs[1], vs[2]], nrm));
                vs.clear();
            }
            _ => {}
        }
    }
    out
}

/// A binary STL of the facets, coordinates multiplied by `factor` (f32).
pub fn binary_stl(facets: &[([Vec3; 3], Vec3)], factor: f64) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b[..12].copy_from_slice(b"binary test ");
    b.extend_from_slice(&(facets.len() as u32).to_le_bytes());
    for (v, n) in facets {
        for p in [*n, v[0] * factor, v[1] * factor, v[2] * factor] {
            for c in p.to_array() {
                b.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&0u16.to_le_bytes());
    }
    b
}

/// An ASCII STL of the facets.
pub fn ascii_stl(facets: &[([Vec3; 3], Vec3)]) -> String {
    let mut s = String::from("solid test\n");
    for (v, n) in facets {
        s += &format!("  facet normal {:e} {:e} {:e}\n    outer loop\n", n.x, n.y, n.z);
        for p in v {
            s += &format!("      vertex {:e} {:e} {:e}\n", p.x, p.y, p.z);
        }
        s += "    endloop\n  endfacet\n";
    }
    s += "endsolid test\n";
    s
}

/// The kernel's SplitMix64 with a range helper.
pub struct Rng(millstone_kernel::rng::SplitMix64);
impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(millstone_kernel::rng::SplitMix64(seed))
    }
    pub fn next(&mut self) -> f64 {
        self.0.next_f64()
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}
