//! The fixed-capacity triangle mesh: storage, welding, edge table, validation, smooth patches,
//! and the stadium generator.

use super::stl::{self, Facet};
use super::{MeshError, MeshOptions};
use crate::jar::Stadium;
use crate::math::{cos, sin, sqrt, Vec3, PI};

/// Marks "no triangle" in the edge table (never stored in a valid mesh).
pub(crate) const NONE: u32 = u32::MAX;

/// A closed, consistently oriented triangle mesh of at most `T` triangles, normals into the jar.
///
/// Per triangle t (0-based, file order): vertices `v[t]`, unit inward normal `n[t]` and plane
/// offset `n[t]·v[t][0]`, welded vertex ids, the triangle across each edge k (v_k → v_(k+1)), and
/// its smooth patch. Memory: about 300 bytes per triangle of capacity.
#[derive(Clone, Debug)]
pub struct TriMesh<const T: usize> {
    pub(crate) len: usize,
    pub(crate) v: [[Vec3; 3]; T],
    pub(crate) n: [Vec3; T],
    pub(crate) offset: [f64; T],
    /// (n_x, n_y, n_z, n·v0) packed: the exact plane test of a query reads one 32-byte entry.
    pub(crate) plane: [[f64; 4]; T],
    /// The plane and the three edge planes in f32, one 64-byte line per triangle (33 KB for
    /// 524 triangles, cache-resident): the query's conservative first rejection, with
    /// [`TriMesh::f32_margin`] added to every bound.
    pub(crate) hot: [[f32; 16]; T],
    /// Bound on the f32 rounding of a plane distance [m]: 1e-6 of the mesh's bounding-box
    /// diagonal plus its largest coordinate (f32 ε = 6e-8; a dot product and a subtraction of
    /// terms ≤ that size round by < 4 ε of it).
    pub(crate) f32_margin: f64,
    /// Per edge k: the in-plane outward unit normal m_k = (v_(k+1) − v_k) × n / |…| and its
    /// offset m_k·v_k. s_k = m_k·c − offset is the distance of c's projection beyond edge k's
    /// line: s_k > r for some k rejects the triangle; s_k ≤ 0 for all k is the face region.
    pub(crate) edge_planes: [[[f64; 4]; 3]; T],
    pub(crate) vid: [[u32; 3]; T],
    pub(crate) nbr: [[u32; 3]; T],
    pub(crate) patch: [u32; T],
    /// LIGGGHTS' feature activity ([`super::EdgeContacts::Liggghts`]): bit k, edge k active on
    /// this triangle; bit 3 + k, vertex k active.
    pub(crate) active: [u8; T],
    /// Bit k: edge k is a seam inside a flat face, the neighbour across it of the same patch
    /// with the same plane, bit for bit (its face contact has the same distance and normal):
    /// a certificate of a face contact may cross it ([`super::MeshWall::certify`]).
    pub(crate) flat_seam: [u8; T],
    pub(crate) line: [u32; T],
    pub(crate) n_vertices: usize,
    pub(crate) n_patches: usize,
    pub(crate) bbox: (Vec3, Vec3),
    pub(crate) signed_volume: f64,
    /// Smallest concave radius of curvature inside a patch [m], with its triangle and edge.
    pub(crate) concave_radius: (f64, usize, usize),
}

impl<const T: usize> TriMesh<T> {
    const CAPACITY_OK: () = assert!(T > 0 && T < (u32::MAX / 4) as usize, "TriMesh capacity T must be in 1..2^30");

    fn empty() -> Self {
        let () = Self::CAPACITY_OK;
        TriMesh {
            len: 0,
            v: [[Vec3::ZERO; 3]; T],
            n: [Vec3::ZERO; T],
            offset: [0.0; T],
            plane: [[0.0; 4]; T],
            hot: [[0.0; 16]; T],
            f32_margin: 0.0,
            edge_planes: [[[0.0; 4]; 3]; T],
            vid: [[0; 3]; T],
            nbr: [[NONE; 3]; T],
            patch: [0; T],
            active: [0; T],
            flat_seam: [0; T],
            line: [0; T],
            n_vertices: 0,
            n_patches: 0,
            bbox: (Vec3::ZERO, Vec3::ZERO),
            signed_volume: 0.0,
            concave_radius: (f64::INFINITY, 0, 0),
        }
    }

