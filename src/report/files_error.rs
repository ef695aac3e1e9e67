//! Why a report's files could not be written: a sweep's, a law benchmark's.

use super::figures::FigureError;
use crate::output::OutputError;

/// A report's table, JSON or figure that could not be written; each names its file.
#[derive(Debug, thiserror::Error)]
pub enum ReportFilesError {
    /// A file could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] FigureError),
}
