//! Contacts side by side: the lane types the contact pipeline evaluates laws on.
//!
//! An `…X<W>` value holds one field of W contacts (W = 4 or 8) in the W lanes of an [`F<W>`]:
//! plain `[f64; W]` arrays whose element-wise operations the compiler turns into vector
//! instructions of the path the step runs on ([`crate::simd`]: one AVX-512 register of eight
//! lanes, one AVX2 register of four, two SSE2 registers on a baseline x86-64, scalar code
//! elsewhere). Every lane operation is the IEEE operation of the scalar code, in the same
//! order (sums associate as [`Vec3::dot`] does, no fused multiply-add), and square roots and
//! divisions are correctly rounded on every path: a lane gives the same bits as the scalar law
//! on the same contact, for any W. Branches become selects: both sides are computed and the
//! lane's own side is kept (test `conformance::lanes_match_scalar_bit_for_bit`, on every path).
//!
//! After Box2D v3's wide contact constraints (`b2FloatW`, one lane per contact).

use super::{CohesionOutput, ContactOutput, Kinematics, NormalOutput, RollingOutput, TangentialOutput};
use crate::math::{sqrt, Vec3};
use core::ops::{Add, AddAssign, BitAnd, BitOr, BitXor, Div, Mul, Not, Sub};

/// Lanes per chunk of the four-lane paths, and the unit of every per-lane sum and of the
/// ledger scratch ([`crate::contacts::ScratchX4`]): an eight-lane chunk is two of them.
pub const LANES: usize = 4;

/// `[f(0), …, f(W − 1)]`, as a loop of constant length the compiler unrolls into straight
/// code (`core::array::from_fn` does not always: measured, its loop kept the lanes in memory).
#[inline(always)]
pub fn arr<T: Copy, const W: usize>(mut f: impl FnMut(usize) -> T) -> [T; W] {
    let mut r = [f(0); W];
    for l in 1..W {
        r[l] = f(l);
    }
    r
}

/// `[f(0), f(1), f(2), f(3)]`.
#[inline(always)]
pub fn arr4<T: Copy>(f: impl FnMut(usize) -> T) -> [T; 4] {
    arr(f)
}

/// Lane l of `f(l)` for l = 0 … W − 1.
#[inline(always)]
pub fn fw<const W: usize>(f: impl FnMut(usize) -> f64) -> F<W> {
    F(arr(f))
}

/// [`fw`] of four lanes.
#[inline(always)]
pub fn f4(f: impl FnMut(usize) -> f64) -> F4 {
    fw(f)
}

/// W f64 lanes. Comparisons return lane masks: all 64 bits set where true, +0 where false
/// (what SSE/AVX comparisons give); [`F::blend`], [`F::any`] and [`F::move_mask`] read a mask's
/// sign bits.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct F<const W: usize>(pub [f64; W]);

/// Four lanes.
pub type F4 = F<4>;
/// Eight lanes.
pub type F8 = F<8>;

const TRUE: f64 = f64::from_bits(u64::MAX);

impl<const W: usize> Default for F<W> {
    #[inline(always)]
    fn default() -> Self {
        F::ZERO
    }
}

impl<const W: usize> From<[f64; W]> for F<W> {
    #[inline(always)]
    fn from(a: [f64; W]) -> Self {
        F(a)
    }
}

/// The instruction set behind a lane width on x86-64: two lanes are one SSE2 register (the
/// baseline path), four one AVX register (the AVX2 path, and the AVX-512 path's four-lane
/// sums), eight one AVX-512 register (the AVX-512 path). Each operation below is one
/// intrinsic of that width, so the lanes never depend on the auto-vectoriser: written as loops
/// over `[f64; W]` the AVX2 step kept 611 scalar arithmetic instructions among 830 packed ones,
/// and the selects became branches (objdump of `step_avx2`; 15.8k against main's 10.4k
/// instructions per step of case (a), callgrind).
///
/// F<4> and F<8> operations therefore run only inside code compiled for their path (the step's
/// `#[target_feature]` functions and [`crate::simd::SimdPath::run`]), where the intrinsics are
/// inlined; other widths, and other targets, use the loops.
#[cfg(target_arch = "x86_64")]
mod isa {
    use super::F;
    use core::arch::x86_64::{__m128d, __m256d, __m512d};

