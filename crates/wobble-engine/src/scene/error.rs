//! Typed errors for loading scenes: each names the file, the field and what is allowed.

use std::fmt;
use std::path::PathBuf;

/// One thing wrong with a scene, at one field.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Where, e.g. `bodies[0] "jelly".stiffness`.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

/// Why a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// Neither a readable file nor a built-in scene.
    #[error("no scene file or built-in scene named `{name}` (built-in scenes: {builtins})")]
    NotFound {
        /// What was asked for.
        name: String,
        /// The built-in scene names, comma separated.
        builtins: String,
    },
    /// The file exists but could not be read.
    #[error("{}: cannot read the scene file: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file is not valid RON for a scene (syntax, unknown field, wrong type).
    #[error("{}:{line}:{column}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser expected.
        message: String,
    },
    /// The file parses but describes a scene that cannot be simulated.
    #[error("{}: invalid scene:\n{}", path.display(), problems.iter().map(|p| format!("  - {p}")).collect::<Vec<_>>().join("\n"))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Every problem found, in file order.
        problems: Vec<Problem>,
    },
}
