//! The wall tests of a triangle-mesh wall ([`World::set_mesh`]): which balls touch which smooth
//! patches of the mesh, written to the same open-contact arrays as the analytic wall's
//! [`World::wall_tests`], so the wall laws, the ledger pass, the jar's force and Eq. (24) torque
//! and the collision counting are the analytic wall's, unchanged.
//!
//! **Slots.** A ball has eight wall slots ([`crate::contacts::WALL_SLOTS`]; the analytic wall uses three).
//! With a mesh, a slot holds one de-duplicated mesh contact (one per smooth patch, module
//! [`crate::mesh::contact`]) and stores its history key: the patch, or the triangle when the
//! history is reset per triangle ([`HistoryCarry`]). From one step to the next a contact keeps its
//! slot (its tangential history and its collision accumulator) while its key is found again; a
//! key no longer found ends the contact (its collision is counted); a new key takes the lowest
//! free slot, the new contacts taken in increasing key order. The open contacts of a ball are
//! emitted in slot order, balls in index order. A ball touching more than eight patches at once
//! is an error ([`StepError::WallContacts`]); the stadium's corners have two, a 10 mm ball in the
//! curved end with LIGGGHTS' per-facet rule five (case lc).
//!
//! **Per-ball triangle lists** (a Verlet list of the wall). Each ball keeps the triangles within
//! r + s of where it was, in the jar frame, when the list was built, s = min([`LIST_SKIN`] × skin
//! fraction × the largest radius, the grid's reach − the largest radius); while the ball has
//! moved less than s (in the jar frame) no other triangle can be within r, so the query reads the
//! list only. The build also bounds the ball's distance D to the whole mesh from below: while it
//! has moved less than D − r it touches nothing and costs one distance test (the cheap reject).
//! The list is sorted by each triangle's lower bound; only its head nearer than r + the distance
//! moved is queried. The contacts are the same as the grid query's, bit for bit (the query does
//! not depend on the order or the superset of its candidates), so the results do not depend on s.
//! A list longer than [`MESH_LIST`] falls back to the grid's cell for that ball until it is
//! rebuilt.
//!
//! **Certified answers** (most steps of most balls near the wall). When the query's answer is no
//! contact, or one or two face contacts (one per patch: a corner), [`WallMesh::certify`] gives a
//! distance ρ within which the centre may move and the query's answer keeps that form: every
//! other triangle that could enter the head stays rejected by the query's own tests, or stays a
//! loser to the face of its patch, and each face's triangle keeps its face region; up to
//! [`WATCHED`] groups of coplanar rejected triangles are watched by their planes instead. With
//! the history kept per patch, a face's certificate holds across the seams of its flat face
//! (the triangles of its patch with its plane, bit for bit: the same distance and normal, and
//! the booked key is the patch), bounded by that flat face's other edges. While
//! the ball stays within ρ of where it was certified (and on the watched planes' sides), the
//! answer is read from there: nothing, or the face contacts computed from the faces' planes kept
//! with the certificate, by the query's own expressions (its distance, normal and plane and
//! bound tests, [`face_contact_on`]), so the same bits; when a face no longer touches, the query
//! runs. ρ ≤ [`CERT_CAP`] × the lists' skin, and ρ ≤ 0.99 (s − the distance moved since the
//! list's build): the centre stays within the list's reach, so a certificate is about the mesh
//! near it, not about the list. The list is rebuilt only when a query must run (past
//! [`REBUILD_AT`] of the skin, so that the new certificate has room). A ball clear of the whole
//! mesh at the list's build has a certificate of no contact for D − r. Where a certificate is
//! kept: [`CertBalls`] (centre, ρ and the watched planes in f32, read W balls at a time for
//! every ball: a ball within a certificate of no contact is not visited further), [`CertPlane`],
//! [`CertTag`] and `cert_fast` (read for the balls that are visited).
//! Tested against the grid's query at points up to ρ away (tests/mesh.rs) and, in the world,
//! listed against direct over whole driven runs (tests/mesh_world.rs).

use super::ball_wall::push_open;
use super::World;
use crate::contacts::wall_key;
use crate::error::{ConfigError, StepError};
use crate::law::ContactLaw;
use crate::ledger::Channels;
use crate::math::{sqrt, Vec3};
use crate::mesh::contact::{face_contact_on, WATCHED};
use crate::mesh::{HistoryCarry, MeshContact, Region, WallMesh};
use crate::state::{Axes, Pad};