    /// Reads an ASCII or binary STL (see [`stl`]) and validates it ([`TriMesh::from_triangles`]).
    pub fn from_stl(bytes: &[u8], opts: &MeshOptions) -> Result<Self, MeshError> {
        validate_options(opts)?;
        let mut m = Self::empty();
        stl::read(bytes, opts.scale, &mut |i, f: Facet| m.push(i, f))?;
        m.finish(opts)?;
        Ok(m)
    }

    /// Builds a mesh from triangles given in metres (jar frame), winding counter-clockwise seen
    /// from the interior. `opts.scale` is not applied.
    pub fn from_triangles(tris: &[[Vec3; 3]], opts: &MeshOptions) -> Result<Self, MeshError> {
        validate_options(opts)?;
        let mut m = Self::empty();
        for (i, t) in tris.iter().enumerate() {
            m.push(i, Facet { vertices: *t, normal: Vec3::ZERO, line: 0 })?;
        }
        m.finish(opts)?;
        Ok(m)
    }

    /// Appends one facet: capacity, finiteness, area and the file normal against the winding.
    fn push(&mut self, i: usize, f: Facet) -> Result<(), MeshError> {
        if self.len >= T {
            return Err(MeshError::TooManyTriangles { capacity: T });
        }
        let line = f.line;
        let [a, b, c] = f.vertices;
        if !(a.is_finite() && b.is_finite() && c.is_finite() && f.normal.is_finite()) {
            return Err(MeshError::NonFinite { triangle: i, line });
        }
        let cross = (b - a).cross(c - a);
        let max_edge2 = (b - a).norm2().max((c - b).norm2()).max((a - c).norm2());
        // NOTE: |(b−a)×(c−a)| = 2·area = |e1||e2| sin θ; below 1e-10 of the longest edge squared
        // the smallest angle is below ~1e-10 rad and the normal is round-off: degenerate.
        let area2 = cross.norm();
        if !(area2 > 1e-10 * max_edge2) {
            return Err(MeshError::Degenerate { triangle: i, line });
        }
        // Component-wise division: a normal along an axis comes out exactly ±1 (flat faces exact).
        let n = Vec3::new(cross.x / area2, cross.y / area2, cross.z / area2);
        // A zero file normal means "compute it" (common); otherwise it must agree in sense.
        if f.normal.dot(n) < 0.0 {
            return Err(MeshError::NormalAgainstWinding { triangle: i, line });
        }
        self.v[i] = f.vertices;
        self.n[i] = n;
        self.offset[i] = n.dot(a);
        self.plane[i] = [n.x, n.y, n.z, n.dot(a)];
        for k in 0..3 {
            let (p, q) = (f.vertices[k], f.vertices[(k + 1) % 3]);
            let m = (q - p).cross(n);
            let m = m * (1.0 / m.norm());
            self.edge_planes[i][k] = [m.x, m.y, m.z, m.dot(p)];
        }
        self.line[i] = line as u32;
        self.len += 1;
        Ok(())
    }

    fn err_line(&self, t: usize) -> usize {
        self.line[t] as usize
    }

