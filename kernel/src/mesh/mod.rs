//! Walls from triangle meshes: STL reading, a fixed-capacity triangle mesh with its edge table and
//! smooth patches, a uniform grid of the triangles in the jar frame, and ball–triangle contacts with
//! LIGGGHTS-style de-duplication. `no_std`, no heap: every capacity is a const generic and every
//! check runs at construction.
//!
//! Conventions (the same as [`crate::jar::Stadium`]):
//! - coordinates in the jar frame, metres (a file in other units is read with
//!   [`MeshOptions::scale`], metres per file unit);
//! - triangle normals point INTO the jar, toward the balls: the winding (v0, v1, v2) is
//!   counter-clockwise seen from the interior, n = (v1 − v0) × (v2 − v0) / |…|; a closed mesh so
//!   oriented has a negative signed volume Σ v0·(v1 × v2)/6 (the outward convention's volume with a
//!   minus sign);
//! - a contact's `distance` is from the ball centre to the surface, its `normal` a unit vector from
//!   the surface toward the ball centre; the overlap is `radius − distance`.
//!
//! The pieces:
//! - [`stl`]: ASCII and binary STL from `&[u8]`;
//! - [`TriMesh`]: welded vertices, edge table, validation (open, non-manifold, inconsistent or
//!   inverted orientation, degenerate triangles), smooth patches; [`stadium`] generates the jar;
//! - [`index::TriGrid`]: the spatial index;
//! - [`MeshWall`]: mesh + index and the contact query [`MeshWall::contacts`] (module [`contact`]).
//!
//! The mesh does not deform; the world moves the ball centre into the jar frame (p − x_jar) and
//! queries there.

pub mod contact;
pub mod index;
pub mod paper;
pub mod stl;
mod trimesh;

pub use contact::{HistoryCarry, MeshContact, MeshWall, Region};
pub use index::TriGrid;
pub use trimesh::{stadium, TriMesh};

/// A host's mesh-wall grid (the lab's and the bridge's [`MeshWall`]s, on the heap): most cells
/// and most triangle references (4 bytes each: about 8.6 MB with the cells' starts).
pub const HOST_GRID_CELLS: usize = 1 << 16;
/// See [`HOST_GRID_CELLS`].
pub const HOST_GRID_REFS: usize = 1 << 21;

use crate::math::{Vec3, PI};
use core::fmt;

/// What the world needs of a mesh wall, whatever its capacities (implemented by every
/// [`MeshWall`]): the world holds one as `&'static dyn WallMesh` (see `World::set_mesh`), so a
/// world's type does not depend on the mesh's capacities.
pub trait WallMesh: Sync {
    /// [`MeshWall::contacts`].
    fn contacts(&self, centre: Vec3, radius: f64, out: &mut [MeshContact]) -> usize;
    /// [`MeshWall::contacts_among`].
    fn contacts_among(&self, cand: &[u32], centre: Vec3, radius: f64, out: &mut [MeshContact]) -> usize;
    /// [`MeshWall::near_triangles`].
    fn near_triangles(&self, centre: Vec3, reach: f64, out: &mut [u32], lower: &mut [f32]) -> Option<(usize, f64)>;
    /// [`MeshWall::certify`].
    #[allow(clippy::too_many_arguments)]
    fn certify(&self, cand: &[u32], lower: &[f32], moved: f64, rho_max: f64, faces: &[usize], seams: bool, centre: Vec3, radius: f64) -> (f64, [[f64; 4]; contact::WATCHED]);
    /// Triangle t's plane (n_x, n_y, n_z, n·v0), as the query reads it.
    fn plane(&self, t: u32) -> [f64; 4];
    /// The largest ball radius (plus skin) the grid answers for [m].
    fn reach(&self) -> f64;
    /// [`MeshWall::contains_ball`].
    fn contains_ball(&self, p: Vec3, r: f64) -> bool;
    /// [`MeshWall::check_ball`].
    fn check_ball(&self, r: f64) -> Result<(), MeshError>;
}

impl<const T: usize, const G: usize, const R: usize> WallMesh for MeshWall<T, G, R> {
    #[inline]
    fn contacts(&self, centre: Vec3, radius: f64, out: &mut [MeshContact]) -> usize {
        MeshWall::contacts(self, centre, radius, out)
    }
    #[inline]
    fn contacts_among(&self, cand: &[u32], centre: Vec3, radius: f64, out: &mut [MeshContact]) -> usize {
        MeshWall::contacts_among(self, cand, centre, radius, out)
    }
    fn near_triangles(&self, centre: Vec3, reach: f64, out: &mut [u32], lower: &mut [f32]) -> Option<(usize, f64)> {
        MeshWall::near_triangles(self, centre, reach, out, lower)
    }
    fn certify(&self, cand: &[u32], lower: &[f32], moved: f64, rho_max: f64, faces: &[usize], seams: bool, centre: Vec3, radius: f64) -> (f64, [[f64; 4]; contact::WATCHED]) {
        MeshWall::certify(self, cand, lower, moved, rho_max, faces, seams, centre, radius)
    }
    fn plane(&self, t: u32) -> [f64; 4] {
        self.mesh().plane[t as usize]
    }
    fn reach(&self) -> f64 {
        self.grid().reach()
    }
    fn contains_ball(&self, p: Vec3, r: f64) -> bool {
        MeshWall::contains_ball(self, p, r)
    }
    fn check_ball(&self, r: f64) -> Result<(), MeshError> {
        MeshWall::check_ball(self, r)
    }
}