/// Triangles a ball's list holds (beyond: the grid's cell is read).
pub const MESH_LIST: usize = 60;
/// `len` of a list that overflowed.
const OVERFLOW: u8 = u8::MAX;
/// `cert_face` of a certified answer with no contact.
const NO_FACE: u32 = u32::MAX;
/// The lists' skin as a fraction of the neighbour list's (0.05 R by default): callgrind, case
/// (b) over 2000 steps, before certified answers, wall tests 97.0 M instructions at 0.25, 100.3 M
/// at 0.5, 107.0 M at 1 (shorter lists against more rebuilds; docs/mesh.md); with them, see
/// [`REBUILD_AT`]. With certificates of two faces, wall tests + laws per step (a, b):
/// instructions 5182, 40522 at 0.25; 5230, 38969 at 0.5; 5351, 39103 at 1; L1 data misses 43,
/// 1121; 41, 1071; 39, 1051 (in (b) 6.1 rebuilds per step at 0.25, 3.1 at 0.5; 8.1 and 7.8 queries).
/// With certificates across flat faces' seams, (a, b): instructions 5165, 38810 at 0.35; 5155,
/// 37745 at 0.5; 5151, 37298 at 0.75; 5190, 37184 at 1; 5191, 37185 at 1.5. In time
/// (tools/wall-vs-12978fc at commit dd8b422, since removed; 8 processes each interleaved; mesh / 12978fc per open wall contact,
/// paired difference from 0.5, 95 %): (b) 0.75: −0.029 ± 0.020; 1: −0.040 ± 0.025 and
/// −0.057 ± 0.030 (two batches); 1.5: −0.030 ± 0.034; 2: −0.043 ± 0.028; (a) within ±0.06 of 0
/// for each (fewer rebuilds: fewer reads of the mesh's lines, which callgrind counts only in
/// part). The skin is also bounded by the mesh grid's reach (reach − the largest radius): a
/// mesh indexed to R (1 + 0.2), as the lab indexes its STL meshes and the benches their
/// 64-segment stadium, keeps 0.2 R whatever this says (so those figures above 1 measured 1).
/// The paper's jar is indexed to R (1 + [`crate::mesh::paper::LIST_REACH`]) for a skin of 0.6 R:
/// case (b) in it (`mesh_profile b 20000 1`, a query's count and ticks taken in a scratch
/// build), queries 2.18 per step at 1, 1.26 at 2, 0.99 at 3, 0.82 at 6 (reach 1.1 d), each
/// 180–270 ns (longer lists at 6); wall tests 700–1 100 → 530–640 ns per step at 3 and mesh /
/// analytic per open wall contact 1.10–1.56 → 1.03–1.09 (three rounds each, interleaved); (a)
/// has 0.08 queries per step and does not change.
const LIST_SKIN: f64 = 3.0;
/// The largest distance a certified answer holds, as a fraction of the lists' skin: it bounds
/// the entries a certificate reads (those that can join the head meanwhile).
const CERT_CAP: f64 = 1.0;
/// A query that must run rebuilds the list first when the ball has moved more than this
/// fraction of the skin since the list's build (not only past the skin), so that the new
/// certificate has room: ρ ≤ 0.99 (s − moved). Callgrind, wall tests + laws per open wall contact
/// (a, b), with the watched plane: CERT_CAP 1 and REBUILD_AT 0.5: 527, 572; 0.75: 529, 570;
/// 1: 540, 582; CERT_CAP 0.5 with those: 534, 604; 533, 586; 542, 596. List skin 0.25; without
/// the watched plane, CERT_CAP 0.5, REBUILD_AT 1: 536, 608 (0.25: 556, 606), list skin 0.5: 562,
/// 600, list skin 1: 591, 620. With list skin 0.5, two watched planes and certificates of two
/// faces, wall tests + laws per step (a, b), instructions and mispredicted branches: 0.25:
/// 5304, 39510, 20, 172; 0.35: 5284, 39279, 20, 173; 0.5: 5273, 38975, 20, 175; 0.75: 5297,
/// 39037, 21, 183; 0.9: 5310, 39268, 21, 189 (L1 data misses 39–42, 1083–1107).
const REBUILD_AT: f64 = 0.5;
/// Balls per block of the wall tests' first pass (which balls need more than a quiet
/// certificate), then their second: small, so that what the first read stays in L1 for the
/// second. Callgrind, case (b), wall tests per step: mispredicted branches 260 (a loop over
/// the busy lanes of every four balls) → 200 (one pass over all balls, then one loop), L1 data
/// misses 510 → 574; in blocks of 64: 218 and 1071 in wall tests + laws (32: 225, 1072).
const BUSY_BLOCK: usize = 64;
/// Wall slots per ball.
const SLOTS: usize = crate::contacts::WALL_SLOTS;
/// Contacts a query may find before the de-duplication across patches drops the covered edge
/// and vertex ones: its output holds them all, so that the count it returns is exact.
const QUERY: usize = 2 * SLOTS;

