//! Ball–triangle contacts on a [`TriMesh`] through its [`TriGrid`], with de-duplication.
//!
//! Per triangle (Ericson, *Real-Time Collision Detection*, 2005, §5.1.5, "closest point on
//! triangle to point"): the closest point q of the triangle to the ball centre c and its Voronoi
//! region: the face, edge k (v_k → v_(k+1)) or vertex k.
//!
//! De-duplication, after LIGGGHTS (`surface_mesh_I.h` marks a shared edge inactive on both
//! triangles when they are coplanar and active on one only otherwise, a shared corner active on
//! one triangle only; `fix_contact_history_mesh_I.h` keeps one face contact per group of coplanar
//! neighbours and copies its history to the next coplanar triangle), written our own way:
//! 1. **One contact per smooth patch**: of the triangles of one patch the ball touches, the one
//!    nearest the centre (smallest |c − q|; on a tie the face region, then the lower triangle id).
//!    The nearest point of the patch's surface is the nearest of its triangles' nearest points,
//!    so this is the exact contact of a ball with the (piecewise-flat) patch. It contains
//!    LIGGGHTS' rule: when triangle A's nearest point lies on an edge or vertex it shares with B,
//!    that point is in B too, so B is at least as near (a face contact of B wins).
//! 2. **Across patches**: an edge or vertex contact is dropped when a triangle of another
//!    patch's kept contact shares that edge or vertex and has a face contact there; edge or
//!    vertex contacts of different patches at the same point (|q_a − q_b| ≤ 1e-12 m) are merged
//!    into one (the lower triangle id).
//!
//! A ball in a corner between two patches (the stadium's flat face and its side wall) has two
//! contacts; a ball on a seam of the flat face, or on the crease of two facets of the side wall,
//! has one.
//!
//! With [`EdgeContacts::Liggghts`] step 2 is LIGGGHTS' instead: an edge or vertex contact is
//! kept exactly when that edge or vertex is *active* on its triangle ([`TriMesh::edge_active`],
//! [`TriMesh::vertex_active`]; LIGGGHTS' `tri_mesh_I.h` skips inactive features), whatever
//! the neighbours touch, and nothing is merged. Step 1 is unchanged (LIGGGHTS' coplanar
//! de-duplication in `fix_contact_history_mesh_I.h` with the smooth angle as its coplanarity),
//! except that ties between edge or vertex contacts go to the higher triangle index.
//!
//! Which side counts: a ball touches a triangle when |c − q| < r and c is in front of the
//! triangle's plane (n·c − n·v0 > 0), or, for the face region only, behind it by less than r (a
//! ball pushed part-way through is pushed back out along n, with distance n·c − n·v0 < 0, as the
//! analytic wall does with its negative distances).

use super::index::TriGrid;
use super::trimesh::TriMesh;
use super::{EdgeContacts, MeshError, MeshOptions};
use crate::math::{sqrt, Vec3};

/// Where on a triangle the closest point lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Region {
    /// Inside the face; the contact normal is the triangle's normal.
    Face,
    /// On edge k (from vertex k to vertex (k+1) mod 3).
    Edge(u8),
    /// At vertex k.
    Vertex(u8),
}

/// What a contact's tangential history follows from step to step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HistoryCarry {
    /// One history per (ball, patch): a ball rolling across the triangles of a smooth surface
    /// keeps its history and its collision, as on the analytic wall. The default.
    #[default]
    WithinPatch,
    /// One history per (ball, triangle): moving to another triangle starts a new contact with a
    /// zero history (LIGGGHTS on a faceted wall: its coplanar groups aside, each triangle its own).
    PerTriangle,
}

/// One ball–mesh contact, in the jar frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshContact {
    /// From the ball centre to the surface [m]; overlap = radius − distance. Negative when the
    /// centre is behind a face it touches.
    pub distance: f64,
    /// Unit normal from the surface toward the ball centre.
    pub normal: Vec3,
    /// Closest point on the mesh [m].
    pub point: Vec3,
    /// Triangle (0-based, file order).
    pub triangle: u32,
    /// Smooth patch of the triangle.
    pub patch: u32,
    /// Region of the triangle the point lies in.
    pub region: Region,
}

impl MeshContact {
    pub const NONE: MeshContact = MeshContact {
        distance: f64::INFINITY,
        normal: Vec3::ZERO,
        point: Vec3::ZERO,
        triangle: u32::MAX,
        patch: u32::MAX,
        region: Region::Face,
    };

