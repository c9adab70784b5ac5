//! `millstone --version` names the SIMD path in use, `MILLSTONE_SIMD` forces one, and a path
//! this CPU cannot run (or no path's name) is refused with the variable and value.

use millstone_kernel::simd::SimdPath;
use std::process::Command;

fn version(simd: Option<&str>) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_millstone"));
    c.arg("--version");
    match simd {
        Some(v) => c.env("MILLSTONE_SIMD", v),
        None => c.env_remove("MILLSTONE_SIMD"),
    };
    c.output().unwrap()
}

#[test]
fn version_names_the_path() {
    let out = version(None);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains(&format!("SIMD path {} (this CPU runs:", SimdPath::best())), "{text}");
    for p in SimdPath::ALL {
        let out = version(Some(p.name()));
        let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        if p.available() {
            assert!(out.status.success() && stdout.contains(&format!("SIMD path {p} ")), "{p}: {stdout} {stderr}");
        } else {
            assert!(!out.status.success() && stderr.contains(&format!("MILLSTONE_SIMD={p}: the {p} path needs")), "{p}: {stderr}");
        }
    }
}

#[test]
fn unknown_path_is_refused() {
    let out = version(Some("sse9"));
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("MILLSTONE_SIMD=sse9: not a SIMD path (expected baseline, avx2 or avx512)"), "{stderr}");
}
