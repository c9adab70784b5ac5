//! Ctrl-C (SIGINT) and SIGTERM: the long commands (`run`, `sweep`, `reproduce`,
//! `predict --verify`) poll [`requested`] between chunks of steps, checkpoint what runs, say
//! on stderr how to resume, and exit with 128 + the signal's number. A second signal while
//! that happens ends the process at once (the checkpoint being written is atomic: the old one
//! stays).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::sync::OnceLock;

struct Flags {
    any: Arc<AtomicBool>,
    term: Arc<AtomicBool>,
}

static FLAGS: OnceLock<Flags> = OnceLock::new();

fn flags() -> &'static Flags {
    FLAGS.get_or_init(|| Flags { any: Arc::new(AtomicBool::new(false)), term: Arc::new(AtomicBool::new(false)) })
}

/// Installs the handlers (once; the `millstone` binary does this before any command).
pub fn install() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let f = flags();
    for sig in [SIGINT, SIGTERM] {
        // Registered first, so it sees the flag as it was before this signal: set means a
        // second signal.
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, f.any.clone())?;
        signal_hook::flag::register(sig, f.any.clone())?;
    }
    signal_hook::flag::register(SIGTERM, f.term.clone())?;
    Ok(())
}

/// Whether Ctrl-C or SIGTERM came (or [`request`] was called).
pub fn requested() -> bool {
    flags().any.load(Ordering::SeqCst)
}

/// Asks every running loop to stop as at Ctrl-C (tests; `RunOptions::interrupt_after_steps`
/// stops one run alone).
pub fn request() {
    flags().any.store(true, Ordering::SeqCst);
}

/// The signal's name, for messages.
pub fn signal_name() -> &'static str {
    if flags().term.load(Ordering::SeqCst) { "SIGTERM" } else { "SIGINT (Ctrl-C)" }
}

/// The exit code after an interrupt: 128 + the signal's number, as a shell reports it.
pub fn exit_code() -> u8 {
    if flags().term.load(Ordering::SeqCst) { 128 + 15 } else { 128 + 2 }
}

/// `arg` quoted for a POSIX shell when it needs it (the resume commands printed on stderr);
/// an argument or path that is not UTF-8 as bash's `$'…'` with its bytes escaped (`$'x\xff'`),
/// so that the command names the same file.
pub fn shell_quote(arg: impl AsRef<std::ffi::OsStr>) -> String {
    let Some(arg) = arg.as_ref().to_str() else {
        let bytes = arg.as_ref().as_encoded_bytes();
        let escaped: String = bytes.iter().map(|&b| if b.is_ascii_alphanumeric() || b"-_./=:,+@% ".contains(&b) { (b as char).to_string() } else { format!("\\x{b:02x}") }).collect();
        return format!("$'{escaped}'");
    };
    let plain = !arg.is_empty() && arg.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain { arg.to_string() } else { format!("'{}'", arg.replace('\'', r"'\''")) }
}

/// This process's command line, quoted: what resumes a `sweep`, `reproduce`, `predict
/// --verify` or `run --seeds` (each continues where it stopped when run again).
pub fn same_command() -> String {
    std::env::args_os().map(shell_quote).collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    #[test]
    fn quotes_only_what_a_shell_would_split() {
        assert_eq!(super::shell_quote("out/ref/checkpoint.bin"), "out/ref/checkpoint.bin");
        assert_eq!(super::shell_quote("my run/ck.bin"), "'my run/ck.bin'");
        assert_eq!(super::shell_quote("it's"), r"'it'\''s'");
        assert_eq!(super::shell_quote(""), "''");
        use std::os::unix::ffi::OsStrExt;
        assert_eq!(super::shell_quote(std::ffi::OsStr::from_bytes(b"a b/\xff'.toml")), r"$'a b/\xff\x27.toml'");
    }
}
