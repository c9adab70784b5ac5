//! Filling the jar: ball count from the fill ratio (Table 4) and a seeded, deterministic,
//! overlap-free placement.

use crate::error::ConfigError;
use crate::jar::Stadium;
use crate::math::{floor, round, sqrt, Vec3, PI};
use crate::rng::SplitMix64;

/// Number of balls of diameter d that fill a fraction f_r of the jar's volume V:
/// n = round(f_r V / (π d³ / 6)) — the rule of Table 4 (see test `table4_counts`).
///
/// NOTE: Table 4 lists the jar as "125 ml", but its 18 counts follow this rule only for
/// V ∈ [125.01, 125.09) ml (test `table4_volume_interval`): at 125 ml, or with our stadium's
/// 124.99 ml, 40 % of 10 mm balls gives 95.49 → 95, not the table's 96. The paper's CAD jar
/// was evidently slightly larger than nominal; to count balls as the paper did, use
/// [`TABLE4_JAR_VOLUME_M3`].
pub fn ball_count_for_fill(fill_ratio: f64, jar_volume_m3: f64, diameter_m: f64) -> usize {
    let v_ball = PI * diameter_m * diameter_m * diameter_m / 6.0;
    round(fill_ratio * jar_volume_m3 / v_ball) as usize
}

/// The jar volume the paper's Table 4 counts were computed for: the middle of the interval
/// [125.01, 125.09) ml that reproduces all of them [m³].
pub const TABLE4_JAR_VOLUME_M3: f64 = 125.05e-6;

/// Relative gap between lattice neighbours: centres 2R(1 + GAP) apart.
pub const LATTICE_GAP: f64 = 0.02;
/// Lattice offsets tried per axis (fractions of the cubic cell).
const OFFSETS: usize = 4;

/// Places `count` balls of radius r in the jar (jar frame), calling `emit` with each centre.
///
/// Method: a face-centred cubic lattice with neighbour distance 2r(1 + [`LATTICE_GAP`]), aligned
/// with the jar axes; of 4³ offsets of the lattice origin the one with the most sites that keep
/// a gap r·GAP to every wall is taken. Sites are used layer by layer from the bottom (along the
/// axis gravity mostly points along; any order when gravity is zero); in the top layer the
/// sites are chosen by selection sampling with the seed; each ball is then moved by a seeded
/// jitter of at most 0.4 r GAP per axis, which cannot create an overlap. Same inputs, same bits.
pub fn place_lattice(
    jar: &Stadium,
    radius: f64,
    count: usize,
    seed: u64,
    gravity: Vec3,
    mut emit: impl FnMut(Vec3) -> Result<(), ConfigError>,
) -> Result<(), ConfigError> {
    let s = 2.0 * radius * (1.0 + LATTICE_GAP);
    let a = s * sqrt(2.0);
    let keep = radius * (1.0 + LATTICE_GAP);
    let lattice = Lattice::new(jar, a);
    // Height axis and direction: "down" is along gravity.
    let g = [gravity.x, gravity.y, gravity.z];
    let mut axis = 1;
    for k in 0..3 {
        if abs(g[k]) > abs(g[axis]) {
            axis = k;
        }
    }
    let upward = g[axis] <= 0.0; // layers ordered from the lowest: ascending coordinate if g < 0

    let mut best = (0usize, [0.0; 3]);
    for ox in 0..OFFSETS {
        for oy in 0..OFFSETS {
            for oz in 0..OFFSETS {
                let off = [ox as f64 * a / OFFSETS as f64, oy as f64 * a / OFFSETS as f64, oz as f64 * a / OFFSETS as f64];
                let mut n = 0;
                lattice.for_each_site(off, axis, upward, |_, p| {
                    if jar.contains_ball(p, keep) {
                        n += 1;
                    }
                });
                if n > best.0 {
                    best = (n, off);
                }
            }
        }
    }
    if best.0 < count {
        return Err(ConfigError::FillDoesNotFit { requested: count, sites: best.0 });
    }
    let off = best.1;
    // Sites per layer, to know which layer is the last (partial) one.
    let mut placed = 0usize;
    let mut rng = SplitMix64(seed ^ 0x6D69_6C6C_7374_6F6E);
    let jitter = 0.4 * radius * LATTICE_GAP;
    let mut current_layer = i64::MIN;
    let mut layer_sites = 0usize;
    let mut layer_seen = 0usize;
    let mut result = Ok(());
    lattice.for_each_site(off, axis, upward, |layer, p| {
        if result.is_err() || placed >= count || !jar.contains_ball(p, keep) {
            return;
        }
        if layer != current_layer {
            current_layer = layer;
            layer_seen = 0;
            layer_sites = 0;
            lattice.for_each_site_in_layer(off, axis, layer, |q| {
                if jar.contains_ball(q, keep) {
                    layer_sites += 1;
                }
            });
        }
        let need = count - placed;
        let left_in_layer = layer_sites - layer_seen;
        layer_seen += 1;
        // Whole layers are taken; in the last one, selection sampling (Knuth's algorithm S).
        let take = need >= left_in_layer || (rng.next_f64() * left_in_layer as f64) < need as f64;
        if take {
            let q = p + Vec3::new(rng.next_signed(), rng.next_signed(), rng.next_signed()) * jitter;
            placed += 1;
            result = emit(q);
        }
    });
    result
}

