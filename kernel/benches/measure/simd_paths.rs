//! Prints the SIMD paths this CPU runs, one per line, slowest first (CI runs the determinism
//! and conformance tests once per line, with `MILLSTONE_SIMD` set to it).

fn main() {
    for p in millstone_kernel::simd::SimdPath::available_paths() {
        println!("{p}");
    }
}
