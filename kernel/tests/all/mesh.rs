//! The mesh wall against the analytic jar: the shipped STL, both STL formats, distances and
//! normals within the chord error and converging with refinement, exact flat faces,
//! de-duplication, the fit checks, and a stand-alone Hertz integrator on the mesh.

use crate::mesh_support;
use mesh_support::*;
use millstone_kernel::mesh::contact::closest_point;
use millstone_kernel::mesh::{stadium, stl, HistoryCarry, MeshContact, MeshError, MeshOptions, MeshWall, Region, TriMesh};
use millstone_kernel::{Vec3, Wall};
use std::f64::consts::PI;

const HALF_L: f64 = 0.5 * 0.03108;
const R_JAR: f64 = 0.020;
const HALF_D: f64 = 0.025;

fn query<const T: usize, const G: usize, const R: usize>(w: &MeshWall<T, G, R>, p: Vec3, r: f64) -> Vec<MeshContact> {
    let mut out = [MeshContact::NONE; 8];
    let n = w.contacts(p, r, &mut out);
    assert!(n <= out.len());
    out[..n].to_vec()
}

/// Triangles whose nearest point is within r of p (no de-duplication).
fn raw_touching<const T: usize, const G: usize, const R: usize>(w: &MeshWall<T, G, R>, p: Vec3, r: f64) -> usize {
    (0..w.mesh().len()).filter(|&t| (p - closest_point(p, w.mesh().triangle(t)).0).norm() < r).count()
}

#[test]
fn shipped_stl_is_the_generated_stadium() {
    big_stack(|| {
        let file = TriMesh::<524>::from_stl(SHIPPED, &opts()).unwrap();
        let made = stadium::<524>(&JAR, 64, &opts()).unwrap();
        assert_eq!((file.len(), made.len()), (524, 524));
        for t in 0..524 {
            for k in 0..3 {
                assert!((file.triangle(t)[k] - made.triangle(t)[k]).norm() < 1e-13, "triangle {t} vertex {k}");
            }
            // Inward: toward the nearest point of the jar's spine (|x| ≤ L/2, y = 0, z = 0).
            let [a, b, c] = file.triangle(t);
            let g = (a + b + c) * (1.0 / 3.0);
            let spine = Vec3::new(g.x.clamp(-HALF_L, HALF_L), 0.0, 0.0);
            assert!(file.normal(t).dot(spine - g) > 0.0, "triangle {t} points outward");
        }
        // Two caps of 2n + 4 vertices (perimeter 2n + 2, two fan centres).
        assert_eq!(file.vertex_count(), 2 * (2 * 64 + 4));
        assert_eq!(file.patch_count(), 3, "back face, front face, side wall");
        // Polygonal stadium volume: (2 R L + n R² sin(π/n)) · depth.
        let exact = (2.0 * R_JAR * 0.03108 + 64.0 * R_JAR * R_JAR * (PI / 64.0).sin()) * 0.05;
        assert!((file.volume() - exact).abs() < 1e-12 * exact, "{} vs {exact}", file.volume());
    });
}

/// The shipped paper's jar (Table 1's faceting, 12 segments per semicircle, 108 triangles) is
/// the generated stadium that `[jar] shape = "paper"` builds in memory.
#[test]
fn shipped_paper_jar_is_the_generated_stadium() {
    big_stack(|| {
        let file = TriMesh::<108>::from_stl(include_bytes!("../../../launch_configs/jar_paper_12.stl"), &opts()).unwrap();
        let made = stadium::<108>(&JAR, 12, &opts()).unwrap();
        assert_eq!((file.len(), made.len()), (108, 108));
        for t in 0..108 {
            assert_eq!(file.triangle(t), made.triangle(t), "triangle {t}: the file must be the jar bit for bit");
        }
        let exact = (2.0 * R_JAR * 0.03108 + 12.0 * R_JAR * R_JAR * (PI / 12.0).sin()) * 0.05;
        assert!((file.volume() - exact).abs() < 1e-12 * exact, "{} vs {exact}", file.volume());
        // Neighbouring side facets meet at π/12 = 15°.
        let o = MeshOptions { smooth_angle_rad: 0.256f64.to_radians(), ..opts() };
        let coplanar = TriMesh::<108>::from_stl(include_bytes!("../../../launch_configs/jar_paper_12.stl"), &o).unwrap();
        assert_eq!(coplanar.patch_count(), 2 + 2 * 12 + 2, "two caps, 2 × 12 curved facets, two straight walls");
    });
}

#[test]
fn ascii_binary_and_scaled_files_read_the_same() {
    big_stack(|| {
        let facets = facets_of_ascii(std::str::from_utf8(SHIPPED).unwrap());
        assert_eq!(facets.len(), 524);
        let mut bin = binary_stl(&facets, 1.0);
        assert!(stl::is_binary(&bin) && !stl::is_binary(SHIPPED));
        // A binary header may begin with "solid": the size decides.
        bin[..5].copy_from_slice(b"solid");
        assert!(stl::is_binary(&bin));
        let a = TriMesh::<524>::from_stl(SHIPPED, &opts()).unwrap();
        let b = TriMesh::<524>::from_stl(&bin, &opts()).unwrap();
        let mm = binary_stl(&facets, 1000.0);
        let mm_opts = MeshOptions { scale: 1e-3, ..opts() };
        let c = TriMesh::<524>::from_stl(&mm, &mm_opts).unwrap();
        let mm_text = ascii_stl(&facets.iter().map(|(v, n)| (v.map(|p| p * 1000.0), *n)).collect::<Vec<_>>());
        let d = TriMesh::<524>::from_stl(mm_text.as_bytes(), &mm_opts).unwrap();
        for t in 0..524 {
            for k in 0..3 {
                let p = a.triangle(t)[k];
                // f32: relative 2^-24 of |coordinate| ≤ 0.036 m.
                assert!((b.triangle(t)[k] - p).norm() < 4e-9);
                assert!((c.triangle(t)[k] - p).norm() < 4e-9);
                assert!((d.triangle(t)[k] - p).norm() < 1e-16);
            }
        }
        for m in [&b, &c, &d] {
            assert_eq!((m.vertex_count(), m.patch_count()), (a.vertex_count(), a.patch_count()));
        }
    });
}

