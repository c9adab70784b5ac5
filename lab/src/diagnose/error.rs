//! Errors of `diagnose`: each names the file and the line and column, or the key, it is about.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DiagnoseError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    /// experiment.toml could not be parsed (syntax, unknown key or unit, wrong type).
    #[error("{}:{line}:{column}: {message}", file.display())]
    Toml { file: PathBuf, line: usize, column: usize, message: String },
    /// A value in experiment.toml is out of range or inconsistent.
    #[error("{}: `{key}`: {message}", file.display())]
    Key { file: PathBuf, key: String, message: String },
    /// A row or the header of measured.csv is wrong.
    #[error("{}:{line}:{column}: {message}", file.display())]
    Csv { file: PathBuf, line: usize, column: usize, message: String },
    /// A run cannot be diagnosed (too few frames, frames outside its duration, no frames).
    #[error("{}: run {run} (`run` id {run} of {}): {message}", file.display(), experiment.display())]
    Run { file: PathBuf, experiment: PathBuf, run: u64, message: String },
    /// The kernel refused a rig or failed while simulating it.
    #[error("{}: `{key}`: the kernel refused it: {message}", file.display())]
    Kernel { file: PathBuf, key: String, message: String },
    #[error("{0}")]
    Other(String),
}

impl From<DiagnoseError> for crate::LabError {
    fn from(e: DiagnoseError) -> Self {
        match e {
            DiagnoseError::Io { path, source } => crate::LabError::Io { path, source },
            other => crate::LabError::Other(other.to_string()),
        }
    }
}

pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> DiagnoseError + '_ {
    move |source| DiagnoseError::Io { path: path.to_path_buf(), source }
}

/// The text of a file ([`crate::error::read_text`]: text that is not UTF-8 is refused at its
/// line and column).
pub(crate) fn read_text(path: &std::path::Path) -> Result<String, DiagnoseError> {
    crate::error::read_text(path).map_err(|e| match e {
        crate::LabError::Io { path, source } => DiagnoseError::Io { path, source },
        other => DiagnoseError::Other(other.to_string()),
    })
}
