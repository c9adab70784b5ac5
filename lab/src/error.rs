//! Errors of the lab, each naming the file, the key or the line it is about.

use std::path::PathBuf;

/// Where in a file an error is, and a quoted value kept on one line (shared with the bridge).
pub use millstone_msgs::text::{line_column, visible};

#[derive(Debug, thiserror::Error)]
pub enum LabError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    /// TOML syntax, an unknown key, a wrong type: at this line and column (1-based).
    #[error("{}:{line}:{column}: {message}", file.display())]
    Toml { file: PathBuf, line: usize, column: usize, message: String },
    /// Text that is not UTF-8: the first byte that is not, at this line and column (1-based).
    #[error("{}:{line}:{column}: not UTF-8 text (byte {byte:#04x} at offset {offset})", file.display())]
    NotUtf8 { file: PathBuf, line: usize, column: usize, byte: u8, offset: usize },
    #[error("{}: `{key}` = {value}: expected {expected}", file.display())]
    Invalid { file: PathBuf, key: String, value: String, expected: String },
    #[error("{}: {message}", file.display())]
    Checkpoint { file: PathBuf, message: String },
    #[error("simulation failed: {0}")]
    Step(#[from] millstone_kernel::StepError),
    #[error("{}: the kernel refused the scenario: {source}", file.display())]
    Config { file: PathBuf, source: millstone_kernel::ConfigError },
    /// Stopped by Ctrl-C or SIGTERM; what ran is checkpointed in `checkpoints`.
    #[error("interrupted by {}{}", crate::interrupt::signal_name(), checkpoints_text(checkpoints))]
    Interrupted { checkpoints: Vec<PathBuf> },
    #[error("{0}")]
    Other(String),
}

fn checkpoints_text(c: &[PathBuf]) -> String {
    if c.is_empty() {
        String::new()
    } else {
        format!("; checkpointed: {}", c.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "))
    }
}

/// A TOML error in `text` (of `file`) as one line: `FILE:LINE:COLUMN: message`.
pub fn toml_error(file: &std::path::Path, text: &str, e: &toml::de::Error) -> LabError {
    let (line, column) = e.span().map(|s| line_column(text, s.start)).unwrap_or((1, 1));
    LabError::Toml { file: file.to_path_buf(), line, column, message: one_line(e.message()) }
}

/// `bytes` (of `file`) as text, or where they stop being UTF-8.
pub fn utf8<'a>(bytes: &'a [u8], file: &std::path::Path) -> Result<&'a str, LabError> {
    millstone_msgs::text::utf8(bytes).map_err(|e| LabError::NotUtf8 { file: file.to_path_buf(), line: e.line, column: e.column, byte: e.byte, offset: e.offset })
}

/// The text of the file at `path`: an I/O error names the file, text that is not UTF-8 the
/// line and column of its first bad byte.
pub fn read_text(path: &std::path::Path) -> Result<String, LabError> {
    let bytes = std::fs::read(path).map_err(io(path))?;
    String::from_utf8(bytes).map_err(|e| utf8(e.as_bytes(), path).expect_err("not UTF-8"))
}

/// `s` on one line: its lines joined by "; ".
pub fn one_line(s: &str) -> String {
    s.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ")
}

/// `x` to the precision a value read from a file or computed from one carries: at most 12
/// significant digits, trailing zeros dropped (`700` for 699.9999999999999, `2` for
/// 1.9999999999999998), the shortest form when that is shorter.
pub fn num(x: f64) -> String {
    let exact = x.to_string();
    let short = round_sig(x, 12).to_string();
    if short.len() < exact.len() { short } else { exact }
}

/// `x` rounded to `digits` significant digits (what a value computed in f64 from inputs of
/// that precision carries; `x` itself when not finite or zero).
pub fn round_sig(x: f64, digits: usize) -> f64 {
    if !x.is_finite() || x == 0.0 || digits == 0 {
        return x;
    }
    format!("{x:.*e}", digits - 1).parse().unwrap_or(x)
}

#[cfg(test)]
mod tests {
    #[test]
    fn numbers_to_the_precision_they_carry() {
        assert_eq!(super::num(699.9999999999999), "700");
        assert_eq!(super::num(1.9999999999999998), "2");
        assert_eq!(super::num(0.1 + 0.2), "0.3");
        assert_eq!(super::num(1697.0562748477141), "1697.05627485");
        assert_eq!(super::num(9.5e-7), "0.00000095");
        assert_eq!(super::num(-3.0), "-3");
        assert_eq!(super::num(f64::NAN), "NaN");
    }
}

pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> LabError {
    let path = path.into();
    move |source| LabError::Io { path, source }
}