/// How a mesh is read and indexed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshOptions {
    /// Metres per file unit (`mesh_scale`): 1.0 for a file in metres, 1e-3 for millimetres. > 0.
    pub scale: f64,
    /// Vertices closer than this in every coordinate (after scaling) [m] are welded into one;
    /// 0 welds exact matches only. Default 1e-9 m (far below the 1e-6 m an STL written with
    /// six significant digits resolves in a 0.1 m part, far above f64 round-off there).
    pub weld_tolerance_m: f64,
    /// Two triangles joined across an edge belong to one smooth surface patch (one contact, its
    /// history carried across) when the angle between their normals is below this [rad].
    /// Default 20° (a 16-segment semicircle has 11.25° between facets; the stadium's faces meet
    /// its side at 90°). [`MeshOptions::LIGGGHTS_COPLANAR_RAD`] groups only coplanar triangles,
    /// as LIGGGHTS does: each facet of a curved wall is then its own patch and a ball in a
    /// concave crease has two face contacts, as in LIGGGHTS (which also keeps the edge contact
    /// of the crease's owning triangle beside a face contact of its neighbour: that is
    /// [`EdgeContacts::Liggghts`]).
    pub smooth_angle_rad: f64,
    /// The largest ball radius the grid must answer for [m] (its reach). Queries with a larger
    /// radius are refused by [`MeshWall::check_ball`]; the query itself does not check.
    pub max_ball_radius_m: f64,
    /// Grid cell edge [m]; 0 chooses the smallest cube edge whose cells fit the grid capacity.
    pub cell_size_m: f64,
    /// Which edge and vertex contacts count beside the face contacts (`mesh_edges`).
    pub edge_contacts: EdgeContacts,
}

/// Which edge and vertex contacts a ball has with a mesh, beside its face contacts (module
/// [`contact`], step 2 of the de-duplication).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum EdgeContacts {
    /// The nearest points only: an edge or vertex contact is dropped when a neighbouring
    /// triangle that shares the edge or vertex has a face contact (the ball's nearest point on
    /// the surface there is that face's), and coincident ones are merged. The default.
    #[default]
    Nearest,
    /// LIGGGHTS' rule (`surface_mesh_I.h`, `handleSharedEdge` and `handleCorner`;
    /// `tri_mesh_I.h` skips inactive features): an edge shared by two triangles that are not
    /// coplanar (normals more than the smooth angle apart) is *active* on the one with the
    /// higher index only, an edge shared by coplanar triangles on neither; a vertex is active
    /// on the highest-index triangle around it only, and on none when two of the edges there
    /// are colinear or none of them is active. An edge or vertex contact counts exactly when its
    /// feature is active on its triangle, whatever the neighbours touch: a ball near a concave
    /// crease, touching one facet's face, has a second contact with the crease edge when that
    /// edge belongs to the other facet.
    Liggghts,
}

impl MeshOptions {
    /// LIGGGHTS' coplanarity tolerance: normals with n_a·n_b > 1 − 1e-5 (`EPSILON_CURVATURE` in
    /// its `surface_mesh.h`), an angle of acos(1 − 1e-5) = 4.47e-3 rad = 0.256°.
    pub const LIGGGHTS_COPLANAR_RAD: f64 = 4.472_139_681_777_750_6e-3;

    /// Metres, 1e-9 m welding, 20° smooth patches, automatic cell size.
    pub const fn new(max_ball_radius_m: f64) -> Self {
        MeshOptions {
            scale: 1.0,
            weld_tolerance_m: 1e-9,
            smooth_angle_rad: 20.0 * PI / 180.0,
            max_ball_radius_m,
            cell_size_m: 0.0,
            edge_contacts: EdgeContacts::Nearest,
        }
    }
}

