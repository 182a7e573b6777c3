//! Located errors and warnings, printed like a compiler's diagnostics.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A source file's name and text (for quoting the offending line).
#[derive(Debug)]
pub struct SourceFile {
    /// path as given or resolved
    pub path: PathBuf,
    /// contents (empty for binary files such as PLY)
    pub text: String,
}

/// A position in a source file (1-based line and column).
#[derive(Clone, Debug)]
pub struct Loc {
    /// the file
    pub file: Arc<SourceFile>,
    /// line, from 1
    pub line: u32,
    /// column, from 1 (in characters)
    pub col: u32,
}

impl Loc {
    /// The text of the located line.
    pub fn line_text(&self) -> Option<&str> {
        self.file
            .text
            .lines()
            .nth(self.line.saturating_sub(1) as usize)
    }
}

impl fmt::Display for Loc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file.path.display(), self.line, self.col)
    }
}

/// An error in a scene description (or a file it refers to).
#[derive(Clone, Debug)]
pub struct SceneError {
    /// where, if known
    pub loc: Option<Loc>,
    /// what was expected and what was found
    pub message: String,
}

impl SceneError {
    /// A located error.
    pub fn at(loc: &Loc, message: impl Into<String>) -> SceneError {
        SceneError {
            loc: Some(loc.clone()),
            message: message.into(),
        }
    }
    /// An error with no location.
    pub fn new(message: impl Into<String>) -> SceneError {
        SceneError {
            loc: None,
            message: message.into(),
        }
    }
    /// True when the error is a file that could not be found.
    pub fn is_file_not_found(&self) -> bool {
        self.message.contains("file not found")
    }
}

fn render(f: &mut fmt::Formatter<'_>, kind: &str, loc: &Option<Loc>, message: &str) -> fmt::Result {
    match loc {
        Some(loc) => {
            writeln!(f, "{loc}: {kind}: {message}")?;
            if let Some(text) = loc.line_text() {
                let num = loc.line.to_string();
                let pad = " ".repeat(num.len());
                writeln!(f, "{pad} |")?;
                writeln!(f, "{num} | {}", text.replace('\t', " "))?;
                let caret_pad: String = text
                    .chars()
                    .take(loc.col.saturating_sub(1) as usize)
                    .map(|_| ' ')
                    .collect();
                write!(f, "{pad} | {caret_pad}^")
            } else {
                Ok(())
            }
        }
        None => write!(f, "{kind}: {message}"),
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        render(f, "error", &self.loc, &self.message)
    }
}

impl std::error::Error for SceneError {}

/// A warning: the scene still renders.
#[derive(Clone, Debug)]
pub struct Warning {
    /// where, if known
    pub loc: Option<Loc>,
    /// message
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        render(f, "warning", &self.loc, &self.message)
    }
}

/// Read a text file into a [`SourceFile`].
pub fn read_source(path: &Path) -> std::io::Result<Arc<SourceFile>> {
    let bytes = crate::fileio::read_regular_file(path)?;
    Ok(Arc::new(SourceFile {
        path: path.to_path_buf(),
        text: String::from_utf8_lossy(&bytes).into_owned(),
    }))
}
