//! The engine's one error type: every failure a caller can act on, typed.

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    #[error("invalid data: {0}")]
    InvalidData(String),
    #[error("invalid option `{option}`: {message}")]
    InvalidOption { option: String, message: String },
    /// the input model cannot take this job (the request field is the model's id)
    #[error("{0}")]
    InvalidModel(String),
    #[error("not supported: {0}")]
    Unsupported(String),
    #[error("the model is singular at s = {re} + {im}i")]
    SingularAt { re: f64, im: f64 },
    #[error("{0} did not converge")]
    NoConvergence(&'static str),
    #[error("the Loewner pencil has numerical rank 0: the data carries no dynamics to realize")]
    ZeroRank,
    #[error("{0} is not finite: the model's response overflows or is undefined there")]
    NonFinite(&'static str),
    #[error("the job needs about {needed} bytes, over the limit of {limit} bytes: {advice}")]
    TooLarge {
        needed: u64,
        limit: u64,
        advice: String,
        /// the request field to change first
        field: &'static str,
    },
    #[error("cancelled")]
    Cancelled,
}

impl Error {
    /// A short, stable title for problem documents and job errors.
    pub fn title(&self) -> &'static str {
        match self {
            Error::InvalidData(_) => "invalid data",
            Error::InvalidOption { .. } => "invalid option",
            Error::InvalidModel(_) => "invalid model",
            Error::Unsupported(_) => "not supported",
            Error::SingularAt { .. } => "singular model",
            Error::NoConvergence(_) => "no convergence",
            Error::ZeroRank => "rank zero pencil",
            Error::NonFinite(_) => "not finite",
            Error::TooLarge { .. } => "job too large",
            Error::Cancelled => "cancelled",
        }
    }

    pub fn option(option: &str, message: impl Into<String>) -> Self {
        Error::InvalidOption {
            option: option.to_string(),
            message: message.into(),
        }
    }
}