/// A world's mesh wall and its per-ball state.
pub(super) struct MeshWalls<const N: usize> {
    pub(super) wall: Option<&'static dyn WallMesh>,
    /// The mesh's [`WallMesh::reach`] [m] (read every step: kept here, not asked of the mesh).
    reach: f64,
    pub(super) carry: HistoryCarry,
    /// History key of each open wall slot (patch or triangle).
    pub(super) key: [[u32; SLOTS]; N],
    /// Each ball's triangle list, `list[i][..len[i]]` with `lower[i][..len[i]]`: two arrays of
    /// one length, so plain arrays and `len` rather than a `heapless::Vec` per ball.
    list: [[u32; MESH_LIST]; N],
    /// Lower bound of each listed triangle's distance from `built_at` [m]; the list is sorted by it.
    lower: [[f32; MESH_LIST]; N],
    len: [u8; N],
    /// (D − r)² for the distance D ≥ the list's lower bound from `built_at` to the mesh: a ball
    /// that has moved less than D − r since the build touches nothing (−1: query every step).
    clear2: [f64; N],
    /// Jar-frame centre at the list's build.
    built_at: Axes<N>,
    /// The last certified answer ([`WallMesh::certify`]): where, how far and its watched
    /// planes, in f32 ([`CertBalls`]), read W balls at a time.
    cert_at: CertBalls<N>,
    /// The rest of it: its face's plane ([`CertPlane`]), and its answer ([`CertTag`]).
    cert_plane: [CertPlane; N],
    cert_tag: [CertTag; N],
    /// The slot in which the certificate's one face contact was last booked from it, alone
    /// (`NO_SLOT`: not yet): while the slots stay so (only the wall tests change them, and a
    /// change resets it), the next steps within the certificate book it reading no more than
    /// this, the certificate's line and the ball.
    cert_fast: [u8; N],
    /// The face contact's patch.
    cert_patch: [u32; N],
    /// A second face contact's plane and patch (another patch's; `CertTag::face2`).
    cert_plane2: [[f64; 4]; N],
    cert_patch2: [u32; N],
    /// The contacts of the ball being booked (a query's or a certificate's answer): scratch,
    /// kept here so that a step does not fill it afresh.
    found: [MeshContact; QUERY],
    /// Skin the lists were built with [m]; every list is rebuilt when it changes.
    skin: f64,
    /// Every list must be rebuilt (new mesh, new balls, restored state).
    pub(super) stale: bool,
    /// Largest radius the mesh has accepted ([`WallMesh::check_ball`]) [m].
    checked_radius: f64,
}

impl<const N: usize> MeshWalls<N> {
    pub(super) fn new() -> Self {
        MeshWalls {
            wall: None,
            reach: 0.0,
            carry: HistoryCarry::WithinPatch,
            key: [[0; SLOTS]; N],
            list: [[0; MESH_LIST]; N],
            lower: [[0.0; MESH_LIST]; N],
            len: [0; N],
            clear2: [-1.0; N],
            built_at: Axes::ZERO,
            cert_at: CertBalls::NONE,
            cert_plane: [CertPlane([0.0; 4]); N],
            cert_tag: [CertTag::NONE; N],
            cert_fast: [NO_SLOT; N],
            cert_patch: [0; N],
            cert_plane2: [[0.0; 4]; N],
            cert_patch2: [0; N],
            found: [MeshContact::NONE; QUERY],
            skin: 0.0,
            stale: true,
            checked_radius: 0.0,
        }
    }