    /// The key the world stores this contact's tangential history under (per ball): the patch
    /// or the triangle, as `carry` says. Stable from step to step while the ball stays on it.
    #[inline(always)]
    pub fn history_key(&self, carry: HistoryCarry) -> u32 {
        match carry {
            HistoryCarry::WithinPatch => self.patch,
            HistoryCarry::PerTriangle => self.triangle,
        }
    }
}

/// Closest point q on triangle (a, b, c) to p and its region (Ericson 2005, §5.1.5: the
/// barycentric signs of p's projection decided from six dot products, no square root).
#[inline(always)]
pub fn closest_point(p: Vec3, [a, b, c]: [Vec3; 3]) -> (Vec3, Region) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Region::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Region::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Region::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Region::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Region::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Region::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), Region::Face)
}

/// Groups of coplanar triangles a certificate may watch instead of counting them in ρ
/// ([`MeshWall::certify`]).
pub const WATCHED: usize = 2;

/// The face contact of triangle t (plane (n, n·v0) = `plane`, in `patch`) for a ball at `centre`
/// with `radius`, as the query gives it when the centre lies in t's face region and t touches:
/// the query's expressions, the same bits; None when t does not touch (the query's plane and
/// bound tests). The world's certified answers call it with the plane kept with the certificate.
#[inline(always)]
pub fn face_contact_on(plane: &[f64; 4], t: u32, patch: u32, centre: Vec3, radius: f64) -> Option<MeshContact> {
    let pl = plane;
    let dp = pl[0] * centre.x + pl[1] * centre.y + pl[2] * centre.z - pl[3];
    // The face region's s_max is 0: the query's bound test is dp² + 0² ≥ r².
    if dp >= radius || dp <= -radius || dp * dp + 0.0 * 0.0 >= radius * radius {
        return None;
    }
    let nt = Vec3::new(pl[0], pl[1], pl[2]);
    Some(MeshContact { distance: dp, normal: nt, point: centre - nt * dp, triangle: t, patch, region: Region::Face })
}

/// How far a ball's centre may move while triangle u, of the patch of the ball's face contact
/// t, stays a loser to t in the query whatever u's own tests say [m] (0: no such distance).
/// `s_out`: how far the centre's projection lies beyond u's edge lines (max_k s_k), `d`:
/// dp_u − dp_t, `rate`: |n_u − n_t| (the rate at which d changes with the centre), `dp_t`.
/// Keys (the query's): u's |c − q|² ≥ f_u² = dp_u² + s_max² as an edge or vertex contact,
/// dp_u² as a face contact; t's dp_t²; u loses while its key stays above t's by the tie rule.
/// - As any contact: while d > 1.01 tie / r (then dp_u² − dp_t² = d (dp_u + dp_t) > tie for
///   dp_t ≥ r/2): (d − 1.01 tie/r − 2 ε)/rate, for dp_t > 0.6 r (the world's ρ ≤ skin ≪ 0.1 r).
/// - As an edge or vertex contact (s_out beyond the foot tolerance, so never a face contact):
///   with s0 = s_out − foot tolerance, a = 2ε − d (how much nearer u's plane is), within a move
///   ρ: s_max ≥ s0 − ρ, and dp_u² − dp_t² ≥ −2 (r + ρ) max(0, a + rate ρ). For a ≤ 0:
///   min(s0, −a/rate); for a > 0 the smaller root of (s0 − ρ)² − 2 (r + ρ)(a + rate ρ) + tie/2
///   = A ρ² + B ρ + C (A = 1 − 2 rate, B = −2 (s0 + a + r rate), C = s0² − 2 r a + tie/2),
///   shrunk by 1e-3 (0 when C ≤ 0, or A ≤ 0: steeper than a patch allows).
///
/// The larger of the two.
fn loser_margin(s_out: f64, d: f64, rate: f64, dp_t: f64, radius: f64, eps: f64) -> f64 {
    let tie = 2.0 * radius * SAME_POINT_M;
    let over = |x: f64| if rate > 0.0 { x / rate } else { f64::INFINITY };
    let as_any = {
        let h = d - 1.01 * tie / radius - 2.0 * eps;
        if h > 0.0 && dp_t > 0.6 * radius { over(h) } else { 0.0 }
    };
    let s0 = s_out - FOOT_TOLERANCE * radius;
    let as_edge = if !(s0 > 0.0) {
        0.0
    } else {
        let a = 2.0 * eps - d;
        if a <= 0.0 {
            s0.min(over(-a))
        } else {
            let (qa, qb, qc) = (1.0 - 2.0 * rate, -2.0 * (s0 + a + radius * rate), s0 * s0 - 2.0 * radius * a + 0.5 * tie);
            if qc > 0.0 && qa > 0.0 {
                // (The smaller root, written without cancellation: 2C / (−B + √disc).)
                let disc = (qb * qb - 4.0 * qa * qc).max(0.0);
                (0.999 * (2.0 * qc / (-qb + sqrt(disc)))).min(s0)
            } else {
                0.0
            }
        }
    };
    as_any.max(as_edge)
}