/// Points inside the jar within `band` of the side wall and clear of the faces by the ball.
fn side_points(n: usize, band: f64, seed: u64) -> Vec<Vec3> {
    let mut rng = Rng::new(seed);
    let mut pts = Vec::new();
    while pts.len() < n {
        let p = Vec3::new(
            rng.range(-HALF_L - R_JAR, HALF_L + R_JAR),
            rng.range(-R_JAR, R_JAR),
            rng.range(-HALF_D + BALL_R + 1e-4, HALF_D - BALL_R - 1e-4),
        );
        let d = JAR.side_distance(p).0;
        if d > 0.0 && d < band {
            pts.push(p);
        }
    }
    pts
}

/// (max error on the arcs, max error on the straight walls) of the mesh's side distance, with
/// every per-point check of the chord geometry.
fn side_errors<const T: usize, const G: usize, const R: usize>(w: &MeshWall<T, G, R>, n: usize) -> (f64, f64) {
    let s = sagitta(R_JAR, n);
    let (mut arc, mut straight) = (0.0f64, 0.0f64);
    for p in side_points(4000, 0.98 * BALL_R, 7) {
        let (d_a, n_a, _) = JAR.side_distance(p);
        let c = query(w, p, BALL_R);
        assert_eq!(c.len(), 1, "one side contact at {p:?}: {c:?}");
        let c = c[0];
        assert_eq!(c.region, Region::Face, "a concave wall is touched on faces");
        assert!(c.normal.z == 0.0 && (c.normal.norm() - 1.0).abs() < 1e-15);
        // The facets are chords: inside the analytic wall by at most the sagitta.
        let err = d_a - c.distance;
        assert!(err >= -1e-15 && err <= s * (1.0 + 1e-9) + 1e-15, "error {err} > sagitta {s} at {p:?}");
        // Facet normals are the radial direction at the facet's middle: within π/2n.
        let angle = c.normal.dot(n_a).min(1.0).acos();
        assert!(angle <= PI / (2.0 * n as f64) + 1e-7, "normal off by {angle} at {p:?}");
        // Within r sin(π/2n) of the junction the first arc facet (a chord, inside the arc) is
        // nearer than the straight wall: the foot on it is at x > L/2 when ε < d sin(π/2n).
        if p.x.abs() <= HALF_L - BALL_R * (PI / (2.0 * n as f64)).sin() - 1e-12 {
            straight = straight.max(err.abs());
        } else {
            arc = arc.max(err);
        }
    }
    (arc, straight)
}

#[test]
fn side_wall_within_chord_error_and_converging() {
    big_stack(|| {
        let e16 = side_errors(&*wall::<140, 4096, 131072>(16), 16);
        let e64 = side_errors(&*wall::<524, 4096, 131072>(64), 64);
        let e256 = side_errors(&*wall::<2060, 4096, 524288>(256), 256);
        eprintln!("max side error (arc, straight) [m]: n=16 {e16:?}, n=64 {e64:?}, n=256 {e256:?}");
        // Straight walls are flat: exact to round-off.
        for e in [e16, e64, e256] {
            assert!(e.1 <= 1e-17, "straight wall error {}", e.1);
        }
        // The sampled maximum reaches the sagitta (the bound is attained, not loose) and shrinks
        // as 1/n² (16× per 4× refinement; sampled maxima, so ≥ 8×).
        for (e, n) in [(e16, 16), (e64, 64), (e256, 256)] {
            assert!(e.0 > 0.5 * sagitta(R_JAR, n), "n={n}: {} vs sagitta {}", e.0, sagitta(R_JAR, n));
        }
        assert!(e64.0 < e16.0 / 8.0 && e256.0 < e64.0 / 8.0);
    });
}

#[test]
fn flat_faces_are_exact() {
    big_stack(|| {
        let w = wall::<524, 4096, 131072>(64);
        let mut rng = Rng::new(11);
        let mut checked = 0;
        while checked < 2000 {
            let back = rng.next() < 0.5;
            let h = rng.range(1e-7, BALL_R * 0.999);
            let p = Vec3::new(rng.range(-0.035, 0.035), rng.range(-0.02, 0.02), if back { -HALF_D + h } else { HALF_D - h });
            if JAR.side_distance(p).0 <= BALL_R {
                continue;
            }
            let (d_a, n_a) = JAR.distance(if back { Wall::FaceBack } else { Wall::FaceFront }, p);
            let c = query(&*w, p, BALL_R);
            assert_eq!(c.len(), 1, "{p:?}: {c:?}");
            assert_eq!((c[0].distance, c[0].normal), (d_a, n_a), "bit-identical to the analytic face at {p:?}");
            checked += 1;
        }
    });
}