    /// The lanes as the vector of their width (W = 2, 4, 8 respectively; F is at least as
    /// large, so the read stays inside it).
    #[inline(always)]
    pub(super) fn x2<const W: usize>(a: &F<W>) -> __m128d {
        const { assert!(size_of::<F<W>>() >= size_of::<__m128d>()) };
        // SAFETY: F<W> is at least 16 bytes (its alignment is 32), read unaligned.
        #[allow(unsafe_code)]
        unsafe {
            core::ptr::read_unaligned(a.0.as_ptr() as *const __m128d)
        }
    }
    #[inline(always)]
    pub(super) fn x4<const W: usize>(a: &F<W>) -> __m256d {
        // SAFETY: called for W ≥ 4 only (F<W> is at least 32 bytes), read unaligned.
        #[allow(unsafe_code)]
        unsafe {
            core::ptr::read_unaligned(a.0.as_ptr() as *const __m256d)
        }
    }
    #[inline(always)]
    pub(super) fn x8<const W: usize>(a: &F<W>) -> __m512d {
        // SAFETY: called for W = 8 only, read unaligned.
        #[allow(unsafe_code)]
        unsafe {
            core::ptr::read_unaligned(a.0.as_ptr() as *const __m512d)
        }
    }
    /// A vector of W lanes (its width W × 8 bytes) back into lanes.
    #[inline(always)]
    pub(super) fn lanes<const W: usize, T: Copy>(v: T) -> F<W> {
        let mut r = F([0.0; W]);
        // SAFETY: called with T the vector of exactly W lanes; written unaligned.
        #[allow(unsafe_code)]
        unsafe {
            core::ptr::write_unaligned(r.0.as_mut_ptr() as *mut T, v)
        };
        r
    }
}

/// `$sse`, `$avx`, `$avx512` of the operands' vectors for W = 2, 4, 8 on x86-64; else `$e`.
macro_rules! by_width {
    ($W:ident, ($($x:ident),*), $sse:expr, $avx:expr, $avx512:expr, $e:expr) => {{
        #[cfg(not(target_arch = "x86_64"))]
        let _ = ($(&$x),*);
        #[cfg(target_arch = "x86_64")]
        // SAFETY: W = 2 needs SSE2 (every x86-64); W = 4 AVX and W = 8 AVX-512 F/DQ, which the
        // code these operations are inlined into is compiled for (module `isa`).
        #[allow(unsafe_code, unused_unsafe)]
        unsafe {
            use core::arch::x86_64::*;
            if $W == 2 {
                $(let $x = isa::x2(&$x);)*
                return isa::lanes::<$W, _>($sse);
            }
            if $W == 4 {
                $(let $x = isa::x4(&$x);)*
                return isa::lanes::<$W, _>($avx);
            }
            if $W == 8 {
                $(let $x = isa::x8(&$x);)*
                return isa::lanes::<$W, _>($avx512);
            }
        }
        $e
    }};
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, |$a:ident, $b:ident| $e:expr, $sse:ident, $avx:ident, $avx512:ident) => {
        impl<const W: usize> $tr for F<W> {
            type Output = F<W>;
            #[inline(always)]
            fn $f(self, o: F<W>) -> F<W> {
                let (x, y) = (self, o);
                by_width!(W, (x, y), $sse(x, y), $avx(x, y), $avx512(x, y), {
                    let mut r = self.0;
                    for l in 0..W {
                        let ($a, $b) = (self.0[l], o.0[l]);
                        r[l] = $e;
                    }
                    F(r)
                })
            }
        }
    };
}
lane_op!(Add, add, |a, b| a + b, _mm_add_pd, _mm256_add_pd, _mm512_add_pd);
lane_op!(Sub, sub, |a, b| a - b, _mm_sub_pd, _mm256_sub_pd, _mm512_sub_pd);
lane_op!(Mul, mul, |a, b| a * b, _mm_mul_pd, _mm256_mul_pd, _mm512_mul_pd);
lane_op!(Div, div, |a, b| a / b, _mm_div_pd, _mm256_div_pd, _mm512_div_pd);
lane_op!(BitAnd, bitand, |a, b| f64::from_bits(a.to_bits() & b.to_bits()), _mm_and_pd, _mm256_and_pd, _mm512_and_pd);
lane_op!(BitOr, bitor, |a, b| f64::from_bits(a.to_bits() | b.to_bits()), _mm_or_pd, _mm256_or_pd, _mm512_or_pd);
lane_op!(BitXor, bitxor, |a, b| f64::from_bits(a.to_bits() ^ b.to_bits()), _mm_xor_pd, _mm256_xor_pd, _mm512_xor_pd);

