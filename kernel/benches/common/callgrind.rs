//! Callgrind's client request to switch collection on and off (for the programs that count
//! instructions of one part of a run: `stage_callgrind`, `floor`).

/// CALLGRIND_TOGGLE_COLLECT (valgrind/callgrind.h: VG_USERREQ_TOOL_BASE('C','T') + 2), through
/// the client-request sequence of valgrind.h for amd64 (a no-op without valgrind).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub fn toggle_collect() {
    let args: [u64; 6] = [0x4354_0002, 0, 0, 0, 0, 0];
    let mut result: u64 = 0;
    // SAFETY: the rotations of rdi add up to 128 bits (rdi unchanged) and xchg rbx, rbx is a
    // no-op: natively nothing happens; valgrind reads the request from [rax].
    unsafe {
        core::arch::asm!(
            "rol rdi, 3", "rol rdi, 13", "rol rdi, 61", "rol rdi, 51", "xchg rbx, rbx",
            inout("rdx") result,
            in("rax") args.as_ptr(),
            options(nostack),
        );
    }
    std::hint::black_box(result);
}

#[cfg(not(target_arch = "x86_64"))]
pub fn toggle_collect() {}