/// Distances within this are one point (merging) or a tie (patch choice) [m].
const SAME_POINT_M: f64 = 1e-12;
/// An edge or vertex nearest point within this fraction of the radius from the foot of the
/// perpendicular on the plane counts as the face's.
const FOOT_TOLERANCE: f64 = 1e-9;

/// A wall made of a triangle mesh: the mesh (`T` triangles), its grid (`G` cells, `R` triangle
/// references) and the reach the grid was built for.
#[derive(Clone, Debug)]
pub struct MeshWall<const T: usize, const G: usize, const R: usize> {
    mesh: TriMesh<T>,
    grid: TriGrid<G, R>,
    edges: EdgeContacts,
}

impl<const T: usize, const G: usize, const R: usize> MeshWall<T, G, R> {
    /// Reads and validates an STL file and indexes it.
    pub fn from_stl(bytes: &[u8], opts: &MeshOptions) -> Result<Self, MeshError> {
        Self::from_mesh(TriMesh::from_stl(bytes, opts)?, opts)
    }

    /// Indexes a validated mesh for balls up to `opts.max_ball_radius_m`.
    pub fn from_mesh(mesh: TriMesh<T>, opts: &MeshOptions) -> Result<Self, MeshError> {
        let grid = TriGrid::new(&mesh, opts)?;
        Ok(MeshWall { mesh, grid, edges: opts.edge_contacts })
    }

    pub fn mesh(&self) -> &TriMesh<T> {
        &self.mesh
    }
    pub fn grid(&self) -> &TriGrid<G, R> {
        &self.grid
    }

    /// The contacts of a ball (centre in the jar frame [m], radius [m] ≤ the grid's reach) with
    /// the mesh, de-duplicated (module doc), written to `out` in the order their patches were first
    /// met. Returns the number found; when that exceeds `out.len()` the deepest `out.len()`
    /// are kept (the world counts the overflow). No allocation, no square root for a triangle
    /// whose plane is farther than r or whose nearest point is farther than r.
    #[inline]
    pub fn contacts(&self, centre: Vec3, radius: f64, out: &mut [MeshContact]) -> usize {
        self.query::<true, _>(self.grid.candidates(centre), centre, radius, out)
    }

    /// Like [`MeshWall::contacts`], over the triangles `cand` only (any order, duplicates not
    /// allowed): the same contacts as [`MeshWall::contacts`] when `cand` holds every triangle
    /// within `radius` of `centre` (e.g. a list from [`MeshWall::near_triangles`] built within
    /// `radius + skin` of a point less than `skin` away). The result does not depend on the
    /// order of `cand` (ties go to the face region, then the lower triangle id), except for the
    /// order of `out`.
    #[inline]
    pub fn contacts_among(&self, cand: &[u32], centre: Vec3, radius: f64, out: &mut [MeshContact]) -> usize {
        self.query::<false, _>(cand, centre, radius, out)
    }