#[test]
fn a_ball_on_a_seam_of_the_flat_face_has_one_contact() {
    big_stack(|| {
        let w = wall::<524, 4096, 131072>(64);
        let m = w.mesh();
        // Fan triangles 0 and 1 of the back cap share the edge (fan centre → arc vertex 1).
        let [c0, _, v1] = m.triangle(0);
        assert_eq!(m.triangle(1)[0], c0);
        assert_eq!(m.triangle(1)[1], v1);
        let seam = (c0 + v1) * 0.5;
        for h in [BALL_R - 1e-6, 0.5 * BALL_R] {
            let p = seam + Vec3::new(0.0, 0.0, h);
            assert!(raw_touching(&*w, p, BALL_R) >= 2, "the test must touch both triangles");
            let c = query(&*w, p, BALL_R);
            assert_eq!(c.len(), 1, "{c:?}");
            assert_eq!((c[0].region, c[0].normal, c[0].patch), (Region::Face, Vec3::new(0.0, 0.0, 1.0), m.patch(0)));
            assert!((c[0].distance - h).abs() < 1e-17);
        }
    });
}

#[test]
fn a_ball_on_a_crease_of_the_curved_end_has_one_merged_contact() {
    big_stack(|| {
        let n = 64;
        let w = wall::<524, 4096, 131072>(n);
        let half = PI / (2.0 * n as f64);
        for k in [n / 2, n / 3, 1] {
            // On the radial line through arc vertex k (a crease): both facets' planes at r − δ.
            let phi = -0.5 * PI + PI * k as f64 / n as f64;
            let want = BALL_R - 2e-6;
            let rho = R_JAR - want / half.cos();
            let p = Vec3::new(HALF_L + rho * phi.cos(), rho * phi.sin(), 0.003);
            assert!(raw_touching(&*w, p, BALL_R) >= 2);
            let c = query(&*w, p, BALL_R);
            assert_eq!(c.len(), 1, "crease {k}: {c:?}");
            let side = w.mesh().patch(w.mesh().len() - 1);
            assert_eq!(c[0].patch, side);
            assert!((c[0].distance - want).abs() < 1e-15, "{} vs {want}", c[0].distance);
            let radial = Vec3::new(-phi.cos(), -phi.sin(), 0.0);
            assert!((c[0].normal.dot(radial).acos() - half).abs() < 1e-7);
        }
    });
}

#[test]
fn a_ball_in_the_corner_of_face_and_side_has_two_contacts() {
    big_stack(|| {
        let w = wall::<524, 4096, 131072>(64);
        let d = BALL_R - 1e-6;
        for p in [Vec3::new(0.004, R_JAR - d, -HALF_D + d), Vec3::new(-0.002, -R_JAR + d, HALF_D - d)] {
            let c = query(&*w, p, BALL_R);
            assert_eq!(c.len(), 2, "{c:?}");
            assert_ne!(c[0].patch, c[1].patch);
            let face = c.iter().find(|c| c.normal.z != 0.0).unwrap();
            let side = c.iter().find(|c| c.normal.z == 0.0).unwrap();
            let fw = if p.z < 0.0 { Wall::FaceBack } else { Wall::FaceFront };
            assert_eq!((face.distance, face.normal), JAR.distance(fw, p));
            let (d_a, n_a) = JAR.distance(Wall::Side, p);
            assert!((side.distance - d_a).abs() < 1e-17 && side.normal == n_a);
        }
    });
}

#[test]
fn history_keys_follow_the_patch_or_the_triangle() {
    big_stack(|| {
        let w = wall::<524, 4096, 131072>(64);
        let (mut patch_keys, mut tri_keys) = (Vec::new(), Vec::new());
        // Roll along the whole right half-cylinder and onto the straight walls.
        let rho = R_JAR - BALL_R + 1e-6;
        let path = (0..=100)
            .map(|i| Vec3::new(-HALF_L + 2.0 * HALF_L * i as f64 / 100.0, -rho, 0.0))
            .chain((0..=400).map(|i| {
                let phi = -0.5 * PI + PI * i as f64 / 400.0;
                Vec3::new(HALF_L + rho * phi.cos(), rho * phi.sin(), 0.0)
            }));
        for p in path {
            let c = query(&*w, p, BALL_R);
            assert_eq!(c.len(), 1);
            patch_keys.push(c[0].history_key(HistoryCarry::WithinPatch));
            tri_keys.push(c[0].history_key(HistoryCarry::PerTriangle));
        }
        patch_keys.dedup();
        tri_keys.sort();
        tri_keys.dedup();
        assert_eq!(patch_keys.len(), 1, "one smooth side patch");
        assert!(tri_keys.len() > 64, "{} triangles visited", tri_keys.len());
    });
}

/// An L-shaped prism (units 1 cm, depth 2 cm): its reflex edge at (1, 1) is convex seen from
/// the balls, the one place where two patches meet at an edge contact.
fn l_prism() -> Vec<[Vec3; 3]> {
    prism([(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)])
}

/// A prism 2 cm deep over a hexagon in cm whose vertex 3 sees the others (an L, a step).
fn prism(poly: [(f64, f64); 6]) -> Vec<[Vec3; 3]> {
    let s = 0.01;
    let cap = [[3, 4, 5], [3, 5, 0], [3, 0, 1], [3, 1, 2]];
    let (z0, z1) = (0.0, 2.0 * s);
    let p = |i: usize, z: f64| Vec3::new(poly[i].0 * s, poly[i].1 * s, z);
    let mut t = Vec::new();
    for c in cap {
        t.push([p(c[0], z0), p(c[1], z0), p(c[2], z0)]);
        t.push([p(c[0], z1), p(c[2], z1), p(c[1], z1)]);
    }
    for i in 0..6 {
        let j = (i + 1) % 6;
        t.push([p(i, z0), p(i, z1), p(j, z0)]);
        t.push([p(j, z0), p(i, z1), p(j, z1)]);
    }
    t
}