    /// The checks of a new ball (jar-frame centre p, radius r) against the mesh, if there is one.
    pub(super) fn admit(&mut self, p: Vec3, r: f64, index: usize) -> Result<(), ConfigError> {
        let Some(m) = self.wall else { return Ok(()) };
        if r > self.checked_radius {
            m.check_ball(r).map_err(ConfigError::Mesh)?;
            self.checked_radius = r;
        }
        if !m.contains_ball(p, r) {
            return Err(ConfigError::BallDoesNotFit { index, overlaps_ball: None });
        }
        self.stale = true;
        Ok(())
    }
}

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    /// Replaces the jar's analytic walls by a triangle mesh in the jar frame (it moves with the
    /// jar); `carry` says whether a contact's tangential history follows it across the triangles
    /// of a smooth patch or starts again on each triangle. Set it before adding balls (an error
    /// otherwise). The mesh is shared, never copied: a `&'static` (a `static`, or a leaked box on
    /// a host). Fill, the occupancy maps and the fill ratio still use the configuration's
    /// [`crate::Stadium`]; every ball added is checked against the mesh.
    pub fn set_mesh(&mut self, mesh: &'static dyn WallMesh, carry: HistoryCarry) -> Result<(), ConfigError> {
        if self.balls.len > 0 {
            return Err(ConfigError::Invalid {
                what: "mesh",
                key: "balls",
                value: self.balls.len as f64,
                expected: "0: set the mesh before adding balls",
            });
        }
        if self.cfg.bridge.is_on() {
            // The bridge stage measures gaps to the analytic walls only.
            return Err(ConfigError::Invalid { what: "mesh", key: "bridge", value: self.cfg.bridge.viscosity_pa_s, expected: "no liquid bridge: bridges act on the analytic walls only" });
        }
        self.mesh = MeshWalls::new();
        self.mesh.wall = Some(mesh);
        self.mesh.reach = mesh.reach();
        self.mesh.carry = carry;
        Ok(())
    }

    /// The mesh wall, if the world has one.
    pub fn mesh(&self) -> Option<&'static dyn WallMesh> {
        self.mesh.wall
    }

    /// Wall tests against the mesh: the open wall contacts of this step (ball then slot order)
    /// with overlap and normal, as [`World::wall_tests`] does for the analytic walls.
    #[inline(always)]
    pub(super) fn wall_tests_mesh<const W: usize>(&mut self, step_no: u64, ch: &mut Channels) -> Result<(), StepError> {
        const { assert!(BUSY_BLOCK % W == 0 && BUSY_BLOCK <= 64, "a block's balls are the bits of a u64") };
        let Some(mesh) = self.mesh.wall else { return Ok(()) };
        let x_jar = self.jar_position;
        let carry = self.mesh.carry;
        let n = self.balls.len;
        let skin = (LIST_SKIN * self.skin).min(self.mesh.reach - self.r_max).max(0.0);
        if skin != self.mesh.skin {
            self.mesh.skin = skin;
            self.mesh.stale = true;
        }
        let stale = self.mesh.stale;
        self.mesh.stale = false;
        let mut open = 0usize;
        // Per block of BUSY_BLOCK balls, which are within their certificates and which of those
        // are quiet (within a certificate of no contact): W at a time, branch-free
        // ([`CertBalls::lanes`]); then one loop over the others, in index order. A quiet ball
        // has no contact open: the step that gave the certificate (a query, or a list's build,
        // that found no contact) closed all its slots, and only this loop opens one, for a ball
        // it visits.
        let mut a0 = 0usize;
        while a0 < n {
            let a1 = (a0 + BUSY_BLOCK).min(n);
            // Bit k: ball a0 + k is within its certificate; quiet. (Stale: none.)
            let (mut within, mut quiet) = (0u64, 0u64);
            if !stale {
                let (b, ms) = (&self.balls, &self.mesh);
                let mut a = a0;
                #[cfg(target_arch = "x86_64")]
                if W == 4 {
                    // The AVX2 and AVX-512 steps: eight balls at a time.
                    while a + 8 <= a1 {
                        let (c, q) = ms.cert_at.within8(&b.position, x_jar, a);
                        within |= (c as u64) << (a - a0);
                        quiet |= (q as u64) << (a - a0);
                        a += 8;
                    }
                }
                while a < a1 {
                    let (c, q) = ms.cert_at.within(a, [b.position.x[a] - x_jar.x, b.position.y[a] - x_jar.y, b.position.z[a] - x_jar.z]);
                    within |= (c as u64) << (a - a0);
                    quiet |= (q as u64) << (a - a0);
                    a += 1;
                }
            }
            let mut busy = !quiet & (u64::MAX >> (64 - (a1 - a0)));
            while busy != 0 {
                let k = busy.trailing_zeros() as usize;
                busy &= busy - 1;
                let (b, w, ms) = (&self.balls, &self.walls, &mut self.mesh);
                let i = a0 + k;
                // Within the certified answer (module doc) of ρ from where it was given, on its
                // watched planes' sides: about the mesh near there, it holds whatever the list.
                let certified = within >> k & 1 != 0;
                let p = b.position.get(i) - x_jar;
                let ri = b.radius[i];
                // The open slots as the bytes of one word (0: none open).
                let open_slots = u64::from_le_bytes(w.active[i].map(u8::from));
                // Booked from this certificate before, alone in slot `fast` (its one face
                // contact), and the slots still so: the face contact, if it touches, on the
                // face's plane kept here, as the one-contact path below books it.
                let fast = ms.cert_fast[i];
                if certified && fast != NO_SLOT {
                    if let Some(c) = face_contact_on(&ms.cert_plane[i].0, NO_FACE, 0, p, ri) {
                        if open_slots == 1u64 << (8 * fast) {
                            let delta = ri - c.distance;
                            if !(delta < ri) {
                                return Err(StepError::Escaped { ball: i, step: step_no });
                            }
                            push_open(&mut self.wall_open, &mut self.wall_delta, &mut self.wall_normal, &mut open, wall_key(i, fast as usize), delta, c.normal);
                            continue;
                        }
                    }
                }
                let tag = &ms.cert_tag[i];
                let answer = match (certified, tag.face) {
                    (false, _) => None,
                    (true, NO_FACE) => Some(0),
                    // The face contact, if it touches, on the face's plane kept here (across a
                    // flat face's seams the query's triangle may be another of it: what is booked,
                    // the distance, the normal and the patch, is the same).
                    (true, t) => match face_contact_on(&ms.cert_plane[i].0, t, ms.cert_patch[i], p, ri) {
                        Some(c) if tag.face2 == NO_FACE => {
                            ms.found[0] = c;
                            Some(1)
                        }
                        // Two face contacts (two patches: a corner), when both touch.
                        Some(c) => face_contact_on(&ms.cert_plane2[i], tag.face2, ms.cert_patch2[i], p, ri).map(|c2| {
                            ms.found[0] = c;
                            ms.found[1] = c2;
                            2
                        }),
                        None => None,
                    },
                };
                let found = match answer {
                    Some(found) => found,
                    None => match query_ball(mesh, ms, i, p, ri, skin, stale, open_slots != 0) {
                        Some(found) => found,
                        None => continue,
                    },
                };
                if found == 0 && open_slots == 0 {
                    continue;
                }
                // The common case: one contact, kept in the slot that holds its key, no other
                // slot open (what the general path below does then, without its searches).
                if found == 1 {
                    let (c, k) = (&ms.found[0], ms.found[0].history_key(carry));
                    // Exactly one slot open, slot s.
                    let s = (open_slots.trailing_zeros() / 8) as usize;
                    if open_slots.is_power_of_two() && ms.key[i][s] == k {
                        let delta = ri - c.distance;
                        if !(delta < ri) {
                            return Err(StepError::Escaped { ball: i, step: step_no });
                        }
                        // The certificate's face contact: the next steps within it may book it
                        // from the certificate alone while the slots stay so.
                        let tag = &ms.cert_tag[i];
                        if c.region == Region::Face && c.triangle == tag.face && tag.face2 == NO_FACE {
                            ms.cert_fast[i] = s as u8;
                        }
                        push_open(&mut self.wall_open, &mut self.wall_delta, &mut self.wall_normal, &mut open, wall_key(i, s), delta, c.normal);
                        continue;
                    }
                }
                // Two contacts (a corner), kept in the two slots open, which hold their keys:
                // booked in slot order, as the general path does then.
                if found == 2 && open_slots.count_ones() == 2 {
                    let (s0, s1) = ((open_slots.trailing_zeros() / 8) as usize, ((63 - open_slots.leading_zeros()) / 8) as usize);
                    let k = [ms.found[0].history_key(carry), ms.found[1].history_key(carry)];
                    let at = if ms.key[i][s0] == k[0] && ms.key[i][s1] == k[1] {
                        Some([0, 1])
                    } else if ms.key[i][s0] == k[1] && ms.key[i][s1] == k[0] {
                        Some([1, 0])
                    } else {
                        None
                    };
                    if let Some(at) = at {
                        let c = at.map(|j| ms.found[j]);
                        if !(ri - c[0].distance < ri && ri - c[1].distance < ri) {
                            return Err(StepError::Escaped { ball: i, step: step_no });
                        }
                        for (s, c) in [(s0, c[0]), (s1, c[1])] {
                            push_open(&mut self.wall_open, &mut self.wall_delta, &mut self.wall_normal, &mut open, wall_key(i, s), ri - c.distance, c.normal);
                        }
                        continue;
                    }
                }
                if found > SLOTS {
                    return Err(StepError::WallContacts { ball: i, found, capacity: SLOTS, step: step_no });
                }
                open = self.book_changed(i, ri, found, step_no, open, ch)?;
            }
            a0 = a1;
        }
        self.n_wall_open = open;
        self.counters.open_ball_wall = open as u64;
        Ok(())
    }

    /// The general booking of ball i's mesh contacts, the first `found` of `MeshWalls::found` (a
    /// query's or a certificate's answer), when its slots change: contacts whose key is gone end
    /// (their collision counted), each contact to the slot holding its key, else the lowest free
    /// one, then the open ones in slot order after the `open` already booked; returns the new
    /// count. Out of line: it runs when a contact opens or closes (and the count stays in a
    /// register in the caller's loop: no reference to it escapes).
    #[cold]
    #[inline(never)]
    fn book_changed(&mut self, i: usize, ri: f64, found: usize, step_no: u64, mut open: usize, ch: &mut Channels) -> Result<usize, StepError> {
        let carry = self.mesh.carry;
        let (law, b, w, ms) = (&self.laws.ball_wall, &self.balls, &mut self.walls, &mut self.mesh);
        let cs = &mut ms.found[..found];
        // The slots change: the certificate's booking must be checked again.
        ms.cert_fast[i] = NO_SLOT;
        cs.sort_unstable_by_key(|c| c.history_key(carry));
        // Contacts whose key is gone end (their collision is counted).
        for s in 0..SLOTS {
            if w.active[i][s] && !cs.iter().any(|c| c.history_key(carry) == ms.key[i][s]) {
                w.active[i][s] = false;
                ch.spring_term += law.separate(&w.history[i][s]).spring_term;
                self.collision_log.end_wall(&mut self.collisions.ball_wall, &w.collision[i][s], step_no, i, s);
                w.history[i][s] = L::History::default();
            }
        }
        // Each contact to its slot: the one holding its key, else the lowest free one.
        let mut at: [Option<(f64, Vec3)>; SLOTS] = [None; SLOTS];
        for c in cs.iter() {
            let delta = ri - c.distance;
            if !(delta < ri) {
                return Err(StepError::Escaped { ball: i, step: step_no });
            }
            let k = c.history_key(carry);
            let s = match (0..SLOTS).find(|&s| w.active[i][s] && ms.key[i][s] == k) {
                Some(s) => s,
                None => {
                    // A free slot exists: at most SLOTS contacts, and the gone ones ended.
                    let s = (0..SLOTS).find(|&s| !w.active[i][s]).unwrap_or(0);
                    w.active[i][s] = true;
                    ms.key[i][s] = k;
                    w.history[i][s] = L::History::default();
                    w.collision[i][s] = self.collision_log.open_wall(step_no, b, i, c.normal, self.jar_drift_velocity);
                    s
                }
            };
            at[s] = Some((delta, c.normal));
        }
        for (s, a) in at.iter().enumerate() {
            if let Some((delta, nrm)) = *a {
                push_open(&mut self.wall_open, &mut self.wall_delta, &mut self.wall_normal, &mut open, wall_key(i, s), delta, nrm);
            }
        }
        Ok(open)
    }
}