    /// The query over `cand`; `F32_FIRST`: the f32 rejection before the exact edge test (worth
    /// it over a grid cell, most of whose triangles are far; not over a per-ball list, whose
    /// triangles that pass the plane test mostly touch). The same contacts either way (the f32
    /// test is conservative).
    #[inline]
    fn query<const F32_FIRST: bool, O: AsMut<[MeshContact]> + ?Sized>(&self, cand: &[u32], centre: Vec3, radius: f64, out: &mut O) -> usize {
        // NOTE: generic over the output so that the world's fixed [MeshContact; 4] is known
        // in length here (no run-time length arithmetic); the same code for any slice.
        let out = out.as_mut();
        if cand.is_empty() {
            return 0;
        }
        let m = &self.mesh;
        let r2 = radius * radius;
        // NOTE: while scanning, `distance` holds dp (signed) for face contacts and |c − q|² for
        // edge/vertex ones (their normal unset): no square root until a contact is kept. They
        // compare by key = dp |dp| or |c − q|² (both the squared distance, signed for a face).
        let key = |o: &MeshContact| if o.region == Region::Face { o.distance * o.distance.abs() } else { o.distance };
        let tie = 2.0 * radius * SAME_POINT_M;
        let mut n = 0usize;
        let mut found = 0usize;
        // f32 copies for the first rejection; every bound widened by the rounding margin.
        let (cx, cy, cz) = (centre.x as f32, centre.y as f32, centre.z as f32);
        // Shrinking each f32 distance by the margin before squaring keeps the test conservative.
        let m_32 = m.f32_margin as f32;
        let r2_32 = (radius as f32) * (radius as f32) * (1.0 + 1e-6);
        for &t in cand {
            let t = t as usize;
            let pl = &m.plane[t];
            let dp = pl[0] * centre.x + pl[1] * centre.y + pl[2] * centre.z - pl[3];
            if dp >= radius || dp <= -radius {
                continue;
            }
            // Every point of t is at least |dp| from the centre: a kept contact of this patch
            // nearer (or a face contact as near: it wins the tie) cannot be beaten.
            let patch = m.patch[t];
            let slot = out[..n].iter().position(|o| o.patch == patch);
            if let Some(k) = slot {
                let (ko, lb) = (key(&out[k]), dp * dp);
                if ko < lb - tie || (ko <= lb + tie && out[k].region == Region::Face && out[k].triangle < t as u32) {
                    continue;
                }
            }
            // The triangle lies in its plane on the inner side of each edge line, so its
            // distance from c is at least √(dp² + s_k²) for every s_k > 0 (s_k: how far c's
            // projection is beyond edge k). First in f32 from the triangle's 64-byte line, each
            // distance shrunk by the rounding margin (conservative).
            if F32_FIRST {
                let h = &m.hot[t];
                let e = |k: usize| h[4 + 4 * k] * cx + h[5 + 4 * k] * cy + h[6 + 4 * k] * cz - h[7 + 4 * k];
                let b = e(0).max(e(1)).max(e(2)) - m_32;
                if b > 0.0 && (dp * dp) as f32 + b * b >= r2_32 {
                    continue;
                }
            }
            let nt = Vec3::new(pl[0], pl[1], pl[2]);
            // Edge planes: reject when the centre is more than r beyond an edge's line; all
            // three inside is the face region (no closest-point search then).
            let ep = &m.edge_planes[t];
            let s = |k: usize| ep[k][0] * centre.x + ep[k][1] * centre.y + ep[k][2] * centre.z - ep[k][3];
            let (s0, s1, s2) = (s(0), s(1), s(2));
            let s_max = s0.max(s1).max(s2).max(0.0);
            if dp * dp + s_max * s_max >= r2 {
                continue;
            }
            let c = if s0 <= 0.0 && s1 <= 0.0 && s2 <= 0.0 {
                MeshContact { distance: dp, normal: nt, point: centre - nt * dp, triangle: t as u32, patch, region: Region::Face }
            } else {
                let (q, region) = closest_point(centre, m.v[t]);
                let d = centre - q;
                let d2 = d.norm2();
                if region != Region::Face && (dp <= 0.0 || d2 >= r2) {
                    continue;
                }
                // A nearest point on the boundary that is (to round-off) the foot of the
                // perpendicular, e.g. a ball above a seam of a flat face, is the face's
                // contact: exact distance and normal.
                let lateral = d - nt * dp;
                let tol = FOOT_TOLERANCE * radius;
                if region == Region::Face || lateral.norm2() <= tol * tol {
                    MeshContact { distance: dp, normal: nt, point: q, triangle: t as u32, patch, region: Region::Face }
                } else {
                    MeshContact { distance: d2, normal: Vec3::ZERO, point: q, triangle: t as u32, patch, region }
                }
            };
            // 1. One contact per patch: the nearest (ties: face, then the lower triangle id).
            if let Some(k) = slot {
                let (kc, ko) = (key(&c), key(&out[k]));
                let (cf, of) = (c.region == Region::Face, out[k].region == Region::Face);
                // (Edge or vertex ties under LIGGGHTS' rule go to the higher triangle index, the
                // one a shared vertex is active on.)
                let lower_wins = cf || self.edges == EdgeContacts::Nearest;
                let first = if lower_wins { c.triangle < out[k].triangle } else { c.triangle > out[k].triangle };
                let nearer = kc < ko - tie || (kc <= ko + tie && (cf & !of || cf == of && first));
                if nearer {
                    out[k] = c;
                }
                continue;
            }
            found += 1;
            if n < out.len() {
                out[n] = c;
                n += 1;
            } else if let Some((k, _)) = out.iter().enumerate().max_by(|a, b| key(a.1).total_cmp(&key(b.1))) {
                if key(&c) < key(&out[k]) {
                    out[k] = c;
                }
            }
        }
        // Face contacts only (the common case): nothing more to do.
        if out[..n].iter().all(|o| o.region == Region::Face) {
            return found;
        }
        self.finish_edges(&mut out[..n], found, centre)
    }

