//! The scenario's triangle-mesh wall (`[jar] mesh_file`): its options checked, the STL read,
//! validated and indexed once per process (a run, a sweep's cases and its seeds share it), and
//! handed to the kernel's world.

use crate::error::LabError;
use crate::scenario::Scenario;
use millstone_kernel::mesh::{EdgeContacts, HistoryCarry, MeshError, MeshOptions, MeshWall, TriMesh, WallMesh, HOST_GRID_CELLS, HOST_GRID_REFS};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

/// Most triangles of a scenario's mesh.
pub const MAX_TRIANGLES: usize = 8192;

/// The lab's mesh wall: ≈ 11 MB, on the heap, shared; the kernel's host grid capacities.
pub type LabMesh = MeshWall<MAX_TRIANGLES, HOST_GRID_CELLS, HOST_GRID_REFS>;

/// How far beyond a ball's radius a scenario's STL mesh is indexed, as a fraction of the radius
/// (the per-ball triangle lists' skin; the neighbour list's default skin). The paper's jar
/// reaches farther: `millstone_kernel::mesh::paper::LIST_REACH`.
const SKIN_FRACTION: f64 = 0.2;

fn invalid(file: &Path, key: &str, value: impl std::fmt::Display, expected: &str) -> LabError {
    LabError::Invalid { file: file.to_path_buf(), key: key.to_string(), value: value.to_string(), expected: expected.to_string() }
}

/// The paper's jar (Table 1's faceting and contact rules): one definition in the kernel, shared
/// with the bridge (`millstone_kernel::mesh::paper`).
pub use millstone_kernel::mesh::paper::{FACETS as PAPER_FACETS, MAX_ANGLE_RAD as PAPER_MAX_ANGLE_RAD, SMOOTH_ANGLE_DEG as PAPER_SMOOTH_ANGLE_DEG, facets_for_criteria};

/// Whether the scenario's jar is a triangle mesh (a file or the paper's faceting).
pub fn is_mesh(s: &Scenario) -> bool {
    s.jar.mesh_file.is_some() || s.jar.shape.as_deref() == Some("paper")
}

/// Facets per semicircle of the paper's jar (`[jar] facets_per_semicircle`, default [`PAPER_FACETS`]).
pub fn paper_facets(s: &Scenario) -> usize {
    s.jar.facets_per_semicircle.unwrap_or(PAPER_FACETS)
}

/// The stadium the fill lattice is placed in: the scenario's, or for the paper's jar the
/// stadium inside its facets (end radius R cos(π/2n), the facets' distance from the arc's
/// centre), so that no ball starts in a chord's sagitta.
pub fn fill_stadium(s: &Scenario) -> millstone_kernel::Stadium {
    if s.jar.shape.as_deref() == Some("paper") { millstone_kernel::mesh::paper::fill_stadium(&s.stadium(), paper_facets(s)) } else { s.stadium() }
}

/// Checks the `[jar]` mesh keys (the file itself is read when the world is built).
pub fn validate(s: &Scenario, file: &Path) -> Result<(), LabError> {
    let j = &s.jar;
    match j.shape.as_deref() {
        None | Some("analytic") => {
            if let Some(n) = j.facets_per_semicircle {
                return Err(invalid(file, "jar.facets_per_semicircle", n, "only with `jar.shape = \"paper\"`"));
            }
        }
        Some("paper") => {
            if j.mesh_file.is_some() {
                return Err(invalid(file, "jar.shape", "\"paper\"", "not with `jar.mesh_file` (the paper's jar is built from [jar]'s stadium; give one of the two)"));
            }
            if let Some(n) = j.facets_per_semicircle {
                if !(3..=256).contains(&n) {
                    return Err(invalid(file, "jar.facets_per_semicircle", n, "in 3..=256 (Table 1's criteria give 12; the band they leave open is 12-24)"));
                }
            }
            if j.mesh_scale.is_some() {
                return Err(invalid(file, "jar.mesh_scale", "given", "only with `jar.mesh_file` (the paper's jar is built in metres)"));
            }
        }
        Some(other) => return Err(invalid(file, "jar.shape", format!("\"{other}\""), "\"analytic\" (the stadium's exact walls) or \"paper\" (the stadium faceted as the paper's Table 1)")),
    }
    if !is_mesh(s) {
        for (key, given) in [
            ("jar.mesh_scale", j.mesh_scale.is_some()),
            ("jar.mesh_history", j.mesh_history.is_some()),
            ("jar.mesh_smooth_angle_deg", j.mesh_smooth_angle_deg.is_some()),
            ("jar.mesh_edges", j.mesh_edges.is_some()),
        ] {
            if given {
                return Err(invalid(file, key, "given", "only with `jar.mesh_file` or `jar.shape = \"paper\"`"));
            }
        }
        return Ok(());
    }
    if let Some(v) = j.mesh_scale {
        if !(v.is_finite() && v > 0.0) {
            return Err(invalid(file, "jar.mesh_scale", v, "finite and > 0 (metres per file unit)"));
        }
    }
    if let Some(a) = j.mesh_smooth_angle_deg {
        if !(a.is_finite() && (0.0..180.0).contains(&a)) {
            return Err(invalid(file, "jar.mesh_smooth_angle_deg", a, "in [0, 180)"));
        }
    }
    carry(s, file)?;
    edges(s, file)?;
    Ok(())
}

