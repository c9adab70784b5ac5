//! A uniform grid over the mesh, in the jar frame: each cell lists every triangle that a ball of
//! radius ≤ the reach centred anywhere in the cell can touch, so a query reads one cell.
//!
//! The grid box is the mesh's bounds grown by the reach; a centre outside it touches nothing.
//! A triangle is listed in a cell when it overlaps the cell's box grown by the reach in every
//! direction (separating-axis test, Akenine-Möller 2001, "Fast 3D triangle-box overlap
//! testing") and lies within reach + (√3/2) h of the cell's centre (the sphere about the cell):
//! both are necessary for "within reach of some point of the cell", so nothing is missed, and
//! together they trim the grown box's square corners.

use super::contact::closest_point;
use super::trimesh::TriMesh;
use super::{MeshError, MeshOptions};
use crate::math::{floor, Vec3};

/// Grid of at most `G` cells holding at most `R` triangle references in all.
#[derive(Clone, Debug)]
pub struct TriGrid<const G: usize, const R: usize> {
    origin: Vec3,
    inv_h: f64,
    h: f64,
    dims: [usize; 3],
    /// First reference of each cell in `refs`, and the count.
    start: [u32; G],
    count: [u32; G],
    refs: [u32; R],
    n_refs: usize,
    reach: f64,
}

impl<const G: usize, const R: usize> TriGrid<G, R> {
    const CAPACITY_OK: () = assert!(G > 0 && R > 0 && G < u32::MAX as usize && R < u32::MAX as usize);

    /// Indexes `mesh` for balls of radius up to `opts.max_ball_radius_m`. The cell edge is
    /// `opts.cell_size_m`, or (0) the smallest h with ceil(extent/h) cells per axis fitting `G`.
    pub fn new<const T: usize>(mesh: &TriMesh<T>, opts: &MeshOptions) -> Result<Self, MeshError> {
        let () = Self::CAPACITY_OK;
        let reach = opts.max_ball_radius_m;
        let (lo, hi) = mesh.bounds();
        let origin = lo - Vec3::new(reach, reach, reach);
        let ext = hi - lo + Vec3::new(2.0 * reach, 2.0 * reach, 2.0 * reach);
        let dims_for = |h: f64| [ext.x, ext.y, ext.z].map(|e| (floor(e / h) as usize + 1).max(1));
        let mut h = if opts.cell_size_m > 0.0 {
            opts.cell_size_m
        } else {
            libm::cbrt(ext.x * ext.y * ext.z / G as f64)
        };
        if opts.cell_size_m > 0.0 {
            let d = dims_for(h);
            let cells = d[0].saturating_mul(d[1]).saturating_mul(d[2]);
            if cells > G {
                return Err(MeshError::GridCapacity { what: "cells", needed: cells, capacity: G });
            }
        } else {
            while {
                let d = dims_for(h);
                d[0].saturating_mul(d[1]).saturating_mul(d[2]) > G
            } {
                h *= 1.02;
            }
        }
        let dims = dims_for(h);
        let mut g = TriGrid {
            origin,
            inv_h: 1.0 / h,
            h,
            dims,
            start: [0; G],
            count: [0; G],
            refs: [0; R],
            n_refs: 0,
            reach,
        };
        // Pass 1 counts, pass 2 fills.
        let mut total = 0usize;
        g.for_each_overlap(mesh, |g, cell, _| {
            g.count[cell] += 1;
            total += 1;
        });
        if total > R {
            return Err(MeshError::GridCapacity { what: "triangle references", needed: total, capacity: R });
        }
        let mut s = 0u32;
        for c in 0..dims[0] * dims[1] * dims[2] {
            g.start[c] = s;
            s += g.count[c];
            g.count[c] = 0;
        }
        g.for_each_overlap(mesh, |g, cell, t| {
            let at = (g.start[cell] + g.count[cell]) as usize;
            g.refs[at] = t as u32;
            g.count[cell] += 1;
        });
        g.n_refs = total;
        // Each list nearest-first (distance from the cell centre to the triangle, then id): the
        // query meets the touched triangle of a patch early and skips the rest of that patch
        // with one plane test each.
        for c in 0..dims[0] * dims[1] * dims[2] {
            let (ix, iy, iz) = (c % dims[0], (c / dims[0]) % dims[1], c / (dims[0] * dims[1]));
            let centre = g.origin + Vec3::new((ix as f64 + 0.5) * h, (iy as f64 + 0.5) * h, (iz as f64 + 0.5) * h);
            let s = g.start[c] as usize;
            let list = &mut g.refs[s..s + g.count[c] as usize];
            let d2 = |t: u32| {
                let (q, _) = closest_point(centre, mesh.triangle(t as usize));
                (q - centre).norm2()
            };
            list.sort_unstable_by(|&a, &b| d2(a).total_cmp(&d2(b)).then(a.cmp(&b)));
        }
        Ok(g)
    }