impl<const W: usize> AddAssign for F<W> {
    #[inline(always)]
    fn add_assign(&mut self, o: F<W>) {
        *self = *self + o;
    }
}

impl<const W: usize> Not for F<W> {
    type Output = F<W>;
    /// Every bit flipped (of a mask: its complement).
    #[inline(always)]
    fn not(self) -> F<W> {
        self ^ F::splat(TRUE)
    }
}

/// A lane mask of `a $op b` (false where either is NaN: the ordered, quiet predicates).
macro_rules! lane_cmp {
    ($f:ident, $op:tt, $sse:ident, $pred:ident) => {
        /// A lane mask of `self $op o` (false where either is NaN).
        #[inline(always)]
        pub fn $f(self, o: F<W>) -> F<W> {
            let (x, y) = (self, o);
            by_width!(
                W,
                (x, y),
                $sse(x, y),
                _mm256_cmp_pd::<$pred>(x, y),
                _mm512_castsi512_pd(_mm512_movm_epi64(_mm512_cmp_pd_mask::<$pred>(x, y))),
                {
                    let mut r = self.0;
                    for l in 0..W {
                        r[l] = if self.0[l] $op o.0[l] { TRUE } else { 0.0 };
                    }
                    F(r)
                }
            )
        }
    };
}

impl<const W: usize> F<W> {
    pub const ZERO: F<W> = F([0.0; W]);
    pub const ONE: F<W> = F([1.0; W]);