fn edges(s: &Scenario, file: &Path) -> Result<EdgeContacts, LabError> {
    match s.jar.mesh_edges.as_deref() {
        None | Some("nearest") => Ok(EdgeContacts::Nearest),
        Some("liggghts") => Ok(EdgeContacts::Liggghts),
        Some(other) => Err(invalid(file, "jar.mesh_edges", format!("\"{other}\""), "\"nearest\" (nearest points only) or \"liggghts\" (LIGGGHTS' active edges and vertices)")),
    }
}

fn carry(s: &Scenario, file: &Path) -> Result<HistoryCarry, LabError> {
    match s.jar.mesh_history.as_deref() {
        None | Some("carry") => Ok(HistoryCarry::WithinPatch),
        Some("reset") => Ok(HistoryCarry::PerTriangle),
        Some(other) => Err(invalid(file, "jar.mesh_history", format!("\"{other}\""), "\"carry\" (across a smooth patch) or \"reset\" (per triangle)")),
    }
}

/// The mesh options of a scenario (its keys checked by [`validate`]).
pub fn options(s: &Scenario) -> MeshOptions {
    let paper = s.jar.shape.as_deref() == Some("paper");
    let d = s.balls.diameter_m;
    let mut o = MeshOptions::new(if paper { millstone_kernel::mesh::paper::reach(d) } else { 0.5 * d * (1.0 + SKIN_FRACTION) });
    o.scale = s.jar.mesh_scale.unwrap_or(1.0);
    let paper_default = if paper { Some(PAPER_SMOOTH_ANGLE_DEG) } else { None };
    if let Some(a) = s.jar.mesh_smooth_angle_deg.or(paper_default) {
        o.smooth_angle_rad = a.to_radians();
    }
    if s.jar.mesh_edges.as_deref() == Some("liggghts") {
        o.edge_contacts = EdgeContacts::Liggghts;
    }
    o
}

type Key = (PathBuf, u64, u64, u64, EdgeContacts);

/// Most bytes of an STL file: a binary one of [`MAX_TRIANGLES`] is 410 kB, an ASCII one a few
/// MB; anything far larger (or a device, a pipe) is not a jar's mesh.
pub const MAX_STL_BYTES: u64 = 64 << 20;

/// The bytes of a regular file of at most [`MAX_STL_BYTES`].
fn read_stl(path: &Path) -> std::io::Result<Vec<u8>> {
    let m = std::fs::metadata(path)?;
    if !m.is_file() {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a regular file"));
    }
    if m.len() > MAX_STL_BYTES {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, format!("{} bytes, at most {MAX_STL_BYTES}", m.len())));
    }
    std::fs::read(path)
}