#[test]
fn coincident_edge_contacts_of_two_patches_merge_and_covered_ones_drop() {
    big_stack(|| {
        let o = MeshOptions::new(0.004);
        let w = MeshWall::<24, 4096, 65536>::from_mesh(TriMesh::from_triangles(&l_prism(), &o).unwrap(), &o).unwrap();
        assert_eq!(w.mesh().patch_count(), 8);
        // On the diagonal off the reflex edge: both walls' nearest point is the edge.
        let e = 0.001;
        let p = Vec3::new(0.01 - e, 0.01 - e, 0.01);
        assert_eq!(raw_touching(&w, p, 0.002), 2);
        let c = query(&w, p, 0.002);
        assert_eq!(c.len(), 1, "{c:?}");
        assert!(matches!(c[0].region, Region::Edge(_)));
        assert!((c[0].distance - e * 2f64.sqrt()).abs() < 1e-15);
        let diag = Vec3::new(-1.0, -1.0, 0.0) * (0.5f64.sqrt());
        assert!((c[0].normal - diag).norm() < 1e-12);
        // Beside the edge, in front of the wall x = 1: its face contact covers the other wall's
        // edge contact.
        let p = Vec3::new(0.01 - e, 0.01 + 0.0002, 0.005);
        assert_eq!(raw_touching(&w, p, 0.002), 2);
        let c = query(&w, p, 0.002);
        assert_eq!(c.len(), 1, "{c:?}");
        assert_eq!((c[0].region, c[0].normal), (Region::Face, Vec3::new(-1.0, 0.0, 0.0)));
        assert!((c[0].distance - e).abs() < 1e-15);
    });
}

#[test]
fn inscribed_sphere_and_ball_checks() {
    big_stack(|| {
        let o = MeshOptions::new(0.03);
        let w = MeshWall::<524, 4096, 1048576>::from_mesh(stadium(&JAR, 64, &o).unwrap(), &o).unwrap();
        // Largest sphere: centred on the spine, touching both straight walls: R.
        let ins = w.inscribed_radius();
        assert!((ins - R_JAR).abs() < 1e-8, "inscribed radius {ins}");
        // Concave radius of curvature of the side patch: the polygon's circumradius, R.
        let (rho, t, _) = w.mesh().concave_radius();
        assert!((rho - R_JAR).abs() < 1e-12 && w.mesh().normal(t).z == 0.0);
        assert_eq!(w.check_ball(0.005), Ok(()));
        assert_eq!(w.check_ball(0.0199), Ok(()));
        assert!(matches!(w.check_ball(0.0201), Err(MeshError::BallTooLargeForPatch { .. })));
        assert!(matches!(w.check_ball(0.031), Err(MeshError::BallBeyondReach { .. })));
        // A flat box of 6 mm: the ball does not fit although no patch is curved.
        let b = |x: f64, y: f64, z: f64| Vec3::new(x * 0.02, y * 0.02, z * 0.006);
        let tris = box_triangles(b);
        let w = MeshWall::<12, 4096, 65536>::from_mesh(TriMesh::from_triangles(&tris, &o).unwrap(), &o).unwrap();
        assert!((w.inscribed_radius() - 0.003).abs() < 1e-8);
        assert!(matches!(w.check_ball(0.005), Err(MeshError::BallDoesNotFit { radius, inscribed_radius })
            if radius == 0.005 && (inscribed_radius - 0.003).abs() < 1e-8));
    });
}

/// The unit cube mapped by f, 12 triangles, normals inward.
pub fn box_triangles(f: impl Fn(f64, f64, f64) -> Vec3) -> Vec<[Vec3; 3]> {
    let mut t = Vec::new();
    // For each face: axis, side; quads wound counter-clockwise seen from inside.
    for axis in 0..3 {
        for side in [0.0, 1.0] {
            let at = |u: f64, v: f64| {
                let mut c = [0.0; 3];
                c[axis] = side;
                c[(axis + 1) % 3] = u;
                c[(axis + 2) % 3] = v;
                f(c[0], c[1], c[2])
            };
            let (a, b, c, d) = (at(0.0, 0.0), at(1.0, 0.0), at(1.0, 1.0), at(0.0, 1.0));
            // (u, v, axis) is right-handed: u × v = +axis, inward at side 0.
            if side == 0.0 {
                t.push([a, b, c]);
                t.push([a, c, d]);
            } else {
                t.push([a, c, b]);
                t.push([a, d, c]);
            }
        }
    }
    t
}

#[test]
fn contains_ball_agrees_with_the_analytic_jar_off_the_chord_band() {
    big_stack(|| {
        let w = wall::<524, 4096, 131072>(64);
        let s = sagitta(R_JAR, 64);
        let mut rng = Rng::new(5);
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..3000 {
            let p = Vec3::new(rng.range(-0.04, 0.04), rng.range(-0.025, 0.025), rng.range(-0.03, 0.03));
            let r = rng.range(0.001, 0.005);
            // The facets are chords inside the analytic wall by at most the sagitta s.
            let m_in = w.contains_ball(p, r);
            if m_in {
                assert!(JAR.contains_ball(p, r), "{p:?} r={r}");
            }
            if JAR.contains_ball(p, r + s * (1.0 + 1e-9)) {
                assert!(m_in, "{p:?} r={r}");
            }
            if m_in { inside += 1 } else { outside += 1 }
        }
        assert!(inside > 300 && outside > 300, "{inside} {outside}");
    });
}

