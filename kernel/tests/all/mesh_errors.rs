//! Every mesh error, each produced by a crafted bad mesh, with its message.

use crate::mesh_support;
use mesh_support::*;
use millstone_kernel::mesh::{stadium, MeshError, MeshOptions, MeshWall, TriMesh};
use millstone_kernel::Vec3;

type M = TriMesh<600>;

fn shipped_facets() -> Vec<([Vec3; 3], Vec3)> {
    facets_of_ascii(std::str::from_utf8(SHIPPED).unwrap())
}

fn tris() -> Vec<[Vec3; 3]> {
    shipped_facets().into_iter().map(|f| f.0).collect()
}

fn err_of(r: Result<M, MeshError>) -> MeshError {
    match r {
        Ok(_) => panic!("the bad mesh was accepted"),
        Err(e) => e,
    }
}

fn from_tris(t: &[[Vec3; 3]]) -> MeshError {
    err_of(M::from_triangles(t, &opts()))
}

fn from_text(s: &str) -> MeshError {
    err_of(M::from_stl(s.as_bytes(), &opts()))
}

/// The shipped file's text with line `line` (1-based) replaced.
fn with_line(line: usize, new: &str) -> String {
    let text = std::str::from_utf8(SHIPPED).unwrap();
    text.lines().enumerate().map(|(i, l)| if i + 1 == line { new.to_string() } else { l.to_string() } + "\n").collect()
}

#[test]
fn the_good_mesh_is_accepted() {
    big_stack(|| {
        M::from_triangles(&tris(), &opts()).unwrap();
        M::from_stl(SHIPPED, &opts()).unwrap();
    });
}

#[test]
fn open_mesh() {
    big_stack(|| {
        let mut t = tris();
        t.remove(300);
        let e = from_tris(&t);
        assert!(matches!(e, MeshError::OpenEdge { .. }), "{e:?}");
        assert!(e.to_string().contains("open"));
    });
}

#[test]
fn non_manifold_edge() {
    big_stack(|| {
        // A fin on edge 0 of triangle 10: that edge now has three triangles.
        let mut t = tris();
        let [a, b, _] = t[10];
        t.push([b, a, (a + b) * 0.5 + Vec3::new(0.0, 0.0, 0.01)]);
        let e = from_tris(&t);
        // Reported at the first triangle (in file order) that uses the edge {a, b}.
        let MeshError::NonManifoldEdge { triangle, edge, uses: 3, line: 0 } = e else { panic!("{e:?}") };
        let (p, q) = (t[triangle][edge], t[triangle][(edge + 1) % 3]);
        assert!((p, q) == (a, b) || (p, q) == (b, a), "{e:?}");
        assert!(triangle <= 10);
        assert!(e.to_string().contains("3 triangles"));
    });
}

#[test]
fn inconsistent_orientation() {
    big_stack(|| {
        let mut t = tris();
        t[42] = [t[42][0], t[42][2], t[42][1]];
        let e = from_tris(&t);
        assert!(
            matches!(e, MeshError::InconsistentOrientation { triangle, neighbour, .. } if triangle == 42 || neighbour == 42),
            "{e:?}"
        );
    });
}

#[test]
fn inverted_normals() {
    big_stack(|| {
        let t: Vec<_> = tris().into_iter().map(|[a, b, c]| [a, c, b]).collect();
        let e = from_tris(&t);
        let MeshError::InvertedNormals { signed_volume_m3 } = e else { panic!("{e:?}") };
        // Reported with the inward convention: minus the polygonal jar's volume
        // (2 R L + n R² sin(π/n)) · depth.
        let v = (2.0 * 0.02 * 0.03108 + 64.0 * 0.02 * 0.02 * (std::f64::consts::PI / 64.0).sin()) * 0.05;
        assert!((signed_volume_m3 + v).abs() < 1e-12 * v, "{signed_volume_m3} vs {v}");
        assert!(e.to_string().contains("reverse"));
    });
}

#[test]
fn facet_normal_against_the_winding() {
    big_stack(|| {
        // Line 2 is the first facet's normal (0 0 1); flip it.
        let e = from_text(&with_line(2, "  facet normal 0 0 -1"));
        assert_eq!(e, MeshError::NormalAgainstWinding { triangle: 0, line: 2 });
        assert!(e.to_string().contains("line 2"));
    });
}