    /// The query's end when it keeps an edge or vertex contact (`out` the kept contacts, one
    /// per patch; `found` counted): their distance and normal, then the step across patches
    /// (module doc); returns the count. Out of line: most queries keep face contacts only.
    #[cold]
    #[inline(never)]
    fn finish_edges(&self, out: &mut [MeshContact], mut found: usize, centre: Vec3) -> usize {
        let m = &self.mesh;
        let mut n = out.len();
        // The kept edge/vertex contacts: distance and normal (dist > 0 since dp > 0).
        for o in out[..n].iter_mut() {
            if o.region != Region::Face {
                let dist = sqrt(o.distance);
                o.distance = dist;
                o.normal = (centre - o.point) * (1.0 / dist);
            }
        }
        // 2. Across patches: drop edge/vertex contacts covered by a neighbour's face contact,
        // merge coincident edge/vertex contacts (LIGGGHTS' rule: drop those whose edge or vertex
        // is inactive on their triangle).
        let liggghts = self.edges == EdgeContacts::Liggghts;
        let mut k = 0;
        while k < n {
            let c = out[k];
            let drop = c.region != Region::Face
                && if liggghts {
                    match c.region {
                        Region::Edge(e) => !m.edge_active(c.triangle as usize, e as usize),
                        Region::Vertex(v) => !m.vertex_active(c.triangle as usize, v as usize),
                        Region::Face => false,
                    }
                } else {
                out[..n].iter().enumerate().any(|(j, o)| {
                    j != k
                        && if o.region == Region::Face {
                            self.shares_feature(c, o.triangle as usize)
                        } else {
                            (o.point - c.point).norm2() <= SAME_POINT_M * SAME_POINT_M && o.triangle < c.triangle
                        }
                })
                };
            if drop {
                out.copy_within(k + 1..n, k);
                n -= 1;
                found -= 1;
            } else {
                k += 1;
            }
        }
        found
    }