/// Semi-implicit Euler of one frictionless ball under gravity against a wall given as a contact
/// function (Hertz F = K δ^{3/2} along each contact normal, critically damped in the normal
/// direction only). Returns the positions.
fn integrate(mut contacts: impl FnMut(Vec3, &mut Vec<(f64, Vec3)>), p0: Vec3, g: Vec3, steps: usize, dt: f64) -> Vec<Vec3> {
    let r = BALL_R;
    let mass = 7700.0 * 4.0 / 3.0 * PI * r * r * r;
    // E* of two equal materials E = 2.05 GPa, ν = 0.235: E / (2 (1 − ν²)); K = 4/3 E* √R.
    let e_star = 2.05e9 / (2.0 * (1.0 - 0.235 * 0.235));
    let k = 4.0 / 3.0 * e_star * r.sqrt();
    let (mut p, mut v) = (p0, Vec3::ZERO);
    let mut out = Vec::with_capacity(steps);
    let mut cs = Vec::new();
    for _ in 0..steps {
        cs.clear();
        contacts(p, &mut cs);
        let mut f = g * mass;
        for &(d, n) in &cs {
            let delta = r - d;
            // Normal damping −2 √(m k_n) v_n with the tangent stiffness k_n = 3/2 K √δ
            // (critical for the linearised spring): impacts die out, sliding is free.
            let k_n = 1.5 * k * delta.sqrt();
            f += n * (k * delta * delta.sqrt() - 2.0 * (mass * k_n).sqrt() * v.dot(n));
        }
        v += f * (dt / mass);
        p += v * dt;
        out.push(p);
    }
    out
}

fn analytic_contacts(p: Vec3, cs: &mut Vec<(f64, Vec3)>) {
    for wall in Wall::ALL {
        if let Some(c) = JAR.touching(wall, p, BALL_R) {
            cs.push(c);
        }
    }
}

fn mesh_contacts<const T: usize, const G: usize, const R: usize>(w: &MeshWall<T, G, R>) -> impl FnMut(Vec3, &mut Vec<(f64, Vec3)>) + '_ {
    move |p, cs| {
        let mut out = [MeshContact::NONE; 4];
        let n = w.contacts(p, BALL_R, &mut out);
        cs.extend(out[..n].iter().map(|c| (c.distance, c.normal)));
    }
}

#[test]
fn a_ball_dropped_on_a_face_follows_the_analytic_wall_exactly() {
    big_stack(|| {
        let w = wall::<524, 4096, 131072>(64);
        let p0 = Vec3::new(0.003, -0.004, -HALF_D + BALL_R + 0.002);
        let g = Vec3::new(0.0, 0.0, -9.81);
        let (dt, steps) = (1e-6, 60_000);
        let a = integrate(analytic_contacts, p0, g, steps, dt);
        let m = integrate(mesh_contacts(&*w), p0, g, steps, dt);
        let lowest = a.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
        assert!(lowest < -HALF_D + BALL_R, "the ball must hit the face");
        assert_eq!(a, m, "flat faces are exact: the trajectories are bit-identical");
    });
}

#[test]
fn a_ball_swinging_in_the_curved_end_converges_to_the_analytic_swing() {
    big_stack(|| {
        // Gravity along +x: the right half-cylinder is the bottom of a frictionless pendulum of
        // length R − r; released at 40° from the bottom, clear of every wall (of the coarsest
        // mesh too: by 1 % of its sagitta). Half a period ≈ 0.12 s.
        let g = Vec3::new(9.81, 0.0, 0.0);
        let th = 40f64.to_radians();
        let rho = R_JAR - BALL_R - 1.01 * sagitta(R_JAR, 16);
        let p0 = Vec3::new(HALF_L + rho * th.cos(), rho * th.sin(), 0.0);
        let (dt, steps) = (1e-6, 120_000);
        let a = integrate(analytic_contacts, p0, g, steps, dt);
        let err = |m: Vec<Vec3>| a.iter().zip(&m).map(|(x, y)| (*x - *y).norm()).fold(0.0, f64::max);
        let e16 = err(integrate(mesh_contacts(&*wall::<140, 4096, 131072>(16)), p0, g, steps, dt));
        let e64 = err(integrate(mesh_contacts(&*wall::<524, 4096, 131072>(64)), p0, g, steps, dt));
        let e256 = err(integrate(mesh_contacts(&*wall::<2060, 4096, 524288>(256)), p0, g, steps, dt));
        let travel = a.iter().map(|p| (*p - p0).norm()).fold(0.0, f64::max);
        eprintln!("swing: travel {travel:.3e} m, max deviation n=16 {e16:.3e}, n=64 {e64:.3e}, n=256 {e256:.3e} m");
        assert!(travel > 0.01, "the ball must swing through the bottom");
        // The chord error falls as 1/n², but the trajectory's deviation as 1/n: at each of the
        // ~n creases it crosses, the normal turns by π/n and the normal damping takes
        // ½ m (v π/n)², so the energy lost (hence the phase lag) is ∝ n (π/n)² = π²/n.
        // Measured: 8.6e-4, 2.3e-4, 5.4e-5 m for n = 16, 64, 256 (3.7× and 4.3× per 4×).
        assert!(e64 < e16 / 3.0 && e256 < e64 / 3.0, "{e16} {e64} {e256}");
        assert!(e256 < 0.01 * travel);
    });
}