    /// Welds, builds the edge table, checks closure and orientation, groups patches.
    fn finish(&mut self, opts: &MeshOptions) -> Result<(), MeshError> {
        let len = self.len;
        if len == 0 {
            return Err(MeshError::Empty);
        }
        // Scratch: one entry per corner (3 T u32 on the stack).
        let mut order = [[0u32; 3]; T];
        let corners = &mut order.as_flattened_mut()[..3 * len];
        self.weld(corners, opts.weld_tolerance_m);
        for t in 0..len {
            let [a, b, c] = self.vid[t];
            if a == b || b == c || c == a {
                return Err(MeshError::Degenerate { triangle: t, line: self.err_line(t) });
            }
        }
        self.edges(corners)?;
        // Signed volume (divergence theorem): V = Σ v0·(v1 × v2)/6, positive for outward normals.
        let mut vol = 0.0;
        let (mut lo, mut hi) = (self.v[0][0], self.v[0][0]);
        for t in 0..len {
            let [a, b, c] = self.v[t];
            vol += a.dot(b.cross(c)) / 6.0;
            for p in [a, b, c] {
                lo = Vec3::new(lo.x.min(p.x), lo.y.min(p.y), lo.z.min(p.z));
                hi = Vec3::new(hi.x.max(p.x), hi.y.max(p.y), hi.z.max(p.z));
            }
        }
        self.signed_volume = vol;
        self.bbox = (lo, hi);
        let big = [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        self.f32_margin = 1e-6 * ((hi - lo).norm() + big);
        for t in 0..len {
            let mut h = [0.0f32; 16];
            for j in 0..4 {
                h[j] = self.plane[t][j] as f32;
            }
            for k in 0..3 {
                for j in 0..4 {
                    h[4 + 4 * k + j] = self.edge_planes[t][k][j] as f32;
                }
            }
            self.hot[t] = h;
        }
        if !(vol < 0.0) {
            return Err(MeshError::InvertedNormals { signed_volume_m3: -vol });
        }
        self.features(corners, cos(opts.smooth_angle_rad));
        self.patches(corners, cos(opts.smooth_angle_rad));
        for t in 0..len {
            let bits = |u: usize| self.plane[u].map(f64::to_bits);
            self.flat_seam[t] = (0..3).fold(0u8, |mask, k| {
                let u = self.nbr[t][k] as usize;
                mask | (((self.patch[u] == self.patch[t] && bits(u) == bits(t)) as u8) << k)
            });
        }
        Ok(())
    }

    /// LIGGGHTS' feature activity (`surface_mesh_I.h`: `handleSharedEdge`, `handleCorner`),
    /// with our smooth angle as its coplanarity (`curvature`) tolerance: the edge between t and
    /// its neighbour u is active on max(t, u) when n_t·n_u < cos(smooth angle), on neither
    /// otherwise; vertex k of t is active when t is the highest index around it, some edge of
    /// those triangles at the vertex is active, and no two of those edges (to different far
    /// ends) are colinear (|ê_a·ê_b| > cos(smooth angle)). Construction only.
    fn features(&mut self, corners: &mut [u32], cos_smooth: f64) {
        let len = self.len;
        for t in 0..len {
            let mut bits = 0u8;
            for k in 0..3 {
                let u = self.nbr[t][k] as usize;
                if self.n[t].dot(self.n[u]) < cos_smooth && t > u {
                    bits |= 1 << k;
                }
            }
            self.active[t] = bits;
        }
        let vid = |c: u32, m: &Self| m.vid[c as usize / 3][c as usize % 3];
        self.sort_corners_by_vertex(corners);
        let mut start = 0;
        while start < corners.len() {
            let id = vid(corners[start], self);
            let end = start + corners[start..].iter().take_while(|&&c| vid(c, self) == id).count();
            let fan = &corners[start..end];
            // The corner with the highest triangle index; any active edge at the vertex (edge
            // j leaves vertex j, edge j + 2 arrives at it); colinear edges to different ends.
            let top = fan.iter().copied().max().unwrap_or(0);
            let any_edge = fan.iter().any(|&c| {
                let (u, j) = (c as usize / 3, c as usize % 3);
                self.active[u] & (1 << j | 1 << ((j + 2) % 3)) != 0
            });
            let mut colinear = false;
            for (a, &ca) in fan.iter().enumerate() {
                for &cb in &fan[a..] {
                    for ea in [1, 2] {
                        for eb in [1, 2] {
                            let (ua, ja) = (ca as usize / 3, ca as usize % 3);
                            let (ub, jb) = (cb as usize / 3, cb as usize % 3);
                            let (fa, fb) = ((ja + ea) % 3, (jb + eb) % 3);
                            if self.vid[ua][fa] == self.vid[ub][fb] {
                                continue;
                            }
                            let p = self.v[ua][ja];
                            let (da, db) = (self.v[ua][fa] - p, self.v[ub][fb] - p);
                            let c = da.dot(db) / (da.norm() * db.norm());
                            colinear |= c.abs() > cos_smooth;
                        }
                    }
                }
            }
            if any_edge && !colinear {
                let (t, j) = (top as usize / 3, top as usize % 3);
                self.active[t] |= 1 << (3 + j);
            }
            start = end;
        }
    }

    /// Vertex welding: corners sorted by x; each takes the id of an earlier corner (in that order)
    /// within `tol` in every coordinate, else a new id. O(n log n + n k), k the corners within
    /// tol in x.
    fn weld(&mut self, corners: &mut [u32], tol: f64) {
        let len = self.len;
        for (i, c) in corners.iter_mut().enumerate() {
            *c = i as u32;
        }
        let pos = |v: &[[Vec3; 3]; T], c: u32| v[c as usize / 3][c as usize % 3];
        corners.sort_unstable_by(|&a, &b| pos(&self.v, a).x.total_cmp(&pos(&self.v, b).x).then(a.cmp(&b)));
        let mut next = 0u32;
        for k in 0..3 * len {
            let p = pos(&self.v, corners[k]);
            let mut id = NONE;
            let mut j = k;
            while j > 0 {
                j -= 1;
                let q = pos(&self.v, corners[j]);
                if p.x - q.x > tol {
                    break;
                }
                if (p.y - q.y).abs() <= tol && (p.z - q.z).abs() <= tol {
                    id = self.vid[corners[j] as usize / 3][corners[j] as usize % 3];
                    break;
                }
            }
            if id == NONE {
                id = next;
                next += 1;
            }
            let c = corners[k] as usize;
            self.vid[c / 3][c % 3] = id;
        }
        self.n_vertices = next as usize;
    }

    /// Edge table: for edge k of t (ids a → b), the triangles using {a, b}. A closed, consistently
    /// oriented 2-manifold has exactly one other, traversing b → a.
    fn edges(&mut self, corners: &mut [u32]) -> Result<(), MeshError> {
        let len = self.len;
        let vid = |c: u32, m: &Self| m.vid[c as usize / 3][c as usize % 3];
        self.sort_corners_by_vertex(corners);
        for t in 0..len {
            for k in 0..3 {
                let a = self.vid[t][k];
                let b = self.vid[t][(k + 1) % 3];
                let start = corners.partition_point(|&c| vid(c, self) < a);
                let (mut uses, mut other, mut same) = (1usize, NONE, NONE);
                for &c in &corners[start..] {
                    if vid(c, self) != a {
                        break;
                    }
                    let (u, j) = (c as usize / 3, c as usize % 3);
                    if u == t {
                        continue;
                    }
                    if self.vid[u][(j + 2) % 3] == b {
                        uses += 1;
                        other = u as u32;
                    } else if self.vid[u][(j + 1) % 3] == b {
                        uses += 1;
                        same = u as u32;
                    }
                }
                let line = self.err_line(t);
                if uses == 1 {
                    return Err(MeshError::OpenEdge { triangle: t, edge: k, line });
                }
                if uses > 2 {
                    return Err(MeshError::NonManifoldEdge { triangle: t, edge: k, uses, line });
                }
                if same != NONE {
                    return Err(MeshError::InconsistentOrientation { triangle: t, neighbour: same as usize, edge: k, line });
                }
                self.nbr[t][k] = other;
            }
        }
        Ok(())
    }

    /// Corners (3 t + k) sorted by their welded vertex id, then by corner: the corners of one
    /// vertex are one run.
    fn sort_corners_by_vertex(&self, corners: &mut [u32]) {
        let vid = |c: u32| self.vid[c as usize / 3][c as usize % 3];
        corners.sort_unstable_by(|&x, &y| vid(x).cmp(&vid(y)).then(x.cmp(&y)));
    }

    /// Smooth patches: connected components of the graph whose edges join triangles across a
    /// mesh edge with n_t·n_u ≥ cos(smooth angle). Also the smallest concave radius of
    /// curvature inside a patch: at an edge of length ℓ with normals θ apart, triangle heights
    /// h_t = 2 A_t/ℓ, ρ = min(h_t, h_u) / (2 sin(θ/2)) (exact for a regular polygonal
    /// approximation of a cylinder: chord c = 2 ρ sin(θ/2)); concave means the neighbour bends
    /// toward the interior, n_t·(w − v) > 0 for its far vertex w.
    fn patches(&mut self, stack: &mut [u32], cos_smooth: f64) {
        let len = self.len;
        for p in self.patch[..len].iter_mut() {
            *p = NONE;
        }
        let mut np = 0u32;
        for seed in 0..len {
            if self.patch[seed] != NONE {
                continue;
            }
            self.patch[seed] = np;
            let mut top = 0;
            stack[top] = seed as u32;
            top += 1;
            while top > 0 {
                top -= 1;
                let t = stack[top] as usize;
                for k in 0..3 {
                    let u = self.nbr[t][k] as usize;
                    if self.patch[u] == NONE && self.n[t].dot(self.n[u]) >= cos_smooth {
                        self.patch[u] = np;
                        stack[top] = u as u32;
                        top += 1;
                    }
                }
            }
            np += 1;
        }
        self.n_patches = np as usize;
        let mut best = (f64::INFINITY, 0, 0);
        for t in 0..len {
            for k in 0..3 {
                let u = self.nbr[t][k] as usize;
                if self.patch[u] != self.patch[t] {
                    continue;
                }
                let c = self.n[t].dot(self.n[u]).min(1.0);
                let a = self.v[t][k];
                let b = self.v[t][(k + 1) % 3];
                let j = (0..3).find(|&j| self.vid[u][j] != self.vid[t][k] && self.vid[u][j] != self.vid[t][(k + 1) % 3]).unwrap_or(0);
                let w = self.v[u][j];
                if !(self.n[t].dot(w - a) > 0.0) || c >= 1.0 {
                    continue;
                }
                let ell = (b - a).norm();
                let h_t = (b - a).cross(self.v[t][(k + 2) % 3] - a).norm() / ell;
                let h_u = (b - a).cross(w - a).norm() / ell;
                // sin(θ/2) = sqrt((1 − cos θ)/2)
                let rho = h_t.min(h_u) / (2.0 * sqrt(0.5 * (1.0 - c)));
                if rho < best.0 {
                    best = (rho, t, k);
                }
            }
        }
        self.concave_radius = best;
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Always false for a constructed mesh.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Number of distinct (welded) vertices.
    pub fn vertex_count(&self) -> usize {
        self.n_vertices
    }
    /// Number of smooth patches.
    pub fn patch_count(&self) -> usize {
        self.n_patches
    }
    /// The vertices of triangle t [m].
    pub fn triangle(&self, t: usize) -> [Vec3; 3] {
        self.v[t]
    }
    /// The unit inward normal of triangle t.
    pub fn normal(&self, t: usize) -> Vec3 {
        self.n[t]
    }
    /// The patch of triangle t.
    pub fn patch(&self, t: usize) -> u32 {
        self.patch[t]
    }
    /// The triangle across edge k (v_k → v_(k+1)) of triangle t.
    pub fn neighbour(&self, t: usize, k: usize) -> usize {
        self.nbr[t][k] as usize
    }
    /// Enclosed volume [m³] (positive).
    pub fn volume(&self) -> f64 {
        -self.signed_volume
    }
    /// Axis-aligned bounds (min, max) [m].
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bbox
    }
    /// Smallest concave radius of curvature inside a patch [m] (∞ if none) and where.
    pub fn concave_radius(&self) -> (f64, usize, usize) {
        self.concave_radius
    }
    /// Whether edge k of triangle t is active in LIGGGHTS' sense ([`super::EdgeContacts`]).
    pub fn edge_active(&self, t: usize, k: usize) -> bool {
        self.active[t] & (1 << k) != 0
    }
    /// Whether vertex k of triangle t is active in LIGGGHTS' sense ([`super::EdgeContacts`]).
    pub fn vertex_active(&self, t: usize, k: usize) -> bool {
        self.active[t] & (1 << (3 + k)) != 0
    }
    /// Whether edge k of triangle t is a seam inside a flat face (its neighbour of the same
    /// patch, with the same plane bit for bit).
    pub fn flat_seam(&self, t: usize, k: usize) -> bool {
        self.flat_seam[t] & (1 << k) != 0
    }
    /// Whether triangle t has welded vertex `id`.
    #[inline(always)]
    pub(crate) fn has_vertex(&self, t: usize, id: u32) -> bool {
        let v = self.vid[t];
        v[0] == id || v[1] == id || v[2] == id
    }
}

fn validate_options(o: &MeshOptions) -> Result<(), MeshError> {
    let checks: [(&'static str, f64, bool, &'static str); 5] = [
        ("scale", o.scale, o.scale > 0.0, "finite and > 0 (metres per file unit)"),
        ("weld_tolerance_m", o.weld_tolerance_m, o.weld_tolerance_m >= 0.0, "finite and >= 0"),
        ("smooth_angle_rad", o.smooth_angle_rad, (0.0..PI).contains(&o.smooth_angle_rad), "in [0, pi)"),
        ("max_ball_radius_m", o.max_ball_radius_m, o.max_ball_radius_m > 0.0, "finite and > 0"),
        ("cell_size_m", o.cell_size_m, o.cell_size_m >= 0.0, "finite and >= 0 (0: automatic)"),
    ];
    for (key, value, ok, expected) in checks {
        if !(value.is_finite() && ok) {
            return Err(MeshError::InvalidOption { key, value, expected });
        }
    }
    Ok(())
}

/// The stadium jar as a closed mesh, in the frame of [`Stadium`] (centre at the origin, x along
/// the straight walls, flat faces at z = ±depth/2), `segments` facets per semicircle, normals
/// inward. 8 segments + 12 triangles: each cap is a fan of each semicircle about its centre
/// (±L/2, 0) plus 4 triangles over the rectangle (conforming, no T-junctions); the side wall is
/// one quad (2 triangles) per perimeter edge. The same triangulation, in the same order, as
/// `launch_configs/make_jar_stadium_stl.py` (and the LIGGGHTS set-up's `make_jar_stl.py`, which
/// puts the faces at z = 0 and depth instead).
///
/// Facet vertices lie on the arcs, so the facets are chords: the mesh wall is inside the analytic
/// one by up to the sagitta R (1 − cos(π/2n)).
pub fn stadium<const T: usize>(jar: &Stadium, segments: usize, opts: &MeshOptions) -> Result<TriMesh<T>, MeshError> {
    validate_options(opts)?;
    if segments < 2 {
        return Err(MeshError::InvalidOption { key: "segments", value: segments as f64, expected: ">= 2" });
    }
    let (a, r, hd) = (0.5 * jar.straight_length_m, jar.end_radius_m, 0.5 * jar.depth_m);
    let nseg = segments;
    let arc = |centre: f64, th0: f64, k: usize| {
        let th = th0 + PI * k as f64 / nseg as f64;
        (centre + r * cos(th), r * sin(th))
    };
    let mut m = TriMesh::<T>::empty();
    let mut i = 0;
    let mut put = |m: &mut TriMesh<T>, p: [(f64, f64, f64); 3]| -> Result<(), MeshError> {
        let v = p.map(|(x, y, z)| Vec3::new(x, y, z));
        m.push(i, Facet { vertices: v, normal: Vec3::ZERO, line: 0 })?;
        i += 1;
        Ok(())
    };
    // Cap triangles, counter-clockwise seen from +z.
    let cap = |k: usize| -> [(f64, f64); 3] {
        let (cr, cl) = ((a, 0.0), (-a, 0.0));
        if k < nseg {
            [cr, arc(a, -0.5 * PI, k), arc(a, -0.5 * PI, k + 1)]
        } else if k < 2 * nseg {
            [cl, arc(-a, 0.5 * PI, k - nseg), arc(-a, 0.5 * PI, k - nseg + 1)]
        } else {
            let (pa, pb, pc, pd) = ((-a, -r), (a, -r), (a, r), (-a, r));
            [[pa, pb, cr], [pa, cr, cl], [cl, cr, pc], [cl, pc, pd]][k - 2 * nseg]
        }
    };
    for k in 0..2 * nseg + 4 {
        let [p0, p1, p2] = cap(k);
        put(&mut m, [(p0.0, p0.1, -hd), (p1.0, p1.1, -hd), (p2.0, p2.1, -hd)])?;
    }
    for k in 0..2 * nseg + 4 {
        let [p0, p1, p2] = cap(k);
        put(&mut m, [(p0.0, p0.1, hd), (p2.0, p2.1, hd), (p1.0, p1.1, hd)])?;
    }
    // Perimeter, counter-clockwise from +z: right arc −90°..90°, left arc 90°..270°.
    let per = |k: usize| if k <= nseg { arc(a, -0.5 * PI, k) } else { arc(-a, 0.5 * PI, k - nseg - 1) };
    let np = 2 * nseg + 2;
    for k in 0..np {
        let (p, q) = (per(k), per((k + 1) % np));
        put(&mut m, [(p.0, p.1, -hd), (p.0, p.1, hd), (q.0, q.1, -hd)])?;
        put(&mut m, [(q.0, q.1, -hd), (p.0, p.1, hd), (q.0, q.1, hd)])?;
    }
    m.finish(opts)?;
    Ok(m)
}
