#!/usr/bin/env python3
"""Checks the machine code of the kernel's SIMD paths in built binaries (CI, `.ci/run`).

For every function of `millstone_kernel` in each binary (objdump -d, demangled):
- no fused multiply-add (vfmadd*, vfmsub*, vfnmadd*, vfnmsub*): it rounds once where the
  scalar law rounds twice, and the paths would give different bits;
- the step functions of the paths call no intrinsic (`core::core_arch::…`): each is inlined
  into the function compiled for the path's features;
- the AVX-512 path's functions (`step_avx512`, `with_avx512`) use 512-bit registers (zmm),
  the AVX2 path's (`step_avx2`, `with_avx2`) 256-bit ones (ymm) and no zmm, and the baseline
  step (`step_inner`) neither: the dispatch really runs the path it names.

Usage: check.py BINARY...   (prints a table per binary; exits 1 on a failure)
"""
import collections
import re
import subprocess
import sys

FMA = re.compile(r"^v?f(n)?m(add|sub)(\d{3})?[ps][sd]|^vfmaddsub|^vfmsubadd")


def functions(binary):
    out = subprocess.run(["objdump", "-d", "--no-show-raw-insn", "-C", binary], check=True, capture_output=True, text=True).stdout
    cur = None
    stats = collections.defaultdict(collections.Counter)
    for line in out.splitlines():
        m = re.match(r"^[0-9a-f]+ <(.*)>:$", line)
        if m:
            cur = m.group(1)
            continue
        if cur is None or "millstone_kernel" not in cur:
            continue
        parts = line.split("\t")
        if len(parts) < 2 or not parts[1].split():
            continue
        op = parts[1].split()[0]
        st = stats[cur]
        st["instructions"] += 1
        st["zmm"] += "zmm" in line
        st["ymm"] += "ymm" in line
        st["fma"] += bool(FMA.match(op))
        # A lane intrinsic called, not inlined: compiled apart from the path's features.
        st["intrinsic_calls"] += op.startswith("call") and "core::core_arch::" in line
    return stats


def main():
    failures = []
    for binary in sys.argv[1:]:
        stats = functions(binary)
        print(f"== {binary}: {len(stats)} kernel functions")
        for name, st in stats.items():
            if st["fma"]:
                failures.append(f"{binary}: {name}: {st['fma']} fused multiply-add instructions")
        paths = {"avx512": ["step_avx512", "with_avx512"], "avx2": ["step_avx2", "with_avx2"], "baseline": ["step_inner"]}
        for path, names in paths.items():
            for name, st in stats.items():
                short = name.split("::")[-1].split("<")[0]
                if short not in names:
                    continue
                print(f"  {path:8} {st['instructions']:7} instructions, {st['zmm']:6} with zmm, {st['ymm']:6} with ymm: {name[:110]}")
                # (The steps only: `with_*` also runs tests' tasks of other widths, whose
                # instances for a path they never run on stay out of line and are never called.)
                if st["intrinsic_calls"] and short.startswith("step"):
                    failures.append(f"{binary}: {name}: {st['intrinsic_calls']} calls of lane intrinsics (not inlined)")
                if path == "avx512" and st["zmm"] == 0:
                    failures.append(f"{binary}: {name}: the AVX-512 path uses no zmm register")
                if path == "avx2" and (st["ymm"] == 0 or st["zmm"]):
                    failures.append(f"{binary}: {name}: the AVX2 path's registers are wrong (ymm {st['ymm']}, zmm {st['zmm']})")
                if path == "baseline" and (st["ymm"] or st["zmm"]):
                    failures.append(f"{binary}: {name}: the baseline step uses AVX registers")
        found = {p for p, names in paths.items() for n in stats if n.split("::")[-1].split("<")[0] in names}
        if "avx512" not in found or "avx2" not in found:
            failures.append(f"{binary}: the paths' step functions were not found (found: {sorted(found)})")
    for f in failures:
        print("FAIL:", f)
    if failures:
        sys.exit(1)
    print("ok: no fused multiply-add in the kernel; each path uses its registers")


if __name__ == "__main__":
    main()