#[test]
fn with_liggghts_coplanar_patches_a_crease_has_two_contacts() {
    big_stack(|| {
        let n = 64;
        let o = MeshOptions { smooth_angle_rad: MeshOptions::LIGGGHTS_COPLANAR_RAD, ..opts() };
        let w = Box::new(MeshWall::<524, 4096, 131072>::from_mesh(stadium(&JAR, n, &o).unwrap(), &o).unwrap());
        // Two faces + (2n + 2) side quads, each quad's two triangles coplanar.
        assert_eq!(w.mesh().patch_count(), 2 + 2 * n + 2);
        let half = PI / (2.0 * n as f64);
        let want = BALL_R - 2e-6;
        let rho = R_JAR - want / half.cos();
        let phi = 0.0;
        let p = Vec3::new(HALF_L + rho * f64::cos(phi), rho * f64::sin(phi), 0.003);
        let c = query(&*w, p, BALL_R);
        assert_eq!(c.len(), 2, "{c:?}");
        assert!(c.iter().all(|c| c.region == Region::Face && (c.distance - want).abs() < 1e-15));
        assert_ne!(c[0].patch, c[1].patch);
    });
}

/// LIGGGHTS' feature activity on the stadium (`EdgeContacts::Liggghts`, from its
/// `surface_mesh_I.h`): a coplanar seam (each side quad's diagonal, the caps' inner edges) is
/// active on neither triangle; an edge between facets that are not coplanar on exactly one,
/// the higher index; a vertex on at most one triangle, the highest index around it, and on
/// none inside a flat cap (no active edge there).
#[test]
fn liggghts_feature_activity_on_the_stadium() {
    big_stack(|| {
        let o = MeshOptions { smooth_angle_rad: MeshOptions::LIGGGHTS_COPLANAR_RAD, ..opts() };
        let m = stadium::<524>(&JAR, 64, &o).unwrap();
        let (mut seams, mut creases) = (0, 0);
        for t in 0..m.len() {
            for k in 0..3 {
                let u = m.neighbour(t, k);
                let j = (0..3).find(|&j| m.neighbour(u, j) == t).unwrap();
                if m.patch(t) == m.patch(u) {
                    assert!(!m.edge_active(t, k) && !m.edge_active(u, j), "seam {t}/{u}");
                    seams += 1;
                } else {
                    assert_eq!((m.edge_active(t, k), m.edge_active(u, j)), (t > u, u > t), "crease {t}/{u}");
                    creases += 1;
                }
            }
        }
        // 130 side quads: their diagonals (and the caps' inner edges) are seams; between the
        // quads 130 creases, on the rims 260 (each counted from both sides).
        assert!(seams > 0 && creases == 2 * (130 + 260), "{seams} {creases}");
        // Vertices: the fan centres and the other cap-interior vertices have no active vertex;
        // on the rims of the +x curved end each of the 63 arc vertices between its ends (on
        // both rims) is active on exactly one triangle.
        let mut active_at = std::collections::HashMap::<[i64; 3], usize>::new();
        for t in 0..m.len() {
            for k in 0..3 {
                let v = m.triangle(t)[k];
                let key = [(v.x * 1e9).round() as i64, (v.y * 1e9).round() as i64, (v.z * 1e9).round() as i64];
                *active_at.entry(key).or_default() += m.vertex_active(t, k) as usize;
            }
        }
        assert!(active_at.values().all(|&c| c <= 1));
        let centre = [(HALF_L * 1e9).round() as i64, 0, (HALF_D * 1e9).round() as i64];
        assert_eq!(active_at[&centre], 0, "a flat cap's fan centre");
        let rim_curved = active_at.iter().filter(|(k, c)| (k[0] as f64) * 1e-9 > HALF_L + 1e-6 && **c == 1).count();
        assert_eq!(rim_curved, 2 * 63);
    });
}

