//! Loader errors: every one names the entity (and its line) it is about.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub struct StepError {
    pub entity: Option<u64>,
    pub line: Option<u32>,
    pub message: String,
}

impl StepError {
    pub fn new(entity: Option<u64>, line: Option<u32>, message: impl Into<String>) -> StepError {
        StepError {
            entity,
            line,
            message: message.into(),
        }
    }
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.entity, self.line) {
            (Some(e), Some(l)) => write!(f, "entity #{e} (line {l}): {}", self.message),
            (Some(e), None) => write!(f, "entity #{e}: {}", self.message),
            (None, Some(l)) => write!(f, "line {l}: {}", self.message),
            (None, None) => write!(f, "{}", self.message),
        }
    }
}

impl std::error::Error for StepError {}

/// A load failure: the file and the cause.
#[derive(Debug)]
pub struct LoadError {
    pub path: String,
    pub error: StepError,
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.error)
    }
}

impl std::error::Error for LoadError {}

pub type Result<T> = std::result::Result<T, StepError>;