/// The query of ball i at p (jar frame) with radius ri, when no certificate answers: the list
/// rebuilt first if stale or past [`REBUILD_AT`] of the skin, then the cheap reject (None: clear
/// of the mesh, no contact open), else the query over the list's head (or the grid's cell) and
/// its certificate kept. Out of line: the hot path of the wall tests stays compact (callgrind,
/// L1 instruction misses; see the commit).
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn query_ball<const N: usize>(mesh: &dyn WallMesh, ms: &mut MeshWalls<N>, i: usize, p: Vec3, ri: f64, skin: f64, stale: bool, open: bool) -> Option<usize> {
    let mut moved2 = (p - ms.built_at.get(i)).norm2();
    if stale || !(moved2 <= REBUILD_AT * REBUILD_AT * skin * skin) {
        ms.built_at.set(i, p);
        moved2 = 0.0;
        let (len, clear2) = match mesh.near_triangles(p, ri + skin, &mut ms.list[i], &mut ms.lower[i]) {
            Some((k, d)) if d > ri => (k as u8, (d - ri) * (d - ri)),
            Some((k, _)) => (k as u8, -1.0),
            None => (OVERFLOW, -1.0),
        };
        if len != OVERFLOW {
            sort_by_lower(&mut ms.list[i][..len as usize], &mut ms.lower[i][..len as usize]);
        }
        ms.len[i] = len;
        ms.clear2[i] = clear2;
        // Clear of the whole mesh within D − r (≤ the skin): a certificate of
        // no contact, read by the W-ball pass.
        ms.cert_at.set(i, p, if clear2 > 0.0 { sqrt(clear2.min(skin * skin)) } else { 0.0 }, true);
        ms.cert_at.watch(i, &[[0.0, 0.0, 0.0, f64::INFINITY]; WATCHED], 0.0, 0.0);
        ms.cert_tag[i] = CertTag::NONE;
        ms.cert_fast[i] = NO_SLOT;
    }
    let len = ms.len[i];
    // Cheap reject: still clear of the whole mesh (an empty list is clear for
    // the skin).
    if moved2 < ms.clear2[i] && !open {
        return None;
    }
    if len == OVERFLOW || skin == 0.0 {
        Some(mesh.contacts(p, ri, &mut ms.found))
    } else {
        // Only the triangles that were nearer than r + the distance moved can
        // touch: the head of the sorted list.
        let reach = ((ri + sqrt(moved2)) as f32) * (1.0 + 2.4e-7);
        let l = len as usize;
        let (list, lower) = (&ms.list[i][..l], &ms.lower[i][..l]);
        // With the history per patch, a face contact is its flat face's across seams (the
        // same distance and normal on either side; the key is the patch).
        let seams = ms.carry == HistoryCarry::WithinPatch;
        let (found, cert) = query_list(mesh, list, lower, reach, sqrt(moved2), skin, seams, p, ri, &mut ms.found);
        let off = ms.cert_at.set(i, p, cert.rho, cert.face == NO_FACE);
        ms.cert_at.watch(i, &cert.watch, cert.rho, off);
        ms.cert_tag[i] = CertTag { face: cert.face, face2: cert.face2 };
        ms.cert_fast[i] = NO_SLOT;
        if cert.face != NO_FACE {
            ms.cert_plane[i] = CertPlane(mesh.plane(cert.face));
            ms.cert_patch[i] = ms.found[0].patch;
        }
        if cert.face2 != NO_FACE {
            ms.cert_plane2[i] = mesh.plane(cert.face2);
            ms.cert_patch2[i] = ms.found[1].patch;
        }
        Some(found)
    }
}