/// The scenario's mesh wall and history option, or `None` for the analytic stadium. Read once
/// per (file, scale, smooth angle, reach, edge rule) and kept for the process; errors name the scenario
/// file, the key and the mesh's own complaint (triangle, STL line).
pub fn load(s: &Scenario, file: &Path) -> Result<Option<(&'static dyn WallMesh, HistoryCarry)>, LabError> {
    if !is_mesh(s) {
        return Ok(None);
    }
    let carry = carry(s, file)?;
    edges(s, file)?;
    let o = options(s);
    // The paper's jar is keyed by its stadium and facet count (no file).
    let path = match &s.jar.mesh_file {
        Some(p) => p.clone(),
        None => {
            let st = s.stadium();
            PathBuf::from(format!(
                "<paper jar: {} facets per semicircle, stadium {:?} {:?} {:?}>",
                paper_facets(s),
                st.straight_length_m.to_bits(),
                st.end_radius_m.to_bits(),
                st.depth_m.to_bits()
            ))
        }
    };
    let path = &path;
    let key: Key = (path.clone(), o.scale.to_bits(), o.smooth_angle_rad.to_bits(), o.max_ball_radius_m.to_bits(), o.edge_contacts);
    static CACHE: OnceLock<Mutex<HashMap<Key, &'static LabMesh>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    let value = || format!("\"{}\"", path.display());
    let found = cache.lock().unwrap().get(&key).copied();
    let mesh: &'static LabMesh = match found {
        Some(m) => m,
        None => {
            let tri = if s.jar.mesh_file.is_some() {
                let bytes = read_stl(path).map_err(|e| invalid(file, "jar.mesh_file", value(), &format!("a readable STL file ({e})")))?;
                let bad = |e: MeshError| invalid(file, "jar.mesh_file", value(), &format!("a closed, consistently oriented STL mesh with normals into the jar: {e}"));
                TriMesh::<MAX_TRIANGLES>::from_stl(&bytes, &o).map_err(bad)?
            } else {
                let n = paper_facets(s);
                millstone_kernel::mesh::stadium::<MAX_TRIANGLES>(&s.stadium(), n, &o)
                    .map_err(|e| invalid(file, "jar.facets_per_semicircle", n, &format!("a stadium mesh the lab's mesh wall holds: {e}")))?
            };
            let mesh_key = if s.jar.mesh_file.is_some() { "jar.mesh_file" } else { "jar.shape" };
            let bad = |e: MeshError| invalid(file, mesh_key, value(), &format!("a closed, consistently oriented STL mesh with normals into the jar: {e}"));
            // The stadium of `[jar]` still gives the fill lattice, the maps and the fill volume:
            // the mesh must be that jar in that frame (a file in millimetres read as metres,
            // or a jar with its faces at z = 0 and depth, is caught here).
            let (lo, hi) = tri.bounds();
            let st = s.stadium();
            let (hx, hy, hz) = (0.5 * st.straight_length_m + st.end_radius_m, st.end_radius_m, 0.5 * st.depth_m);
            let tol = 0.05 * hx.max(hy).max(hz);
            let off = [lo.x + hx, lo.y + hy, lo.z + hz, hi.x - hx, hi.y - hy, hi.z - hz].iter().fold(0.0f64, |a, d| a.max(d.abs()));
            if !(off <= tol) {
                return Err(invalid(
                    file,
                    "jar.mesh_file",
                    value(),
                    &format!(
                        "a mesh of the [jar] stadium in its frame (centre at the origin, x along the straight walls, faces at z = ±depth/2): its bounds are ({:.4}, {:.4}, {:.4})..({:.4}, {:.4}, {:.4}) m with jar.mesh_scale = {}, the stadium's ±({hx:.4}, {hy:.4}, {hz:.4}) m (tolerance {tol:.4} m)",
                        lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, o.scale
                    ),
                ));
            }
            let m: &'static LabMesh = Box::leak(Box::new(MeshWall::from_mesh(tri, &o).map_err(bad)?));
            cache.lock().unwrap().insert(key, m);
            m
        }
    };
    let r = 0.5 * s.balls.diameter_m;
    mesh.check_ball(r)
        .map_err(|e| invalid(file, "balls.diameter_m", s.balls.diameter_m, &format!("balls that fit the jar's mesh {}: {e}", value())))?;
    Ok(Some((mesh, carry)))
}

/// The paper's jar of a scenario (`[jar] shape = "paper"`) as ASCII STL, every coordinate in
/// the shortest decimal that reads back to the same f64: the file is the in-memory jar bit for
/// bit (`millstone jar-stl`). Refused for other jars: an analytic stadium has no facets, and a
/// mesh file is a file already.
pub fn paper_jar_stl(s: &Scenario, file: &Path) -> Result<String, LabError> {
    if s.jar.shape.as_deref() != Some("paper") {
        return Err(invalid(
            file,
            "jar.shape",
            s.jar.shape.as_deref().map(|x| format!("\"{x}\"")).unwrap_or_else(|| "absent".into()),
            "\"paper\" (only the paper's jar is built from facets; give facets_per_semicircle for another count)",
        ));
    }
    let o = options(s);
    let n = paper_facets(s);
    let tri = millstone_kernel::mesh::stadium::<MAX_TRIANGLES>(&s.stadium(), n, &o)
        .map_err(|e| invalid(file, "jar.facets_per_semicircle", n, &format!("a stadium mesh the lab's mesh wall holds: {e}")))?;
    use std::fmt::Write as _;
    let mut out = format!("solid paper_jar_{n}\n");
    for t in 0..tri.len() {
        let nrm = tri.normal(t);
        let _ = writeln!(out, "  facet normal {:e} {:e} {:e}\n    outer loop", nrm.x, nrm.y, nrm.z);
        for v in tri.triangle(t) {
            let _ = writeln!(out, "      vertex {:e} {:e} {:e}", v.x, v.y, v.z);
        }
        out.push_str("    endloop\n  endfacet\n");
    }
    let _ = writeln!(out, "endsolid paper_jar_{n}");
    Ok(out)
}
