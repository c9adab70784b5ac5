//! The paper's jar: the Emax stadium faceted as the paper's Table 1 says its CAD jar was meshed
//! (EDEM's import), with the contact rules of a per-element contact model. One definition for
//! the lab (`[jar] shape = "paper"`), the bridge (`[scenario] jar = "paper"`) and the benches.
//!
//! - [`MAX_ANGLE_RAD`]: Table 1's largest angle between the normals of neighbouring facets.
//! - [`FACETS`]: facets per semicircle, that angle read as 15° (π / (π/12)).
//! - [`SMOOTH_ANGLE_DEG`]: smooth patches of coplanar triangles only, so each flat facet is one
//!   contact carried across its triangles and a crease between facets ends it.
//! - [`fill_stadium`]: the stadium inside the facets, for the fill lattice.
//! - [`LIST_REACH`], [`reach`]: how far its grid reaches beyond a ball (its lists' skin).

use super::MeshOptions;
use crate::jar::Stadium;
use crate::math::{cos, PI};

/// The paper's Table 1 (EDEM's import of its CAD jar): the largest angle between the normals of
/// neighbouring facets [rad]. 0.261 is π/12 = 0.26180 (15°) cut to three decimals; read
/// literally it asks for one facet more per semicircle (π / 0.261 = 12.04), inside the band.
pub const MAX_ANGLE_RAD: f64 = 0.261;

/// Facets per semicircle of the paper's jar: the maximum angle read as 15°, π / (π/12).
/// Table 1's deviation criterion (scaling factor 1 of a base length EDEM's documentation does not
/// give) does not bind unless that length is below the sagitta R (1 − cos(π/24)) = 0.17 mm of the
/// 20 mm ends (`docs/mesh.md`, "The paper's jar").
pub const FACETS: usize = 12;

/// The smooth-patch angle of the paper's jar [deg]: coplanar triangles only (LIGGGHTS'
/// coplanarity test), so that each flat facet is one contact, carried across its triangles, and
/// a crease between facets ends it. What a per-element contact model gives (EDEM calls its
/// contact model per particle and geometry triangle and knows duplicate contacts on coplanar
/// triangles; LIGGGHTS carries the history across coplanar triangles).
pub const SMOOTH_ANGLE_DEG: f64 = 0.256;

/// Triangles of a stadium mesh of `facets` facets per semicircle ([`stadium`]): each face a fan
/// of 2n triangles and 4 over its rectangle, the side one quad per perimeter edge (2n + 2):
/// 8n + 12 (108 for the paper's 12). [`super::stadium`] builds it.
pub const fn triangles(facets: usize) -> usize {
    8 * facets + 12
}

/// Facets per semicircle of radius `r` [m] that a mesher bounded by `max_angle_rad` between
/// neighbouring facets and by `max_deviation_m` between chord and arc gives: the least n with
/// π/n ≤ max_angle and r (1 − cos(π/2n)) ≤ max_deviation (at most 4096).
pub fn facets_for_criteria(r: f64, max_angle_rad: f64, max_deviation_m: f64) -> usize {
    (2..=4096).find(|&n| PI / n as f64 <= max_angle_rad && r * (1.0 - cos(PI / (2 * n) as f64)) <= max_deviation_m).unwrap_or(4096)
}

/// The stadium the fill lattice is placed in for a jar of `facets` facets per semicircle: end
/// radius R cos(π/2n), the facets' distance from the arc's centre, so that no ball starts in a
/// chord's sagitta.
pub fn fill_stadium(jar: &Stadium, facets: usize) -> Stadium {
    Stadium { end_radius_m: jar.end_radius_m * cos(PI / (2 * facets) as f64), ..*jar }
}

/// How far beyond a ball's radius the paper jar's grid reaches, as a fraction of the radius:
/// the per-ball triangle lists' skin (the world takes up to 3 × the neighbour list's skin, 0.6 R
/// with the default skin fraction 0.2; `world::mesh_walls`'s `LIST_SKIN` has the measurements).
/// The contacts do not depend on it, bit for bit; a coarse jar's lists stay short with it.
pub const LIST_REACH: f64 = 0.6;

/// The grid reach of the paper's jar for balls of diameter `diameter_m` [m]: R (1 + [`LIST_REACH`]).
pub const fn reach(diameter_m: f64) -> f64 {
    0.5 * diameter_m * (1.0 + LIST_REACH)
}

/// Mesh options of the paper's jar for balls up to `max_ball_radius_m` [m] (the grid's reach):
/// [`MeshOptions::new`] with smooth patches of [`SMOOTH_ANGLE_DEG`].
pub fn options(max_ball_radius_m: f64) -> MeshOptions {
    MeshOptions { smooth_angle_rad: SMOOTH_ANGLE_DEG.to_radians(), ..MeshOptions::new(max_ball_radius_m) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_1_criteria_give_twelve_facets_and_the_counts_match_the_mesh() {
        assert_eq!(facets_for_criteria(0.020, PI / 12.0, 1.0), FACETS);
        // Read literally, 0.261 rad asks for one more.
        assert_eq!(facets_for_criteria(0.020, MAX_ANGLE_RAD, 1.0), 13);
        let jar = crate::WorldConfig::default().jar;
        let m = super::super::stadium::<{ triangles(FACETS) }>(&jar, FACETS, &options(0.006)).unwrap();
        assert_eq!(m.len(), triangles(FACETS));
        let inner = fill_stadium(&jar, FACETS);
        assert!((inner.end_radius_m - jar.end_radius_m * (PI / 24.0).cos()).abs() < 1e-18);
        assert_eq!((inner.straight_length_m, inner.depth_m), (jar.straight_length_m, jar.depth_m));
    }
}