/// `cert_fast` of a certificate not booked yet.
const NO_SLOT: u8 = u8::MAX;

/// The plane (n, n·v0) of a certificate's face contact, the mesh's (when [`CertTag::face`] is
/// not `NO_FACE`): a half cache line per ball.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct CertPlane([f64; 4]);

/// The rest of a certificate: its answer.
#[derive(Clone, Copy)]
struct CertTag {
    /// The face contact's triangle (`NO_FACE`: no contact), and a second one's, of another
    /// patch (`NO_FACE`: none; its plane and patch in `cert_plane2`, `cert_patch2`).
    face: u32,
    face2: u32,
}

impl CertTag {
    const NONE: CertTag = CertTag { face: NO_FACE, face2: NO_FACE };
}

/// Where each ball's last certificate was given, how far it holds and its watched planes, in
/// f32, one array per quantity: read W balls at a time for every ball, every step
/// ([`CertBalls::lanes`]). `at`: the centre c, the certificate's centre p rounded to f32, and
/// ±ρ'² rounded down, ρ' = ρ − |p − c| (1 + 1e-6) (within ρ' of c is within ρ of p), + when
/// the answer is no contact (the pass skips the ball then), − otherwise (−0: none). `watch`:
/// the watched planes [w, m] ([`WallMesh::certify`]), m lowered for the rounding of w and
/// rounded down, so that w·d < m implies the f64 test; w = 0, m = ∞: not used.
pub(super) struct CertBalls<const N: usize> {
    at: Quads<N>,
    watch: [Quads<N>; WATCHED],
}

/// Four f32 per ball, an array each.
#[repr(C)]
struct Quads<const N: usize> {
    x: [f32; N],
    _pad_x: Pad,
    y: [f32; N],
    _pad_y: Pad,
    z: [f32; N],
    _pad_z: Pad,
    w: [f32; N],
    _pad_w: Pad,
}

impl<const N: usize> Quads<N> {
    /// (0, 0, 0, w) for every ball.
    const fn zero_and(w: f32) -> Self {
        Quads { x: [0.0; N], _pad_x: Pad::LINE, y: [0.0; N], _pad_y: Pad::LINE, z: [0.0; N], _pad_z: Pad::LINE, w: [w; N], _pad_w: Pad::LINE }
    }

    #[inline(always)]
    fn set(&mut self, i: usize, [x, y, z, w]: [f32; 4]) {
        (self.x[i], self.y[i], self.z[i], self.w[i]) = (x, y, z, w);
    }
}

