//! Errors of the networks: weights that do not fit, malformed weight bytes.

/// What can go wrong when networks meet data from outside.
#[derive(Debug, thiserror::Error)]
pub enum NetsError {
    /// Weight bytes that are not a burn record.
    #[error("weights are unreadable: {0}")]
    Unreadable(String),
    /// Weights of another architecture or size.
    #[error("weights do not fit this network: {0}")]
    Layout(String),
}