/// With LIGGGHTS' rule a ball beside a concave crease of the curved end, touching one facet's
/// face, also has the crease edge as a contact when that edge belongs to the other facet
/// (LIGGGHTS counts and pushes it), and not otherwise; the nearest-point rule never has it.
#[test]
fn liggghts_edges_add_the_crease_edge_of_the_owning_facet() {
    big_stack(|| {
        use millstone_kernel::mesh::EdgeContacts;
        let n = 64;
        let near = MeshOptions { smooth_angle_rad: MeshOptions::LIGGGHTS_COPLANAR_RAD, ..opts() };
        let lig = MeshOptions { edge_contacts: EdgeContacts::Liggghts, ..near };
        let wn = Box::new(MeshWall::<524, 4096, 131072>::from_mesh(stadium(&JAR, n, &near).unwrap(), &near).unwrap());
        let wl = Box::new(MeshWall::<524, 4096, 131072>::from_mesh(stadium(&JAR, n, &lig).unwrap(), &lig).unwrap());
        let m = wl.mesh();
        let (mut with_edge, mut without) = (0, 0);
        for k in 1..n {
            // Beside arc vertex k, on one facet, its face at r − δ, a from the crease: the other
            // facet (θ = π/64 steeper) has its nearest point on the crease edge, inside r, when
            // h tan θ < a < √(r² − h²), h = r − δ (for δ > r (1 − cos θ) = 6 µm): here
            // 0.245 < a = 0.35 < 0.447 mm.
            for side in [-1.0, 1.0] {
                let phi_k = -0.5 * PI + PI * k as f64 / n as f64;
                let phi_f = phi_k + side * PI / (2.0 * n as f64);
                let (delta, off) = (2e-5, 3.5e-4);
                let radial = Vec3::new(phi_f.cos(), phi_f.sin(), 0.0);
                let tangent = Vec3::new(-phi_f.sin(), phi_f.cos(), 0.0) * -side;
                let apothem = R_JAR * (PI / (2.0 * n as f64)).cos();
                let chord = R_JAR * (PI / (2.0 * n as f64)).sin();
                let foot = Vec3::new(HALF_L, 0.0, 0.003) + radial * apothem + tangent * (chord - off);
                let p = foot - radial * (BALL_R - delta);
                let cn = query(&*wn, p, BALL_R);
                assert_eq!(cn.len(), 1, "nearest, crease {k}: {cn:?}");
                assert_eq!(cn[0].region, Region::Face);
                // The other facet's triangle whose nearest point is the crease edge, inside r.
                let raw: Vec<(usize, Region)> = (0..m.len())
                    .map(|t| (t, closest_point(p, m.triangle(t))))
                    .filter(|(t, (q, _))| (p - *q).norm() < BALL_R && m.patch(*t) != cn[0].patch && m.normal(*t).dot(p - *q) > 0.0)
                    .map(|(t, (_, r))| (t, r))
                    .collect();
                let Some(&(t, Region::Edge(e))) = raw.iter().find(|(_, r)| matches!(r, Region::Edge(_))) else { continue };
                let owned = m.edge_active(t, e as usize);
                let cl = query(&*wl, p, BALL_R);
                assert_eq!(cl.len(), 1 + owned as usize, "liggghts, crease {k}, side {side}: {cl:?}");
                if owned {
                    let e = cl.iter().find(|c| c.region != Region::Face).unwrap();
                    assert_eq!(e.triangle as usize, t);
                    assert!(e.distance < BALL_R && e.distance > cn[0].distance);
                    with_edge += 1;
                } else {
                    without += 1;
                }
            }
        }
        // Both owners occur along the arc (the rule is tested both ways).
        assert!(with_edge > 10 && without > 10, "{with_edge} {without}");
    });
}