impl<const N: usize> CertBalls<N> {
    const NONE: Self = CertBalls { at: Quads::zero_and(-0.0), watch: [const { Quads::zero_and(f32::INFINITY) }; WATCHED] };

    /// Keeps ball i's certificate given at p for ρ (0: none); returns |p − c| (1 + 1e-6), the
    /// offset its watched planes allow for. Within ρ_c = ρ − that of c is within ρ of p; the
    /// pass's f32 test ([`CertBalls::within`]) holds within ρ₃₂² (1 − 3.01 u) of c, ρ₃₂ =
    /// ρ_c (1 − 4u) − 1.75 u |c|∞ (0 below 1e-15 m: no certificate).
    fn set(&mut self, i: usize, p: Vec3, rho: f64, no_contact: bool) -> f64 {
        let c = [p.x as f32, p.y as f32, p.z as f32];
        let off = (p - Vec3::new(c[0] as f64, c[1] as f64, c[2] as f64)).norm() * (1.0 + 1e-6);
        let rho_32 = (rho - off) * (1.0 - 4.0 * U32) - 1.75 * U32 * abs_max(c);
        let r2 = if rho_32 > 1e-15 { f32_below(rho_32 * rho_32 * (1.0 - 3.01 * U32)) } else { 0.0 };
        self.at.set(i, [c[0], c[1], c[2], if no_contact { r2 } else { -r2 }]);
        off
    }

    /// Keeps ball i's watched planes `watch` ([w, m], m = ∞: not used) of a certificate of ρ
    /// given at a centre p whose f32 rounding c is `off` away (after [`CertBalls::set`]): in
    /// reals, w₃₂·(P − c) < m − off − 2e-7 ρ keeps w·(P − p) < m, as w·(c − p) ≤ off and, for
    /// |P − c| < ρ, (w − w₃₂)·(P − c) ≤ 2⁻²⁴ |w|₁ ρ < 1.1e-7 ρ. The pass evaluates w₃₂·d̂ in f32
    /// ([`CertBalls::within`]), which lowers the bound by u (7 ρ_c + 1.8 |c|∞); rounded down.
    fn watch(&mut self, i: usize, watch: &[[f64; 4]; WATCHED], rho: f64, off: f64) {
        let c = [self.at.x[i], self.at.y[i], self.at.z[i]];
        let slack = off + 2e-7 * rho + U32 * (7.0 * (rho - off).max(0.0) + 1.8 * abs_max(c));
        for (g, &[wx, wy, wz, m]) in self.watch.iter_mut().zip(watch) {
            g.set(i, if m == f64::INFINITY { [0.0, 0.0, 0.0, f32::INFINITY] } else { [wx as f32, wy as f32, wz as f32, f32_below(m - slack)] });
        }
    }

    /// Whether ball i, at P = `p` (jar frame, f64), is within its certificate, and whether that
    /// is one of no contact: in f32, d̂ = fl(fl(P) − c), |d̂|² < |r2| and w·d̂ < m for each watched
    /// plane (r2 > 0 too for the second). The f32 evaluation errs by at most u = 2⁻²⁴ (rounded up
    /// to 6e-8) per operation: |d̂ − (P − c)|∞ ≤ u (1.001 |P|∞ + |d|∞), and the computed sums
    /// of three products by 3.01 u of their terms' magnitudes; the thresholds
    /// ([`CertBalls::set`], [`CertBalls::watch`]) are lowered by these bounds, so a ball found
    /// within is within its certificate in reals. [`CertBalls::within8`] evaluates the same
    /// operations on eight balls side by side (the same results).
    #[inline(always)]
    fn within(&self, i: usize, p: [f64; 3]) -> (bool, bool) {
        let d = [p[0] as f32 - self.at.x[i], p[1] as f32 - self.at.y[i], p[2] as f32 - self.at.z[i]];
        let r2 = self.at.w[i];
        let mut within = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < r2.abs();
        for g in &self.watch {
            within &= g.x[i] * d[0] + g.y[i] * d[1] + g.z[i] * d[2] < g.w[i];
        }
        (within, within && r2 > 0.0)
    }

