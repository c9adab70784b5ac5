//! DDS only inside a private network namespace: a bench that opens DDS participants calls
//! [`enter`] first, which re-executes the bench in a new one (`unshare -n`, loopback with
//! multicast, `tests/interop/run_in_netns.sh`) and exits with its status.

use std::path::Path;

/// Set in the re-executed bench.
const IN_NETNS: &str = "MILLSTONE_IN_NETNS";

/// Returns inside the namespace; outside, re-executes the bench there and exits.
pub fn enter() {
    if std::env::var_os(IN_NETNS).is_some() {
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/interop/run_in_netns.sh");
    let status = std::process::Command::new("unshare")
        .arg("-n")
        .arg("bash")
        .arg(script)
        .arg(std::env::current_exe().unwrap())
        .args(std::env::args_os().skip(1))
        .env(IN_NETNS, "1")
        .status()
        .expect("unshare -n (run the bench as root)");
    std::process::exit(status.code().unwrap_or(1));
}