#[test]
fn degenerate_triangles() {
    big_stack(|| {
        let mut t = tris();
        t[7][2] = t[7][1];
        assert_eq!(from_tris(&t), MeshError::Degenerate { triangle: 7, line: 0 });
        // Three distinct collinear points.
        let mut t = tris();
        t[8][2] = (t[8][0] + t[8][1]) * 0.5;
        assert_eq!(from_tris(&t), MeshError::Degenerate { triangle: 8, line: 0 });
        // Two vertices 2e-7 m apart: not zero area, but welded into one with a 1e-6 m tolerance.
        let mut t = tris();
        let [a, b, _] = t[9];
        t.push([a, b, a + Vec3::new(2e-7, 0.0, 0.0)]);
        let o = MeshOptions { weld_tolerance_m: 1e-6, ..opts() };
        let e = err_of(M::from_triangles(&t, &o));
        assert_eq!(e, MeshError::Degenerate { triangle: 524, line: 0 });
    });
}

#[test]
fn too_many_triangles() {
    big_stack(|| {
        let e = TriMesh::<100>::from_stl(SHIPPED, &opts()).unwrap_err();
        assert_eq!(e, MeshError::TooManyTriangles { capacity: 100 });
        let e = stadium::<523>(&JAR, 64, &opts()).unwrap_err();
        assert_eq!(e, MeshError::TooManyTriangles { capacity: 523 });
    });
}

#[test]
fn malformed_ascii_names_the_line() {
    big_stack(|| {
        // Line 4 of the shipped file is the first facet's first vertex.
        let e = from_text(&with_line(4, "      vertx 0 0 0"));
        assert_eq!(e, MeshError::Malformed { line: 4, expected: "vertex" });
        assert!(e.to_string().contains("line 4"), "{e}");
        let e = from_text(&with_line(12, "      vertex 1.0e-2x 0 0"));
        assert_eq!(e, MeshError::Malformed { line: 12, expected: "three numbers after 'vertex'" });
        let e = from_text(&with_line(9, "  facet normal 0 0"));
        assert!(matches!(e, MeshError::Malformed { line: 10, .. }), "{e:?}");
        // A file cut in the middle of a facet.
        let text = std::str::from_utf8(SHIPPED).unwrap();
        let cut: String = text.lines().take(20).map(|l| format!("{l}\n")).collect();
        assert!(matches!(from_text(&cut), MeshError::Malformed { line: 21, .. }));
        assert_eq!(from_text("solid x\nendsolid x\n"), MeshError::Empty);
    });
}

#[test]
fn non_finite_coordinates() {
    big_stack(|| {
        let e = from_text(&with_line(5, "      vertex NaN 0 0"));
        assert_eq!(e, MeshError::NonFinite { triangle: 0, line: 2 });
        let mut t = tris();
        t[3][1].y = f64::INFINITY;
        assert_eq!(from_tris(&t), MeshError::NonFinite { triangle: 3, line: 0 });
    });
}

#[test]
fn truncated_binary() {
    big_stack(|| {
        let bin = binary_stl(&shipped_facets(), 1.0);
        assert_eq!(bin.len(), 84 + 50 * 524);
        let short = &bin[..bin.len() - 10];
        let e = err_of(M::from_stl(short, &opts()));
        assert_eq!(e, MeshError::Truncated { triangles: 524, expected_bytes: 26284, found_bytes: 26274 });
        assert!(e.to_string().contains("26274"));
        assert!(matches!(err_of(M::from_stl(&bin[..50], &opts())), MeshError::Truncated { .. }));
    });
}

#[test]
fn invalid_options_and_grid_capacity() {
    big_stack(|| {
        for o in [
            MeshOptions { scale: 0.0, ..opts() },
            MeshOptions { weld_tolerance_m: f64::NAN, ..opts() },
            MeshOptions { max_ball_radius_m: -1.0, ..opts() },
            MeshOptions { smooth_angle_rad: 4.0, ..opts() },
        ] {
            let e = err_of(M::from_stl(SHIPPED, &o));
            assert!(matches!(e, MeshError::InvalidOption { .. }), "{e:?}");
        }
        let m = M::from_stl(SHIPPED, &opts()).unwrap();
        let e = MeshWall::<600, 4096, 1000>::from_mesh(m.clone(), &opts()).unwrap_err();
        assert!(matches!(e, MeshError::GridCapacity { what: "triangle references", capacity: 1000, .. }), "{e:?}");
        let e = MeshWall::<600, 4096, 200000>::from_mesh(m, &MeshOptions { cell_size_m: 1e-4, ..opts() }).unwrap_err();
        assert!(matches!(e, MeshError::GridCapacity { what: "cells", capacity: 4096, .. }), "{e:?}");
    });
}