    #[inline(always)]
    pub fn splat(x: f64) -> F<W> {
        F([x; W])
    }
    #[inline(always)]
    pub fn to_array(self) -> [f64; W] {
        self.0
    }
    #[inline(always)]
    pub fn as_array_ref(&self) -> &[f64; W] {
        &self.0
    }
    /// Correctly rounded square root of each lane ([`crate::math::sqrt`]).
    #[inline(always)]
    pub fn sqrt(self) -> F<W> {
        let x = self;
        by_width!(W, (x), _mm_sqrt_pd(x), _mm256_sqrt_pd(x), _mm512_sqrt_pd(x), {
            let mut r = self.0;
            for l in 0..W {
                r[l] = sqrt(self.0[l]);
            }
            F(r)
        })
    }
    /// |x|: the sign bit cleared.
    #[inline(always)]
    pub fn abs(self) -> F<W> {
        self & F::splat(f64::from_bits(!(1 << 63)))
    }
    /// `self < o ? self : o` per lane (SSE's `minpd`: `o` where either is NaN).
    #[inline(always)]
    pub fn min(self, o: F<W>) -> F<W> {
        let (x, y) = (self, o);
        by_width!(W, (x, y), _mm_min_pd(x, y), _mm256_min_pd(x, y), _mm512_min_pd(x, y), {
            let mut r = self.0;
            for l in 0..W {
                r[l] = if self.0[l] < o.0[l] { self.0[l] } else { o.0[l] };
            }
            F(r)
        })
    }
    /// `self > o ? self : o` per lane (SSE's `maxpd`).
    #[inline(always)]
    pub fn max(self, o: F<W>) -> F<W> {
        let (x, y) = (self, o);
        by_width!(W, (x, y), _mm_max_pd(x, y), _mm256_max_pd(x, y), _mm512_max_pd(x, y), {
            let mut r = self.0;
            for l in 0..W {
                r[l] = if self.0[l] > o.0[l] { self.0[l] } else { o.0[l] };
            }
            F(r)
        })
    }
    lane_cmp!(cmp_lt, <, _mm_cmplt_pd, _CMP_LT_OQ);
    lane_cmp!(cmp_le, <=, _mm_cmple_pd, _CMP_LE_OQ);
    lane_cmp!(cmp_gt, >, _mm_cmpgt_pd, _CMP_GT_OQ);
    lane_cmp!(cmp_ge, >=, _mm_cmpge_pd, _CMP_GE_OQ);
    lane_cmp!(cmp_eq, ==, _mm_cmpeq_pd, _CMP_EQ_OQ);
    /// `t` where this mask's sign bit is set, `f` elsewhere.
    #[inline(always)]
    pub fn blend(self, t: F<W>, f: F<W>) -> F<W> {
        let (m, t, f) = (self, t, f);
        by_width!(
            W,
            (m, t, f),
            {
                // SSE2 has no blendv: the sign bit spread over the lane, then and/andnot/or.
                let s = _mm_castsi128_pd(_mm_shuffle_epi32::<0b11_11_01_01>(_mm_srai_epi32::<31>(_mm_castpd_si128(m))));
                _mm_or_pd(_mm_and_pd(s, t), _mm_andnot_pd(s, f))
            },
            _mm256_blendv_pd(f, t, m),
            _mm512_mask_blend_pd(_mm512_movepi64_mask(_mm512_castpd_si512(m)), f, t),
            {
                let mut r = f.0;
                for l in 0..W {
                    if (self.0[l].to_bits() as i64) < 0 {
                        r[l] = t.0[l];
                    }
                }
                F(r)
            }
        )
    }
    /// Bit l: the sign bit of lane l.
    #[inline(always)]
    pub fn move_mask(self) -> u32 {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `by_width!`.
        #[allow(unsafe_code)]
        unsafe {
            use core::arch::x86_64::*;
            if W == 2 {
                return _mm_movemask_pd(isa::x2(&self)) as u32;
            }
            if W == 4 {
                return _mm256_movemask_pd(isa::x4(&self)) as u32;
            }
            if W == 8 {
                return _mm512_movepi64_mask(_mm512_castpd_si512(isa::x8(&self))) as u32;
            }
        }
        let mut m = 0u32;
        for l in 0..W {
            m |= ((self.0[l].to_bits() >> 63) as u32) << l;
        }
        m
    }
    /// Whether any lane of this mask is set (any of its bits).
    #[inline(always)]
    pub fn any(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `by_width!`.
        #[allow(unsafe_code)]
        unsafe {
            use core::arch::x86_64::*;
            if W == 2 {
                let z = _mm_cmpeq_epi8(_mm_castpd_si128(isa::x2(&self)), _mm_setzero_si128());
                return _mm_movemask_epi8(z) != 0xffff;
            }
            if W == 4 {
                let x = _mm256_castpd_si256(isa::x4(&self));
                return _mm256_testz_si256(x, x) == 0;
            }
            if W == 8 {
                let x = _mm512_castpd_si512(isa::x8(&self));
                return _mm512_test_epi64_mask(x, x) != 0;
            }
        }
        let mut m = 0u64;
        for l in 0..W {
            m |= self.0[l].to_bits();
        }
        m != 0
    }
    /// Whether every lane of this mask is set.
    #[inline(always)]
    pub fn all(self) -> bool {
        self.move_mask() == (1u32 << W) - 1
    }
    /// Lanes 4q … 4q + 3 (of eight lanes on x86-64: one 256-bit half of the register).
    #[inline(always)]
    pub fn quarter(self, q: usize) -> F4 {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `by_width!`.
        #[allow(unsafe_code)]
        unsafe {
            use core::arch::x86_64::*;
            if W == 8 {
                let x = isa::x8(&self);
                return isa::lanes::<4, _>(if q == 0 { _mm512_castpd512_pd256(x) } else { _mm512_extractf64x4_pd::<1>(x) });
            }
        }
        f4(|l| self.0[4 * q + l])
    }
    /// Lanes from two four-lane halves: `lo`'s first min(W, 4) − h lanes from lane h on,
    /// then `hi`'s (W = 8: one 512-bit register of the two halves).
    #[inline(always)]
    pub fn join(lo: F4, hi: F4, h: usize) -> F<W> {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `by_width!`.
        #[allow(unsafe_code)]
        unsafe {
            use core::arch::x86_64::*;
            if W == 8 {
                let v = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(isa::x4(&lo)), isa::x4(&hi));
                return isa::lanes::<W, _>(v);
            }
        }
        fw(|l| if l < LANES { lo.0[h + l] } else { hi.0[l - LANES] })
    }
}