/// Why a mesh was refused. Triangle indices are 0-based in file order; `line` is the 1-based
/// line of the triangle's `facet` in an ASCII file (0 for binary files and generated meshes).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum MeshError {
    /// An option is non-finite or out of range.
    InvalidOption { key: &'static str, value: f64, expected: &'static str },
    /// The file holds more triangles than the capacity `T`.
    TooManyTriangles { capacity: usize },
    /// No triangles.
    Empty,
    /// An ASCII file does not follow the STL grammar at this line.
    Malformed { line: usize, expected: &'static str },
    /// A binary file is shorter than its header says: 84 + 50 × count bytes.
    Truncated { triangles: usize, expected_bytes: usize, found_bytes: usize },
    /// A coordinate or normal is not a finite number.
    NonFinite { triangle: usize, line: usize },
    /// A triangle has (nearly) zero area, or two of its vertices were welded into one.
    Degenerate { triangle: usize, line: usize },
    /// The facet normal written in the file points against the winding's normal.
    NormalAgainstWinding { triangle: usize, line: usize },
    /// An edge (k: v_k → v_(k+1)) is used by one triangle only: the mesh is not closed.
    OpenEdge { triangle: usize, edge: usize, line: usize },
    /// An edge is used by more than two triangles.
    NonManifoldEdge { triangle: usize, edge: usize, uses: usize, line: usize },
    /// Two triangles traverse their shared edge in the same direction: their windings disagree.
    InconsistentOrientation { triangle: usize, neighbour: usize, edge: usize, line: usize },
    /// The normals point out of the enclosed volume: the signed volume with inward normals,
    /// −Σ v0·(v1 × v2)/6, which is the enclosed volume for a good mesh, is ≤ 0. Reverse the
    /// winding of every triangle.
    InvertedNormals { signed_volume_m3: f64 },
    /// The grid needs more cells or triangle references than its capacity.
    GridCapacity { what: &'static str, needed: usize, capacity: usize },
    /// A ball radius larger than the grid's reach ([`MeshOptions::max_ball_radius_m`]).
    BallBeyondReach { radius: f64, reach: f64 },
    /// A ball larger than the largest sphere inside the mesh.
    BallDoesNotFit { radius: f64, inscribed_radius: f64 },
    /// A ball larger than the radius of curvature of a concave crease inside a smooth patch:
    /// it could touch the patch at two places, and a patch has one contact.
    BallTooLargeForPatch { radius: f64, curvature_radius: f64, triangle: usize, edge: usize },
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at = |f: &mut fmt::Formatter<'_>, triangle: usize, line: usize| -> fmt::Result {
            if line > 0 { write!(f, "triangle {triangle} (line {line})") } else { write!(f, "triangle {triangle}") }
        };
        match *self {
            MeshError::InvalidOption { key, value, expected } => {
                write!(f, "mesh option {key} = {value}: expected {expected}")
            }
            MeshError::TooManyTriangles { capacity } => {
                write!(f, "the mesh has more than {capacity} triangles (the capacity)")
            }
            MeshError::Empty => write!(f, "the mesh has no triangles"),
            MeshError::Malformed { line, expected } => {
                write!(f, "malformed ASCII STL at line {line}: expected {expected}")
            }
            MeshError::Truncated { triangles, expected_bytes, found_bytes } => write!(
                f,
                "truncated binary STL: header says {triangles} triangles ({expected_bytes} bytes), file has {found_bytes} bytes"
            ),
            MeshError::NonFinite { triangle, line } => {
                at(f, triangle, line)?;
                write!(f, " has a non-finite coordinate or normal")
            }
            MeshError::Degenerate { triangle, line } => {
                at(f, triangle, line)?;
                write!(f, " is degenerate (zero area, or two vertices welded into one)")
            }
            MeshError::NormalAgainstWinding { triangle, line } => {
                at(f, triangle, line)?;
                write!(f, ": the facet normal in the file points against the vertex winding")
            }
            MeshError::OpenEdge { triangle, edge, line } => {
                at(f, triangle, line)?;
                write!(f, ", edge {edge}: used by one triangle only, the mesh is open")
            }
            MeshError::NonManifoldEdge { triangle, edge, uses, line } => {
                at(f, triangle, line)?;
                write!(f, ", edge {edge}: used by {uses} triangles, the mesh is non-manifold")
            }
            MeshError::InconsistentOrientation { triangle, neighbour, edge, line } => {
                at(f, triangle, line)?;
                write!(
                    f,
                    ", edge {edge}: traversed in the same direction by triangle {neighbour}, the windings are inconsistent"
                )
            }
            MeshError::InvertedNormals { signed_volume_m3 } => write!(
                f,
                "the normals point out of the jar (signed volume {signed_volume_m3:.4e} m³ with inward normals, must be > 0): reverse every triangle's winding"
            ),
            MeshError::GridCapacity { what, needed, capacity } => {
                write!(f, "mesh grid: {needed} {what} needed, capacity {capacity}")
            }
            MeshError::BallBeyondReach { radius, reach } => write!(
                f,
                "ball radius {radius} m exceeds the mesh grid's reach {reach:.6} m (max_ball_radius_m)"
            ),
            MeshError::BallDoesNotFit { radius, inscribed_radius } => write!(
                f,
                "a ball of radius {radius} m does not fit the mesh: its largest inscribed sphere has radius {inscribed_radius:.6} m"
            ),
            MeshError::BallTooLargeForPatch { radius, curvature_radius, triangle, edge } => write!(
                f,
                "a ball of radius {radius} m is larger than the concave radius of curvature {curvature_radius} m at triangle {triangle}, edge {edge} of a smooth patch"
            ),
        }
    }
}

impl core::error::Error for MeshError {}