    /// How far the centre may move from `centre` while the query over `cand` keeps the answer
    /// it has here, when that answer is no contact (`faces` empty) or face contacts only, those
    /// of `cand[k]` for k in `faces` (one per patch, as the query gives them) [m]; 0 when there
    /// is no such distance to give.
    ///
    /// Within that distance ρ, every other triangle of `cand` stays rejected by the query's own
    /// tests or loses within its patch to the face of that patch, and each face keeps its face
    /// region: the query over any subset of `cand` that holds the faces then answers their face
    /// contacts when [`MeshWall::face_contact`] says each touches (a certified answer, module doc
    /// of `world::mesh_walls`; with face contacts only, the query's step across patches changes
    /// nothing). The margins, each a distance its test's expression cannot cross
    /// within ρ, less the round-off bound [`MeshWall::round_off`]:
    /// - rejected by the plane test (|dp| ≥ r): |dp| − r (dp is 1-Lipschitz in the centre: a
    ///   unit normal);
    /// - rejected by the bound test (dp² + s_max² ≥ r²): 0.7 (√(dp² + s_max²) − r) (dp and
    ///   s_max are 1-Lipschitz, the norm of the pair √2-Lipschitz, 0.7 < 1/√2);
    /// - `cand[k]` in its face region: −max_j s_j;
    /// - another triangle u of the same patch that passes both tests (a coplanar neighbour near
    ///   the seam, a fan's thin wedges): it loses while it stays out of its face region (margin
    ///   max_j s_j(u)) and its plane stays no nearer than t's by more than the tie allows:
    ///   h = dp_u − dp_t > −tie/(4r) (its key |c − q|² ≥ dp_u² then stays above t's dp_t² − tie),
    ///   h changing at the rate |n_u − n_t| only (tiny for coplanar triangles): margin
    ///   (h + tie/(4r) − 2 round-off) / |n_u − n_t|.
    ///
    /// Any other triangle that passes both tests (another patch's) gives 0.
    ///
    /// **Across seams** (`seams`: the world keys the history by patch, so a face contact's
    /// triangle is not part of what it books). A face's *flat face* is the triangles of `cand`
    /// of its patch with its plane bit for bit: every one's face contact has the face's distance
    /// and normal, bit for bit, and loses no tie that matters. While the centre's projection stays
    /// inside their union, the query's answer is such a face contact (the losers' margins above
    /// do not depend on which of them it is). So they are not counted as losers; instead each
    /// one's edges that are not flat seams ([`TriMesh::flat_seam`]: the boundary of the flat face
    /// near here, a union's boundary made of such segments or of triangles farther than ρ) give
    /// the distance from their line, |s_k| (−s_k for the face's own, which holds the centre's
    /// projection): the projection cannot reach one of them within that distance. (In a closed
    /// mesh, the triangle across such an edge bounds ρ as well, by its tests or as a loser.)
    ///
    /// `cand` is a per-ball list sorted by `lower` (ascending), `lower[k]` a lower bound of the
    /// distance from the list's centre b to `cand[k]`, and `moved` = |centre − b|: an entry with
    /// lower − r − moved ≥ ρ so far is farther than r from every point within ρ (so are all
    /// after it: the scan stops), and one whose plane test alone gives a margin ≥ ρ so far needs
    /// no edge test: neither can make ρ smaller.
    ///
    /// **The watched planes.** The first triangles rejected by their plane test that would make
    /// ρ smaller, in up to [`WATCHED`] groups each with one plane side and one normal n (to
    /// 1e-9: a flat face's coplanar triangles, or one facet), are left out of ρ and watched
    /// instead, exactly as their test is linear: they stay rejected while w·(c − centre) < m,
    /// w = −(side) n, m = their smallest |dp| − r less 1e-9 ρ_max (the normals' spread over a
    /// move of at most `rho_max`) and the round-off (a ball rolling along the side wall near a
    /// flat face keeps its certificate while it keeps its height; one moving along the curved
    /// wall, clear of it, while it keeps its distance from the nearest two facets). Returned as
    /// [w_x, w_y, w_z, m] each; m = ∞ for a group not used.
    #[allow(clippy::too_many_arguments)]
    pub fn certify(&self, cand: &[u32], lower: &[f32], moved: f64, rho_max: f64, faces: &[usize], seams: bool, centre: Vec3, radius: f64) -> (f64, [[f64; 4]; WATCHED]) {
        let m = &self.mesh;
        let r2 = radius * radius;
        let eps = self.round_off();
        let plane_distance = |pl: &[f64; 4]| pl[0] * centre.x + pl[1] * centre.y + pl[2] * centre.z - pl[3];
        // Each face's plane, distance and patch (for the losers of its patch).
        let face_of = |k: usize| {
            let pl = &m.plane[cand[k] as usize];
            (Vec3::new(pl[0], pl[1], pl[2]), plane_distance(pl), m.patch[cand[k] as usize])
        };
        // ρ so far starts at ρ_max (+ the round-off taken off at the end): an entry that cannot
        // bind within ρ_max is skipped (or breaks the scan), and is not taken as the watched plane.
        let mut rho = rho_max + eps;
        let mut watch = [[0.0, 0.0, 0.0, f64::INFINITY]; WATCHED];
        let base = radius + moved;
        for (j, &t) in cand.iter().enumerate() {
            // (Margins 1e-9 relative and 1e-12 m over the round-off of `base`.)
            if lower[j] as f64 - base >= rho * (1.0 + 1e-9) + 1e-12 {
                break;
            }
            let t = t as usize;
            let pl = &m.plane[t];
            let dp = plane_distance(pl);
            let is_face = faces.contains(&j);
            if !is_face && (dp >= radius || dp <= -radius) {
                let margin = dp.abs() - radius;
                if margin >= rho {
                    continue;
                }
                // A watched plane: w = −(side) n, a group's whose normal is within 1e-9, or the
                // first free group's.
                let w = if dp >= radius { [-pl[0], -pl[1], -pl[2]] } else { [pl[0], pl[1], pl[2]] };
                let group = watch.iter().position(|g| {
                    g[3] == f64::INFINITY || (w[0] - g[0]).abs() + (w[1] - g[1]).abs() + (w[2] - g[2]).abs() <= 1e-9
                });
                if let Some(k) = group {
                    let g = &mut watch[k];
                    if g[3] == f64::INFINITY {
                        *g = [w[0], w[1], w[2], margin];
                    } else {
                        g[3] = g[3].min(margin);
                    }
                    continue;
                }
            }
            let ep = &m.edge_planes[t];
            let s = |k: usize| ep[k][0] * centre.x + ep[k][1] * centre.y + ep[k][2] * centre.z - ep[k][3];
            let sk = [s(0), s(1), s(2)];
            let s_out = sk[0].max(sk[1]).max(sk[2]);
            // Across seams: a triangle of a face's flat face (its patch, its plane bit for bit).
            let flat = seams
                && faces.iter().any(|&k| {
                    let f = cand[k] as usize;
                    m.patch[f] == m.patch[t] && m.plane[f].map(f64::to_bits) == pl.map(f64::to_bits)
                });
            if flat {
                // Its edges that are not flat seams bound the flat face near here: the centre's
                // projection stays inside while it moves less than its distance from their lines
                // (|s_k|, ≤ the distance from the segment), the face's own from inside (−s_k).
                let margin = if is_face && s_out > 0.0 {
                    -s_out
                } else {
                    (0..3).filter(|&k| m.flat_seam[t] & (1 << k) == 0).fold(f64::INFINITY, |g, k| g.min(if is_face { -sk[k] } else { sk[k].abs() }))
                };
                if !(margin > rho) {
                    rho = margin;
                }
                continue;
            }
            let rejected = if dp >= radius || dp <= -radius {
                dp.abs() - radius
            } else {
                let s_max = s_out.max(0.0);
                let f2 = dp * dp + s_max * s_max;
                if f2 >= r2 { 0.7 * (sqrt(f2) - radius) } else { 0.0 }
            };
            let margin = if is_face {
                -s_out
            } else if let Some(&k) = faces.iter().find(|&&k| m.patch[cand[k] as usize] == m.patch[t]) {
                // Rejected, or a loser to the face of its patch whatever the tests say: the
                // larger margin.
                let (nt, dp_t, _) = face_of(k);
                let rate = (Vec3::new(pl[0], pl[1], pl[2]) - nt).norm();
                rejected.max(loser_margin(s_out, dp - dp_t, rate, dp_t, radius, eps))
            } else {
                rejected
            };
            // NOTE: `!(margin > rho)` also takes a NaN, which then gives 0 below.
            if !(margin > rho) {
                rho = margin;
            }
        }
        let rho = rho - eps;
        for g in watch.iter_mut().filter(|g| g[3] != f64::INFINITY) {
            // (|n_u − n_w| ≤ their 1-norm spread ≤ 1e-9: 3e-9 ρ_max covers it, with the
            // round-off of both plane distances.)
            g[3] -= 3e-9 * rho_max + 2.0 * eps;
            if !(g[3] > 0.0) {
                return (0.0, watch);
            }
        }
        (if rho > 0.0 { rho } else { 0.0 }, watch)
    }