    /// Calls `f(grid, cell, triangle)` for every listed pair.
    fn for_each_overlap<const T: usize>(&mut self, mesh: &TriMesh<T>, mut f: impl FnMut(&mut Self, usize, usize)) {
        let r = self.reach;
        let half = 0.5 * self.h + r;
        // Also within reach of the sphere around the cell: |q − centre| < r + (√3/2) h.
        let sphere = r + 0.866_025_403_784_438_7 * self.h;
        let sphere2 = sphere * sphere;
        for t in 0..mesh.len() {
            let [a, b, c] = mesh.triangle(t);
            let lo = Vec3::new(a.x.min(b.x).min(c.x), a.y.min(b.y).min(c.y), a.z.min(b.z).min(c.z)) - Vec3::new(r, r, r);
            let hi = Vec3::new(a.x.max(b.x).max(c.x), a.y.max(b.y).max(c.y), a.z.max(b.z).max(c.z)) + Vec3::new(r, r, r);
            let i0 = self.cell_coords(lo);
            let i1 = self.cell_coords(hi);
            for iz in i0[2]..=i1[2] {
                for iy in i0[1]..=i1[1] {
                    for ix in i0[0]..=i1[0] {
                        let centre = self.origin
                            + Vec3::new((ix as f64 + 0.5) * self.h, (iy as f64 + 0.5) * self.h, (iz as f64 + 0.5) * self.h);
                        if tri_box_overlap(centre, half, [a, b, c]) && {
                            let q = closest_point(centre, [a, b, c]).0;
                            (q - centre).norm2() < sphere2
                        } {
                            let cell = ix + self.dims[0] * (iy + self.dims[1] * iz);
                            f(self, cell, t);
                        }
                    }
                }
            }
        }
    }

    /// Cell coordinates of p, clamped to the grid.
    fn cell_coords(&self, p: Vec3) -> [usize; 3] {
        let q = (p - self.origin) * self.inv_h;
        let c = |x: f64, n: usize| if x <= 0.0 { 0 } else { (x as usize).min(n - 1) };
        [c(q.x, self.dims[0]), c(q.y, self.dims[1]), c(q.z, self.dims[2])]
    }

    /// The triangles a ball centred at p (jar frame) with radius ≤ reach may touch, nearest
    /// the cell's centre first; empty outside the grid. Cost: three multiplies and compares, one load.
    #[inline(always)]
    pub fn candidates(&self, p: Vec3) -> &[u32] {
        let q = (p - self.origin) * self.inv_h;
        // NOTE: `!(q >= 0)` also catches NaN; `as usize` truncates toward zero (floor for q ≥ 0).
        if !(q.x >= 0.0 && q.y >= 0.0 && q.z >= 0.0) {
            return &[];
        }
        let (ix, iy, iz) = (q.x as usize, q.y as usize, q.z as usize);
        if ix >= self.dims[0] || iy >= self.dims[1] || iz >= self.dims[2] {
            return &[];
        }
        let c = ix + self.dims[0] * (iy + self.dims[1] * iz);
        let s = self.start[c] as usize;
        &self.refs[s..s + self.count[c] as usize]
    }

    /// Cell edge [m].
    pub fn cell_size(&self) -> f64 {
        self.h
    }
    /// Cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }
    /// Triangle references stored.
    pub fn reference_count(&self) -> usize {
        self.n_refs
    }
    /// The largest ball radius answered [m].
    pub fn reach(&self) -> f64 {
        self.reach
    }
    /// The longest cell list.
    pub fn max_cell_count(&self) -> usize {
        let n = self.dims[0] * self.dims[1] * self.dims[2];
        self.count[..n].iter().copied().max().unwrap_or(0) as usize
    }
}

/// Whether the triangle overlaps the cube of half-edge `half` about `centre` (separating axes:
/// the 3 box normals, the triangle normal, the 9 cross products of box axes and triangle edges).
fn tri_box_overlap(centre: Vec3, half: f64, tri: [Vec3; 3]) -> bool {
    let v = tri.map(|p| p - centre);
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    // Box normals.
    for ax in 0..3 {
        let c = |p: Vec3| p.to_array()[ax];
        let (mn, mx) = (c(v[0]).min(c(v[1])).min(c(v[2])), c(v[0]).max(c(v[1])).max(c(v[2])));
        if mn > half || mx < -half {
            return false;
        }
    }
    // Triangle normal: the plane n·x = n·v0 against the box's projected radius half Σ|n_i|.
    let n = e[0].cross(e[1]);
    let rad = half * (n.x.abs() + n.y.abs() + n.z.abs());
    if n.dot(v[0]).abs() > rad {
        return false;
    }
    // Edge × box axis.
    let axes = [Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, 1.0)];
    for ed in e {
        for u in axes {
            let a = u.cross(ed);
            let p = [a.dot(v[0]), a.dot(v[1]), a.dot(v[2])];
            let (mn, mx) = (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
            let rad = half * (a.x.abs() + a.y.abs() + a.z.abs());
            if mn > rad || mx < -rad {
                return false;
            }
        }
    }
    true
}
