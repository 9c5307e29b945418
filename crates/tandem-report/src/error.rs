//! The one error type of the crate.

/// Why a table or a chart could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A CSV row did not serialise (e.g. a row with a different number of fields).
    #[error("CSV: {0}")]
    Csv(#[from] csv::Error),
    /// The CSV writer's buffer could not be taken back.
    #[error("CSV: {0}")]
    CsvBuffer(String),
    /// A CSV table is not UTF-8 (cannot happen with the rows of this crate).
    #[error("CSV: {0}")]
    Utf8(#[from] std::string::FromUtf8Error),
    /// The chart could not be drawn.
    #[error("chart: {0}")]
    Chart(String),
}

impl<E: std::error::Error + Send + Sync> From<plotters::drawing::DrawingAreaErrorKind<E>>
    for ReportError
{
    fn from(e: plotters::drawing::DrawingAreaErrorKind<E>) -> Self {
        ReportError::Chart(e.to_string())
    }
}