    /// The face contact of triangle t for a ball at `centre` with `radius`, as the query gives
    /// it when the centre lies in t's face region ([`face_contact_on`] with t's plane).
    #[inline]
    pub fn face_contact(&self, t: u32, centre: Vec3, radius: f64) -> Option<MeshContact> {
        face_contact_on(&self.mesh.plane[t as usize], t, self.mesh.patch[t as usize], centre, radius)
    }

    /// Bound on the round-off of a plane or edge-plane distance of a centre in the mesh's
    /// bounds [m]: 1e-12 × (the bounds' diagonal + their largest coordinate), some 10³ times the
    /// few ulps (2.2e-16 relative) the four-term expression can lose.
    #[inline]
    pub fn round_off(&self) -> f64 {
        1e-6 * self.mesh.f32_margin
    }

    /// The triangles that may lie within `reach` of `centre` (jar frame), for a per-ball list
    /// (a Verlet list of the wall): written to `out` in the grid cell's order, with a lower bound
    /// of the distance from `centre` to the whole mesh (≤ `reach`). The list is a superset of the
    /// triangles nearer than `reach`, by the query's own lower bounds of a triangle's distance
    /// (the plane distance dp, and beyond an edge line √(dp² + s²)); `reach` ≤ the grid's reach.
    /// `None` when more than `out.len()` qualify (query the grid then). `lower[k]` ≤ the
    /// distance from `centre` to triangle `out[k]` (f32, rounded down).
    pub fn near_triangles(&self, centre: Vec3, reach: f64, out: &mut [u32], lower: &mut [f32]) -> Option<(usize, f64)> {
        let m = &self.mesh;
        let r2 = reach * reach;
        let mut nearest2 = r2;
        let mut n = 0usize;
        for &t in self.grid.candidates(centre) {
            let pl = &m.plane[t as usize];
            let dp = pl[0] * centre.x + pl[1] * centre.y + pl[2] * centre.z - pl[3];
            let ep = &m.edge_planes[t as usize];
            let s = |k: usize| ep[k][0] * centre.x + ep[k][1] * centre.y + ep[k][2] * centre.z - ep[k][3];
            let s_max = s(0).max(s(1)).max(s(2)).max(0.0);
            let d2 = dp * dp + s_max * s_max;
            if d2 < r2 {
                *out.get_mut(n)? = t;
                // f32 rounds to nearest (relative 2^-24): shrunk by 2^-22 it stays below.
                *lower.get_mut(n)? = (sqrt(d2) as f32) * (1.0 - 2.4e-7);
                n += 1;
                nearest2 = nearest2.min(d2);
            }
        }
        Some((n, sqrt(nearest2)))
    }