/// A certified answer (`MeshWall::certify`) holds wherever it says: from centres near the walls
/// (on the flat faces' fans, the curved facets and their creases, the corners, the L prism's
/// concave and convex edges), the answer over the centre's list, no contact or one or two face
/// contacts (two patches: a corner), is certified for ρ; at points up to ρ away in every
/// direction the grid's own query gives the same answer, bit for bit: nothing, or the face
/// contacts of the same triangles as `face_contact` computes them (the world books exactly
/// that, module `world::mesh_walls`).
#[test]
fn a_certified_answer_is_the_querys_within_its_distance() {
    big_stack(|| {
        // Reach 1.2 R: the lists' skin (0.05 R here) fits.
        let o = MeshOptions::new(1.2 * BALL_R);
        let stadium_wall = Box::new(MeshWall::<524, 4096, 131072>::from_mesh(stadium(&JAR, 64, &o).unwrap(), &o).unwrap());
        let lo = MeshOptions { edge_contacts: millstone_kernel::mesh::EdgeContacts::Liggghts, smooth_angle_rad: MeshOptions::LIGGGHTS_COPLANAR_RAD, ..o };
        let liggghts_wall = Box::new(MeshWall::<524, 4096, 131072>::from_mesh(stadium(&JAR, 64, &lo).unwrap(), &lo).unwrap());
        let po = MeshOptions::new(0.004);
        let l_wall = MeshWall::<24, 4096, 65536>::from_mesh(TriMesh::from_triangles(&l_prism(), &po).unwrap(), &po).unwrap();
        // A 50 µm step in the ceiling: parallel planes closer than the skin, both in one list
        // (the watched plane must take the nearer).
        let step = prism([(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 1.005), (0.0, 1.005)]);
        let step_wall = MeshWall::<24, 4096, 65536>::from_mesh(TriMesh::from_triangles(&step, &po).unwrap(), &po).unwrap();
        // Centres in front of random triangles, or (`around`) anywhere in a box.
        fn check<const T: usize, const G: usize, const R: usize>(w: &MeshWall<T, G, R>, r: f64, seed: u64, around: Option<(Vec3, Vec3)>, rim: bool, seams: bool) -> (usize, usize, usize, usize, usize) {
            let mut rng = Rng::new(seed);
            let (mut faces, mut empties, mut points, mut corners, mut crossed) = (0, 0, 0, 0, 0);
            let skin = 0.05 * r;
            let mut out = [MeshContact::NONE; 16];
            for _ in 0..20_000 {
                // A centre in front of a random triangle, from overlapping to just clear.
                let t = (rng.next() * w.mesh().len() as f64) as usize % w.mesh().len();
                let [a, b, c] = w.mesh().triangle(t);
                let (u, v) = (rng.next(), rng.next());
                let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
                let mut p0 = match around {
                    Some((lo, hi)) => Vec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), rng.range(lo.z, hi.z)),
                    None => a + (b - a) * u + (c - a) * v + w.mesh().normal(t) * (r * rng.range(0.995, 1.01)),
                };
                // At the rim: in front of the side wall and as near a cap (a corner).
                if rim {
                    if w.mesh().normal(t).z.abs() > 0.5 {
                        continue;
                    }
                    let (lo, hi) = w.mesh().bounds();
                    p0.z = if rng.next() < 0.5 { lo.z + r * rng.range(0.995, 1.01) } else { hi.z - r * rng.range(0.995, 1.01) };
                }
                if around.is_some() && !(w.distance_to_mesh(p0) > 0.5 * r) {
                    continue;
                }
                if !w.contains_point(p0) {
                    continue;
                }
                let mut list = [0u32; 60];
                let mut lower = [0f32; 60];
                let Some((n, _)) = w.near_triangles(p0, r + skin, &mut list, &mut lower) else { continue };
                // Sorted by the lower bounds, as the world's lists (built here at p0: moved 0).
                let mut by_lower: Vec<(f32, u32)> = lower[..n].iter().copied().zip(list[..n].iter().copied()).collect();
                by_lower.sort_by(|a, b| a.0.total_cmp(&b.0));
                let (lower, list): (Vec<f32>, Vec<u32>) = by_lower.into_iter().unzip();
                let list = &list[..];
                let found = w.contacts_among(list, p0, r, &mut out);
                if found > 2 || out[..found].iter().any(|c| c.region != Region::Face) {
                    continue;
                }
                let face: Vec<usize> = out[..found].iter().map(|c| list.iter().position(|&t| t == c.triangle).unwrap()).collect();
                // As the world caps it: within the skin of the list's centre.
                let (rho, watch) = w.certify(list, &lower, 0.0, 0.99 * skin, &face, seams, p0, r);
                let rho = rho.min(0.99 * skin);
                if rho == 0.0 {
                    continue;
                }
                match face.len() {
                    0 => empties += 1,
                    1 => faces += 1,
                    _ => corners += 1,
                }
                for k in 0..8 {
                    let dir = Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                    let along = if k < 4 { 0.999 } else { rng.next() };
                    let d = dir * (rho * along / dir.norm());
                    // (Within the watched planes' bounds too; past one, the certificate is not read.)
                    if !watch.iter().all(|g| g[0] * d.x + g[1] * d.y + g[2] * d.z < g[3]) {
                        continue;
                    }
                    let p = p0 + d;
                    let n = w.contacts(p, r, &mut out);
                    points += 1;
                    if face.is_empty() {
                        assert_eq!(n, 0, "certified empty at {p0:?} (ρ {rho:e}), {n} contacts at {p:?}: {:?}", &out[..n]);
                        continue;
                    }
                    // The world books the faces when each touches (else it queries).
                    let certified: Option<Vec<MeshContact>> = face.iter().map(|&k| w.face_contact(list[k], p, r)).collect();
                    let Some(certified) = certified else { continue };
                    let faces_of = face.iter().map(|&k| list[k]).collect::<Vec<_>>();
                    assert_eq!(n, face.len(), "certified faces {faces_of:?} at {p0:?} (ρ {rho:e}); at {p:?}: {:?}", &out[..n]);
                    // Across seams (`seams`), the query's triangle may be another of the face's
                    // flat face: the same distance, normal, patch and region, bit for bit.
                    let same = |x: &MeshContact, y: &MeshContact| {
                        x.distance.to_bits() == y.distance.to_bits()
                            && x.normal.to_array().map(f64::to_bits) == y.normal.to_array().map(f64::to_bits)
                            && (x.triangle == y.triangle || seams)
                            && x.patch == y.patch
                            && x.region == y.region
                    };
                    for c in &certified {
                        assert!(out[..n].iter().any(|o| same(o, c)), "at {p:?}: the query's {:?}, certified {c:?}", &out[..n]);
                        crossed += out[..n].iter().all(|o| o.triangle != c.triangle) as usize;
                    }
                }
            }
            (faces, empties, points, corners, crossed)
        }
        // Corners: the side wall and a cap both touching (two face contacts, two patches).
        for (name, r, seed, seams) in [("rim", BALL_R, 7, true), ("rim, 2.5 mm", 0.5 * BALL_R, 8, true), ("rim, per triangle", BALL_R, 9, false)] {
            let (_, _, points, corners, crossed) = check(&stadium_wall, r, seed, None, true, seams);
            assert!(corners > 1_000, "{name}: {corners} corner certificates, {points} points");
            assert_eq!(crossed > 0, seams, "{name}: {crossed} certified faces answered by another triangle");
        }
        for (name, (faces, empties, points, _, crossed)) in [
            ("stadium, 20°", check(&stadium_wall, BALL_R, 1, None, false, true)),
            ("stadium, 20°, per triangle", check(&stadium_wall, BALL_R, 10, None, false, false)),
            ("stadium, 2.5 mm", check(&stadium_wall, 0.5 * BALL_R, 2, None, false, true)),
            ("stadium, LIGGGHTS rules", check(&liggghts_wall, BALL_R, 3, None, false, true)),
            ("L prism", check(&l_wall, 0.002, 4, None, false, true)),
            ("step", check(&step_wall, 0.002, 5, None, false, true)),
            ("under the step", check(&step_wall, 0.002, 6, Some((Vec3::new(0.006, 0.0075, 0.005), Vec3::new(0.014, 0.00805, 0.015))), false, true)),
        ] {
            println!("{name}: {faces} face and {empties} empty certificates, {points} points, {crossed} answered by another triangle of the flat face");
            if name.starts_with("stadium") {
                // Certificates cross the flat faces' seams exactly when asked to.
                assert_eq!(crossed > 100, !name.ends_with("per triangle"), "{name}: {crossed} certified faces answered by another triangle");
            }
            // Most centres get a certificate of either kind (the test exercises both); the box
            // around the step is mostly clear of the walls (few face certificates).
            let min_faces = if name == "under the step" { 500 } else { 2_000 };
            assert!(faces > min_faces && empties > 2_000, "{name}: {faces} face and {empties} empty certificates, {points} points");
        }
    });
}
