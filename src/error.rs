//! The error of bad input, told apart from the program's own failures: the binary reports it
//! as one sentence with exit status 2.

/// Bad input: reported as one sentence with exit status 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

pub fn usage(message: impl Into<String>) -> anyhow::Error {
    UsageError(message.into()).into()
}
