//! The scenario's triangle-mesh wall (`[jar] mesh_file`): its options checked, the STL read,
//! validated and indexed once per process (a run, a sweep's cases and its seeds share it), and
//! handed to the kernel's world.

use crate::error::LabError;
use crate::scenario::Scenario;
use millstone_kernel::mesh::{EdgeContacts, HistoryCarry, MeshError, MeshOptions, MeshWall, TriMesh, WallMesh};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

/// Most triangles of a scenario's mesh.
pub const MAX_TRIANGLES: usize = 8192;
/// The mesh grid: most cells, most triangle references.
pub const GRID_CELLS: usize = 1 << 16;
pub const GRID_REFS: usize = 1 << 21;

/// The lab's mesh wall: ≈ 11 MB, on the heap, shared.
pub type LabMesh = MeshWall<MAX_TRIANGLES, GRID_CELLS, GRID_REFS>;

/// The per-ball triangle lists' skin as a fraction of the radius (the grid reaches R (1 + this));
/// the same as the neighbour list's default skin.
const SKIN_FRACTION: f64 = 0.2;

fn invalid(file: &Path, key: &str, value: impl std::fmt::Display, expected: &str) -> LabError {
    LabError::Invalid { file: file.to_path_buf(), key: key.to_string(), value: value.to_string(), expected: expected.to_string() }
}

/// Checks the `[jar]` mesh keys (the file itself is read when the world is built).
pub fn validate(s: &Scenario, file: &Path) -> Result<(), LabError> {
    let j = &s.jar;
    if j.mesh_file.is_none() {
        for (key, given) in [
            ("jar.mesh_scale", j.mesh_scale.is_some()),
            ("jar.mesh_history", j.mesh_history.is_some()),
            ("jar.mesh_smooth_angle_deg", j.mesh_smooth_angle_deg.is_some()),
            ("jar.mesh_edges", j.mesh_edges.is_some()),
        ] {
            if given {
                return Err(invalid(file, key, "given", "only with `jar.mesh_file`"));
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
    let mut o = MeshOptions::new(0.5 * s.balls.diameter_m * (1.0 + SKIN_FRACTION));
    o.scale = s.jar.mesh_scale.unwrap_or(1.0);
    if let Some(a) = s.jar.mesh_smooth_angle_deg {
        o.smooth_angle_rad = a.to_radians();
    }
    if s.jar.mesh_edges.as_deref() == Some("liggghts") {
        o.edge_contacts = EdgeContacts::Liggghts;
    }
    o
}

type Key = (PathBuf, u64, u64, u64, EdgeContacts);

/// The scenario's mesh wall and history option, or `None` for the analytic stadium. Read once
/// per (file, scale, smooth angle, reach, edge rule) and kept for the process; errors name the scenario
/// file, the key and the mesh's own complaint (triangle, STL line).
pub fn load(s: &Scenario, file: &Path) -> Result<Option<(&'static dyn WallMesh, HistoryCarry)>, LabError> {
    let Some(path) = &s.jar.mesh_file else { return Ok(None) };
    let carry = carry(s, file)?;
    edges(s, file)?;
    let o = options(s);
    let key: Key = (path.clone(), o.scale.to_bits(), o.smooth_angle_rad.to_bits(), o.max_ball_radius_m.to_bits(), o.edge_contacts);
    static CACHE: OnceLock<Mutex<HashMap<Key, &'static LabMesh>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    let value = || format!("\"{}\"", path.display());
    let found = cache.lock().unwrap().get(&key).copied();
    let mesh: &'static LabMesh = match found {
        Some(m) => m,
        None => {
            let bytes = std::fs::read(path).map_err(|e| invalid(file, "jar.mesh_file", value(), &format!("a readable STL file ({e})")))?;
            let bad = |e: MeshError| invalid(file, "jar.mesh_file", value(), &format!("a closed, consistently oriented STL mesh with normals into the jar: {e}"));
            let tri = TriMesh::<MAX_TRIANGLES>::from_stl(&bytes, &o).map_err(bad)?;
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
        .map_err(|e| invalid(file, "balls.diameter_m", s.balls.diameter_m, &format!("balls that fit the mesh of `jar.mesh_file` = {}: {e}", value())))?;
    Ok(Some((mesh, carry)))
}