    /// Whether triangle u contains the edge or vertex of contact c (by welded vertex ids).
    fn shares_feature(&self, c: MeshContact, u: usize) -> bool {
        let t = c.triangle as usize;
        let ids = self.mesh.vid[t];
        match c.region {
            Region::Face => false,
            Region::Vertex(k) => self.mesh.has_vertex(u, ids[k as usize]),
            Region::Edge(k) => {
                let k = k as usize;
                self.mesh.has_vertex(u, ids[k]) && self.mesh.has_vertex(u, ids[(k + 1) % 3])
            }
        }
    }

    /// Whether p lies inside the closed mesh: generalised winding number w = Σ Ω_t / 4π with the
    /// solid angle of each triangle seen from p (Van Oosterom & Strackee 1983:
    /// tan(Ω/2) = a·(b×c) / (|a||b||c| + (a·b)|c| + (b·c)|a| + (c·a)|b|), a, b, c from p to the
    /// vertices); with inward normals w = −1 inside, 0 outside. O(T): for construction checks.
    pub fn contains_point(&self, p: Vec3) -> bool {
        let mut w = 0.0;
        for t in 0..self.mesh.len {
            let [a, b, c] = self.mesh.v[t].map(|v| v - p);
            let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
            let num = a.dot(b.cross(c));
            let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
            w += 2.0 * libm::atan2(num, den);
        }
        w / (4.0 * crate::math::PI) < -0.5
    }

    /// Distance from p to the nearest point of the mesh [m] (unsigned), by brute force over all
    /// triangles. O(T): for construction checks and tests.
    pub fn distance_to_mesh(&self, p: Vec3) -> f64 {
        let mut best = f64::INFINITY;
        for t in 0..self.mesh.len {
            let (q, _) = closest_point(p, self.mesh.v[t]);
            best = best.min((p - q).norm2());
        }
        sqrt(best)
    }

    /// Whether a ball of radius r at p (jar frame) lies inside the mesh without touching it (the
    /// mesh's [`crate::Stadium::contains_ball`]). O(T).
    pub fn contains_ball(&self, p: Vec3, r: f64) -> bool {
        self.contains_point(p) && self.distance_to_mesh(p) > r
    }

    /// The radius of the largest sphere inside the mesh, estimated from below [m]: the best of
    /// 16 × 16 × 16 points spread over the mesh's bounds (inside, largest distance to the mesh;
    /// 16 per axis whatever the aspect ratio, so a thin part is still sampled), refined by a
    /// pattern search (steps of half the sample spacing, halved down to 1e-9 of the mesh size,
    /// along ±x, ±y, ±z). O(4096 T): call it once at construction.
    pub fn inscribed_radius(&self) -> f64 {
        const NS: usize = 16;
        let (lo, hi) = self.mesh.bounds();
        let ext = hi - lo;
        let mut best = (0.0, (lo + hi) * 0.5);
        for iz in 0..NS {
            for iy in 0..NS {
                for ix in 0..NS {
                    let f = |i: usize| (i as f64 + 0.5) / NS as f64;
                    let p = lo + Vec3::new(ext.x * f(ix), ext.y * f(iy), ext.z * f(iz));
                    let d = self.distance_to_mesh(p);
                    if d > best.0 && self.contains_point(p) {
                        best = (d, p);
                    }
                }
            }
        }
        let h = ext.x.max(ext.y).max(ext.z) / NS as f64;
        let size = (hi - lo).norm();
        let mut step = 0.5 * h;
        while step > 1e-9 * size {
            let mut moved = false;
            for dir in [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0)] {
                let p = best.1 + Vec3::new(dir.0, dir.1, dir.2) * step;
                let d = self.distance_to_mesh(p);
                if d > best.0 && self.contains_point(p) {
                    best = (d, p);
                    moved = true;
                }
            }
            if !moved {
                step *= 0.5;
            }
        }
        best.0
    }

    /// Whether balls of radius r can be simulated with this mesh: within the grid's reach,
    /// smaller than the largest inscribed sphere ([`MeshWall::inscribed_radius`]), and smaller
    /// than the smallest concave radius of curvature inside a smooth patch (one contact per patch
    /// would miss a second touch). O(G T): call once at construction.
    pub fn check_ball(&self, r: f64) -> Result<(), MeshError> {
        if !(r > 0.0 && r <= self.grid.reach()) {
            return Err(MeshError::BallBeyondReach { radius: r, reach: self.grid.reach() });
        }
        let (rho, triangle, edge) = self.mesh.concave_radius();
        if r >= rho {
            return Err(MeshError::BallTooLargeForPatch { radius: r, curvature_radius: rho, triangle, edge });
        }
        let inscribed = self.inscribed_radius();
        if r >= inscribed {
            return Err(MeshError::BallDoesNotFit { radius: r, inscribed_radius: inscribed });
        }
        Ok(())
    }
}