    /// [`CertBalls::within`] of balls a … a + 7 (bit l: ball a + l), in one AVX register of
    /// eight f32 lanes: the same IEEE operations in the same order (f64 subtraction, rounding
    /// to f32, f32 products and sums; no fused multiply-add). Only inlined into code compiled
    /// with AVX (the AVX2 and AVX-512 steps).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn within8(&self, pos: &Axes<N>, x_jar: Vec3, a: usize) -> (u32, u32) {
        use core::arch::x86_64::*;
        let at = &self.at;
        // SAFETY: every load reads 8 (or 4) elements of a bounds-checked slice of 8;
        // AVX is enabled in the steps this is inlined into (the caller's `W == 4`).
        #[allow(unsafe_code)]
        unsafe {
            // (Macros, not closures: a closure is not inlined with the step's AVX.)
            macro_rules! f32s {
                ($v:expr, $o:expr) => {{
                    let v = &$v[a..a + 8];
                    let lo = _mm256_cvtpd_ps(_mm256_sub_pd(_mm256_loadu_pd(v.as_ptr()), _mm256_set1_pd($o)));
                    let hi = _mm256_cvtpd_ps(_mm256_sub_pd(_mm256_loadu_pd(v[4..].as_ptr()), _mm256_set1_pd($o)));
                    _mm256_set_m128(hi, lo)
                }};
            }
            macro_rules! ld {
                ($v:expr) => {
                    _mm256_loadu_ps($v[a..a + 8].as_ptr())
                };
            }
            let dx = _mm256_sub_ps(f32s!(pos.x, x_jar.x), ld!(at.x));
            let dy = _mm256_sub_ps(f32s!(pos.y, x_jar.y), ld!(at.y));
            let dz = _mm256_sub_ps(f32s!(pos.z, x_jar.z), ld!(at.z));
            macro_rules! dot {
                ($x:expr, $y:expr, $z:expr) => {
                    _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps($x, dx), _mm256_mul_ps($y, dy)), _mm256_mul_ps($z, dz))
                };
            }
            let r2 = ld!(at.w);
            let abs = _mm256_and_ps(r2, _mm256_castsi256_ps(_mm256_set1_epi32(i32::MAX)));
            let mut within = _mm256_cmp_ps::<_CMP_LT_OQ>(dot!(dx, dy, dz), abs);
            for g in &self.watch {
                within = _mm256_and_ps(within, _mm256_cmp_ps::<_CMP_LT_OQ>(dot!(ld!(g.x), ld!(g.y), ld!(g.z)), ld!(g.w)));
            }
            let quiet = _mm256_and_ps(within, _mm256_cmp_ps::<_CMP_GT_OQ>(r2, _mm256_setzero_ps()));
            (_mm256_movemask_ps(within) as u32, _mm256_movemask_ps(quiet) as u32)
        }
    }
}

/// u: the relative rounding of one f32 operation, 2⁻²⁴ = 5.96e-8, rounded up.
const U32: f64 = 6.0e-8;

/// max(|x|, |y|, |z|) [m].
fn abs_max(c: [f32; 3]) -> f64 {
    (c[0].abs().max(c[1].abs()).max(c[2].abs())) as f64
}

/// The largest f32 ≤ x (finite x).
fn f32_below(x: f64) -> f32 {
    let y = x as f32;
    if (y as f64) <= x { y } else { y.next_down() }
}

/// A certified answer of [`query_list`]: ρ [m] (0: none), the watched plane [w, m] (module doc
/// of [`WallMesh::certify`]), the face contacts' triangles (`NO_FACE`: none), those of out[0]
/// and out[1].
struct Cert {
    rho: f64,
    watch: [[f64; 4]; WATCHED],
    face: u32,
    face2: u32,
}

/// The query over the head of a per-ball list (the entries whose lower bound is below `reach`),
/// and, when its answer is no contact or one face contact, how far that answer holds
/// ([`WallMesh::certify`]).
#[inline]
#[allow(clippy::too_many_arguments)]
fn query_list(mesh: &dyn WallMesh, list: &[u32], lower: &[f32], reach: f32, moved: f64, skin: f64, seams: bool, p: Vec3, r: f64, out: &mut [MeshContact]) -> (usize, Cert) {
    let cap = CERT_CAP * skin;
    let mut head = 0;
    while head < list.len() && lower[head] < reach {
        head += 1;
    }
    let cand = &list[..head];
    let found = mesh.contacts_among(cand, p, r, out);
    let none = Cert { rho: 0.0, watch: [[0.0; 4]; WATCHED], face: NO_FACE, face2: NO_FACE };
    // No contact, or one or two face contacts (one per patch): their entries in the list.
    if found > 2 || out[..found].iter().any(|c| c.region != Region::Face) {
        return (found, none);
    }
    let mut faces = [0usize; 2];
    for (k, c) in out[..found].iter().enumerate() {
        match cand.iter().position(|&t| t == c.triangle) {
            Some(j) => faces[k] = j,
            None => return (found, none),
        }
    }
    let faces = &faces[..found];
    // Over the entries that can enter the head while the centre moves less than `cap` from
    // here (the head grows with the distance moved from the list's build); ρ ≤ `cap`.
    let reach_cert = ((r + moved + 1.01 * cap) as f32) * (1.0 + 2.4e-7);
    let mut end = head;
    while end < list.len() && lower[end] < reach_cert {
        end += 1;
    }
    // Within ρ ≤ 0.99 (skin − moved) the centre stays within the skin of the list's build: every
    // triangle within r of it is listed, and those past `end` are farther than r (the rest are
    // rejected by the query's tests anyway).
    let rho_max = cap.min(0.99 * (skin - moved));
    let (rho, watch) = mesh.certify(&list[..end], &lower[..end], moved, rho_max, faces, seams, p, r);
    let face = |k: usize| faces.get(k).map_or(NO_FACE, |&j| list[j]);
    (found, Cert { rho: rho.min(rho_max), watch, face: face(0), face2: face(1) })
}

/// Insertion sort of a per-ball list by its lower bounds (at most [`MESH_LIST`], at rebuilds).
fn sort_by_lower(list: &mut [u32], lower: &mut [f32]) {
    for k in 1..list.len() {
        let mut j = k;
        while j > 0 && lower[j - 1] > lower[j] {
            list.swap(j - 1, j);
            lower.swap(j - 1, j);
            j -= 1;
        }
    }
}
