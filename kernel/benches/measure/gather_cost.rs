//! How fast two balls' state reaches eight lanes on this CPU: the open ball–ball contacts of a
//! driven state, per contact the twenty values the pair laws' kinematics read (position,
//! velocity and angular velocity of both balls, per axis, and both radii), gathered from the
//! world's per-axis ball arrays
//!
//! - `loads`: one load per lane, as the world's stage does (`lanes_io::gather`, `fw`), and
//! - `vgather`: AVX-512's `vgatherdpd` (`_mm512_i32gather_pd`), eight lanes per instruction,
//!   the ball indices split from the keys in a vector register,
//!
//! each summed into lanes (x_i − x_j and so on, squared) so that nothing is left out. Both read
//! the same values (the program checks that both sums are the same bits). ns per open contact,
//! the best of ROUNDS rounds of REPS passes over the contacts, the two interleaved. (Alone the
//! gathers win; inside the pair laws' stage they lost: see the note in `pair_laws`,
//! `src/world/ball_ball.rs`.)
//!
//! Usage: `chrt -f 50 taskset -c 1 cargo run --release -p millstone-kernel --features measure
//! --example gather_cost -- [CASES] [REPS] [ROUNDS]` (CASES any of `abc`, default `bc`; REPS
//! default 200; ROUNDS default 20). Needs a CPU with AVX-512 F.
#[path = "../common/mod.rs"]
mod common;

use millstone_kernel::contacts::{key_i, key_j, pair_key};
use millstone_kernel::state::Balls;
use std::time::Instant;

type B1024 = Balls<1024>;

/// The open contacts' keys (i < j, in key order) of the balls' state.
fn open_keys(b: &B1024) -> Vec<u32> {
    common::pairs_within(b, 0.0).into_iter().filter(|p| p.2).map(|(i, j, _)| pair_key(i, j)).collect()
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;
    use core::arch::x86_64::*;

    /// Σ over the contacts of the squared differences of the twenty values, per lane.
    #[target_feature(enable = "avx512f,avx2")]
    pub fn loads(b: &B1024, keys: &[u32]) -> [f64; 8] {
        let mut acc = _mm512_setzero_pd();
        for c in keys.chunks_exact(8) {
            let i: [usize; 8] = core::array::from_fn(|l| key_i(c[l]));
            let j: [usize; 8] = core::array::from_fn(|l| key_j(c[l]));
            for a in [&b.position, &b.velocity, &b.angular_velocity] {
                for axis in [&a.x, &a.y, &a.z] {
                    let d: [f64; 8] = core::array::from_fn(|l| axis[i[l]] - axis[j[l]]);
                    // SAFETY: d is eight f64.
                    let d = unsafe { _mm512_loadu_pd(d.as_ptr()) };
                    acc = _mm512_add_pd(acc, _mm512_mul_pd(d, d));
                }
            }
            let r: [f64; 8] = core::array::from_fn(|l| b.radius[i[l]] + b.radius[j[l]]);
            // SAFETY: r is eight f64.
            acc = _mm512_add_pd(acc, unsafe { _mm512_loadu_pd(r.as_ptr()) });
        }
        let mut out = [0.0; 8];
        // SAFETY: out is eight f64.
        unsafe { _mm512_storeu_pd(out.as_mut_ptr(), acc) };
        out
    }

    /// [`loads`] with `vgatherdpd`.
    #[target_feature(enable = "avx512f,avx2")]
    pub fn vgather(b: &B1024, keys: &[u32]) -> [f64; 8] {
        let mut acc = _mm512_setzero_pd();
        for c in keys.chunks_exact(8) {
            // SAFETY: c is eight u32; every index is a ball < b.len ≤ 1024, inside each array.
            unsafe {
                let k = _mm256_loadu_si256(c.as_ptr() as *const __m256i);
                let i = _mm256_srli_epi32::<KEY_SHIFT>(k);
                let j = _mm256_and_si256(k, _mm256_set1_epi32(KEY_MASK as i32));
                for a in [&b.position, &b.velocity, &b.angular_velocity] {
                    for axis in [&a.x, &a.y, &a.z] {
                        let p = axis.as_ptr();
                        let d = _mm512_sub_pd(_mm512_i32gather_pd::<8>(i, p), _mm512_i32gather_pd::<8>(j, p));
                        acc = _mm512_add_pd(acc, _mm512_mul_pd(d, d));
                    }
                }
                let p = b.radius.as_ptr();
                acc = _mm512_add_pd(acc, _mm512_add_pd(_mm512_i32gather_pd::<8>(i, p), _mm512_i32gather_pd::<8>(j, p)));
            }
        }
        let mut out = [0.0; 8];
        // SAFETY: out is eight f64.
        unsafe { _mm512_storeu_pd(out.as_mut_ptr(), acc) };
        out
    }

    /// The key's layout (`contacts::pair_key`): i in the high bits, j in the low.
    pub const KEY_SHIFT: i32 = 16;
    pub const KEY_MASK: u32 = 0xffff;
}

fn main() {
    #[cfg(target_arch = "x86_64")]
    std::thread::Builder::new()
        .stack_size(512 << 20)
        .spawn(|| {
            use x86::*;
            assert!(std::arch::is_x86_feature_detected!("avx512f"), "gather_cost needs a CPU with AVX-512 F");
            let args: Vec<String> = std::env::args().collect();
            let which = args.get(1).cloned().unwrap_or_else(|| "bc".into());
            let reps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
            let rounds: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(20);
            for (k, case) in common::CASES.iter().enumerate() {
                let tag = ["a", "b", "c"][k];
                if !which.contains(tag) {
                    continue;
                }
                let w = common::driven_cached(case, tag);
                let b = w.balls();
                let mut keys = open_keys(b);
                keys.truncate(keys.len() / 8 * 8);
                if keys.is_empty() {
                    println!("{}: fewer than eight open contacts, nothing to time", case.name);
                    continue;
                }
                for &key in &keys {
                    assert_eq!(((key >> KEY_SHIFT) as usize, (key & KEY_MASK) as usize), (key_i(key), key_j(key)), "the key layout changed");
                }
                // SAFETY (both calls): the CPU has AVX-512 F (asserted above).
                let (s_l, s_g) = unsafe { (loads(b, &keys), vgather(b, &keys)) };
                assert_eq!(s_l.map(f64::to_bits), s_g.map(f64::to_bits), "the two gathers read different values");
                let mut best = [f64::INFINITY; 2];
                for _ in 0..rounds {
                    for (v, f) in [loads as unsafe fn(&B1024, &[u32]) -> [f64; 8], vgather].into_iter().enumerate() {
                        let t = Instant::now();
                        for _ in 0..reps {
                            // SAFETY: as above.
                            std::hint::black_box(unsafe { f(std::hint::black_box(b), std::hint::black_box(&keys)) });
                        }
                        best[v] = best[v].min(t.elapsed().as_secs_f64() * 1e9 / (reps * keys.len()) as f64);
                    }
                }
                println!(
                    "{}: {} open contacts; twenty values per contact into eight lanes, ns per contact (best of {rounds} rounds of {reps} passes): loads {:.2}, vgatherdpd {:.2}, vgatherdpd / loads {:.2}",
                    case.name,
                    keys.len(),
                    best[0],
                    best[1],
                    best[1] / best[0]
                );
            }
        })
        .unwrap()
        .join()
        .unwrap();
}
