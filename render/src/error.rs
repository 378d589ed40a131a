//! [`SceneError`]: why a scene was refused, with the XML line when there is one.

use std::fmt;

/// A scene that could not be built or loaded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneError {
    /// The file it came from, if any.
    pub file: Option<String>,
    /// 1-based line in that file, if known.
    pub line: Option<u32>,
    /// What is wrong.
    pub message: String,
}

impl SceneError {
    /// An error without position.
    pub fn new(message: impl Into<String>) -> Self {
        SceneError { file: None, line: None, message: message.into() }
    }
    /// An error at a line.
    pub fn at(line: u32, message: impl Into<String>) -> Self {
        SceneError { file: None, line: Some(line), message: message.into() }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, self.line) {
            (Some(file), Some(l)) => write!(f, "{file}:{l}: {}", self.message),
            (Some(file), None) => write!(f, "{file}: {}", self.message),
            (None, Some(l)) => write!(f, "line {l}: {}", self.message),
            (None, None) => write!(f, "{}", self.message),
        }
    }
}

impl std::error::Error for SceneError {}