/// All bits set where `m` is true: a lane mask as [`F`] comparisons return it.
#[inline(always)]
pub fn mask_from<const W: usize>(m: [bool; W]) -> F<W> {
    fw(|l| if m[l] { TRUE } else { 0.0 })
}

/// Whether lane l of a mask is set.
#[inline(always)]
pub fn mask_lane<const W: usize>(m: F<W>, l: usize) -> bool {
    m.0[l].to_bits() != 0
}

/// −x, IEEE negation (the sign bit flipped, so −(+0) = −0).
#[inline(always)]
pub fn neg<const W: usize>(x: F<W>) -> F<W> {
    x ^ F::splat(-0.0)
}

/// `t` where the mask is set, `f` elsewhere.
#[inline(always)]
pub fn select<const W: usize>(m: F<W>, t: F<W>, f: F<W>) -> F<W> {
    m.blend(t, f)
}

/// A 3-vector per lane.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V<const W: usize> {
    pub x: F<W>,
    pub y: F<W>,
    pub z: F<W>,
}

/// Four lanes.
pub type V4 = V<4>;

impl<const W: usize> V<W> {
    pub const ZERO: V<W> = V { x: F::ZERO, y: F::ZERO, z: F::ZERO };

    #[inline(always)]
    pub fn splat(v: Vec3) -> V<W> {
        V { x: F::splat(v.x), y: F::splat(v.y), z: F::splat(v.z) }
    }
    #[inline(always)]
    pub fn from_lanes(v: [Vec3; W]) -> V<W> {
        V { x: fw(|l| v[l].x), y: fw(|l| v[l].y), z: fw(|l| v[l].z) }
    }
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Vec3 {
        Vec3::new(self.x.0[l], self.y.0[l], self.z.0[l])
    }
    #[inline(always)]
    pub fn lanes(&self) -> [Vec3; W] {
        arr(|l| self.lane(l))
    }
    /// (x o.x + y o.y) + z o.z, as [`Vec3::dot`].
    #[inline(always)]
    pub fn dot(self, o: V<W>) -> F<W> {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn cross(self, o: V<W>) -> V<W> {
        V { x: self.y * o.z - self.z * o.y, y: self.z * o.x - self.x * o.z, z: self.x * o.y - self.y * o.x }
    }
    #[inline(always)]
    pub fn norm2(self) -> F<W> {
        self.dot(self)
    }
    #[inline(always)]
    pub fn scale(self, s: F<W>) -> V<W> {
        V { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    #[inline(always)]
    pub fn add(self, o: V<W>) -> V<W> {
        V { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
    #[inline(always)]
    pub fn sub(self, o: V<W>) -> V<W> {
        V { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
    /// `t` in the lanes where the mask is set, `f` elsewhere.
    #[inline(always)]
    pub fn select(m: F<W>, t: V<W>, f: V<W>) -> V<W> {
        V { x: m.blend(t.x, f.x), y: m.blend(t.y, f.y), z: m.blend(t.z, f.z) }
    }
    /// Lanes 4q … 4q + 3.
    #[inline(always)]
    pub fn quarter(self, q: usize) -> V4 {
        V { x: self.x.quarter(q), y: self.y.quarter(q), z: self.z.quarter(q) }
    }
}

/// [`Kinematics`] of W contacts.
#[derive(Clone, Copy, Debug, Default)]
pub struct KinematicsX<const W: usize> {
    pub delta_n: F<W>,
    pub normal: V<W>,
    pub v_n: F<W>,
    pub v_t: V<W>,
    pub omega_rel: V<W>,
    pub r_eff: F<W>,
    pub m_eff: F<W>,
    pub lever_i: F<W>,
    pub lever_j: F<W>,
    pub inertia_eff: F<W>,
    pub dt: f64,
    pub inv_dt: f64,
}

/// [`KinematicsX`] of four contacts.
pub type KinematicsX4 = KinematicsX<4>;

impl<const W: usize> KinematicsX<W> {
    /// Contact l.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Kinematics {
        Kinematics {
            delta_n: self.delta_n.0[l],
            normal: self.normal.lane(l),
            v_n: self.v_n.0[l],
            v_t: self.v_t.lane(l),
            omega_rel: self.omega_rel.lane(l),
            r_eff: self.r_eff.0[l],
            m_eff: self.m_eff.0[l],
            lever_i: self.lever_i.0[l],
            lever_j: self.lever_j.0[l],
            inertia_eff: self.inertia_eff.0[l],
            dt: self.dt,
            inv_dt: self.inv_dt,
        }
    }
    /// W contacts into lanes (`dt` of the first).
    pub fn from_lanes(k: &[Kinematics; W]) -> KinematicsX<W> {
        let f = |g: fn(&Kinematics) -> f64| fw(|l| g(&k[l]));
        let v = |g: fn(&Kinematics) -> Vec3| V::from_lanes(arr(|l| g(&k[l])));
        KinematicsX {
            delta_n: f(|k| k.delta_n),
            normal: v(|k| k.normal),
            v_n: f(|k| k.v_n),
            v_t: v(|k| k.v_t),
            omega_rel: v(|k| k.omega_rel),
            r_eff: f(|k| k.r_eff),
            m_eff: f(|k| k.m_eff),
            lever_i: f(|k| k.lever_i),
            lever_j: f(|k| k.lever_j),
            inertia_eff: f(|k| k.inertia_eff),
            dt: k[0].dt,
            inv_dt: k[0].inv_dt,
        }
    }
}

/// [`NormalOutput`] of W contacts.
#[derive(Clone, Copy, Debug, Default)]
pub struct NormalOutputX<const W: usize> {
    pub f_elastic: F<W>,
    pub f_damping: F<W>,
    pub contact_radius: F<W>,
    pub sqrt_radius_mass: F<W>,
    pub load: F<W>,
    pub stored: F<W>,
}

/// [`CohesionOutput`] of W contacts.
#[derive(Clone, Copy, Debug, Default)]
pub struct CohesionOutputX<const W: usize> {
    pub f: F<W>,
    pub extra_load: F<W>,
    pub stored: F<W>,
}

/// [`TangentialOutput`] of W contacts (`sliding` as a lane mask).
#[derive(Clone, Copy, Debug, Default)]
pub struct TangentialOutputX<const W: usize> {
    pub force: V<W>,
    pub damping: V<W>,
    pub damping_trial: V<W>,
    pub trial_scale: F<W>,
    pub slip: F<W>,
    pub spring_term: F<W>,
    pub stored: F<W>,
    pub sliding: F<W>,
}

/// [`RollingOutput`] of W contacts.
#[derive(Clone, Copy, Debug, Default)]
pub struct RollingOutputX<const W: usize> {
    pub torque_i: V<W>,
    pub torque_j: V<W>,
}

/// [`ContactOutput`] of W contacts.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactOutputX<const W: usize> {
    pub normal: NormalOutputX<W>,
    pub cohesion: CohesionOutputX<W>,
    pub tangential: TangentialOutputX<W>,
    pub rolling: RollingOutputX<W>,
}

/// The outputs of four contacts.
pub type NormalOutputX4 = NormalOutputX<4>;
pub type CohesionOutputX4 = CohesionOutputX<4>;
pub type TangentialOutputX4 = TangentialOutputX<4>;
pub type RollingOutputX4 = RollingOutputX<4>;
pub type ContactOutputX4 = ContactOutputX<4>;

impl<const W: usize> ContactOutputX<W> {
    /// Total normal force along n [N], as [`ContactOutput::f_normal`].
    #[inline(always)]
    pub fn f_normal(&self) -> F<W> {
        self.normal.f_elastic + self.normal.f_damping + self.cohesion.f
    }
    /// Stored elastic energy [J], as [`ContactOutput::stored`].
    #[inline(always)]
    pub fn stored(&self) -> F<W> {
        self.normal.stored + self.cohesion.stored + self.tangential.stored
    }
}

macro_rules! fw_of {
    ($o:expr, $($f:tt)+) => {
        fw(|l| $o[l].$($f)+)
    };
}
macro_rules! vw_of {
    ($o:expr, $($f:tt)+) => {
        V::from_lanes(arr(|l| $o[l].$($f)+))
    };
}

impl<const W: usize> NormalOutputX<W> {
    pub fn from_lanes(o: &[NormalOutput; W]) -> Self {
        NormalOutputX {
            f_elastic: fw_of!(o, f_elastic),
            f_damping: fw_of!(o, f_damping),
            contact_radius: fw_of!(o, contact_radius),
            sqrt_radius_mass: fw_of!(o, sqrt_radius_mass),
            load: fw_of!(o, load),
            stored: fw_of!(o, stored),
        }
    }
    pub fn lane(&self, l: usize) -> NormalOutput {
        NormalOutput {
            f_elastic: self.f_elastic.0[l],
            f_damping: self.f_damping.0[l],
            contact_radius: self.contact_radius.0[l],
            sqrt_radius_mass: self.sqrt_radius_mass.0[l],
            load: self.load.0[l],
            stored: self.stored.0[l],
        }
    }
}

impl<const W: usize> CohesionOutputX<W> {
    pub fn from_lanes(o: &[CohesionOutput; W]) -> Self {
        CohesionOutputX { f: fw_of!(o, f), extra_load: fw_of!(o, extra_load), stored: fw_of!(o, stored) }
    }
}

impl<const W: usize> TangentialOutputX<W> {
    pub fn from_lanes(o: &[TangentialOutput; W]) -> Self {
        TangentialOutputX {
            force: vw_of!(o, force),
            damping: vw_of!(o, damping),
            damping_trial: vw_of!(o, damping_trial),
            trial_scale: fw_of!(o, trial_scale),
            slip: fw_of!(o, slip),
            spring_term: fw_of!(o, spring_term),
            stored: fw_of!(o, stored),
            sliding: mask_from(arr(|l| o[l].sliding)),
        }
    }
}

impl<const W: usize> RollingOutputX<W> {
    pub fn from_lanes(o: &[RollingOutput; W]) -> Self {
        RollingOutputX { torque_i: vw_of!(o, torque_i), torque_j: vw_of!(o, torque_j) }
    }
}

impl<const W: usize> ContactOutputX<W> {
    pub fn from_lanes(o: &[ContactOutput; W]) -> Self {
        ContactOutputX {
            normal: NormalOutputX::from_lanes(&arr(|l| o[l].normal)),
            cohesion: CohesionOutputX::from_lanes(&arr(|l| o[l].cohesion)),
            tangential: TangentialOutputX::from_lanes(&arr(|l| o[l].tangential)),
            rolling: RollingOutputX::from_lanes(&arr(|l| o[l].rolling)),
        }
    }
    /// Contact l.
    pub fn lane(&self, l: usize) -> ContactOutput {
        let t = &self.tangential;
        ContactOutput {
            normal: self.normal.lane(l),
            cohesion: CohesionOutput {
                f: self.cohesion.f.0[l],
                extra_load: self.cohesion.extra_load.0[l],
                stored: self.cohesion.stored.0[l],
            },
            tangential: TangentialOutput {
                force: t.force.lane(l),
                damping: t.damping.lane(l),
                damping_trial: t.damping_trial.lane(l),
                trial_scale: t.trial_scale.0[l],
                slip: t.slip.0[l],
                spring_term: t.spring_term.0[l],
                stored: t.stored.0[l],
                sliding: mask_lane(t.sliding, l),
            },
            rolling: RollingOutput { torque_i: self.rolling.torque_i.lane(l), torque_j: self.rolling.torque_j.lane(l) },
        }
    }
}

/// W lanes, each through a scalar function: the default of every slot's `…_lanes` method.
#[inline(always)]
pub fn per_lane<H, O: Copy, const W: usize>(h: &mut [H; W], k: &KinematicsX<W>, mut f: impl FnMut(&mut H, &Kinematics, usize) -> O) -> [O; W] {
    arr(|l| f(&mut h[l], &k.lane(l), l))
}