#[inline]
fn abs(x: f64) -> f64 {
    if x < 0.0 { -x } else { x }
}

/// FCC lattice in the jar's bounding box, cubic cell a, basis (0,0,0), (½,½,0), (½,0,½), (0,½,½).
struct Lattice {
    lo: [f64; 3],
    hi: [f64; 3],
    a: f64,
}

const BASIS: [[f64; 3]; 4] = [[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]];

impl Lattice {
    fn new(jar: &Stadium, a: f64) -> Self {
        let hx = 0.5 * jar.straight_length_m + jar.end_radius_m;
        let hy = jar.end_radius_m;
        let hz = 0.5 * jar.depth_m;
        Lattice { lo: [-hx, -hy, -hz], hi: [hx, hy, hz], a }
    }

    fn range(&self, k: usize, off: f64) -> (i64, i64) {
        (floor((self.lo[k] - off) / self.a) as i64 - 1, floor((self.hi[k] - off) / self.a) as i64 + 1)
    }

    /// Visits sites layer by layer along `axis` (half-cell layers: index 2 j + basis half).
    fn for_each_site(&self, off: [f64; 3], axis: usize, upward: bool, mut f: impl FnMut(i64, Vec3)) {
        let (l0, l1) = self.range(axis, off[axis]);
        let (first, last) = (2 * l0, 2 * l1 + 1);
        let mut layer = if upward { first } else { last };
        loop {
            self.for_each_site_in_layer(off, axis, layer, |p| f(layer, p));
            if upward {
                if layer == last {
                    break;
                }
                layer += 1;
            } else {
                if layer == first {
                    break;
                }
                layer -= 1;
            }
        }
    }

    fn for_each_site_in_layer(&self, off: [f64; 3], axis: usize, layer: i64, mut f: impl FnMut(Vec3)) {
        let j = layer.div_euclid(2);
        let half = layer.rem_euclid(2) as f64 * 0.5;
        let others = [(axis + 1) % 3, (axis + 2) % 3];
        let (u0, u1) = self.range(others[0], off[others[0]]);
        let (v0, v1) = self.range(others[1], off[others[1]]);
        for u in u0..=u1 {
            for v in v0..=v1 {
                for b in BASIS.iter() {
                    if b[axis] != half {
                        continue;
                    }
                    let mut p = [0.0; 3];
                    p[axis] = (j as f64 + b[axis]) * self.a + off[axis];
                    p[others[0]] = (u as f64 + b[others[0]]) * self.a + off[others[0]];
                    p[others[1]] = (v as f64 + b[others[1]]) * self.a + off[others[1]];
                    f(Vec3::from_array(p));
                }
            }
        }
    }
}
