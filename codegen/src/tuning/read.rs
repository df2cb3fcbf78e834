//! Reading a tuning file: TOML into [`Tuning`], a parse error named with its line, column
//! and key, then the ranges checked (`validate`).

use super::{Tuning, TuningError};
use std::path::Path;

impl Tuning {
    /// Reads and validates a tuning file.
    pub fn from_file(path: &Path) -> Result<Self, TuningError> {
        let text = std::fs::read_to_string(path).map_err(|source| TuningError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and validates tuning text; `path` names the source in messages.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, TuningError> {
        let tuning: Tuning = toml::from_str(text).map_err(|e| {
            let start = e.span().map_or(0, |s| s.start);
            let (line, column) = line_column(text, start);
            let mut message = e.message().trim().replace('\n', " ");
            // TOML names unknown keys itself; for a wrong value, name the key it belongs to.
            if let Some(key) = key_at(text, start) {
                if !message.contains(&key) {
                    message = format!("key `{key}`: {message}");
                }
            }
            TuningError::Parse {
                path: path.to_path_buf(),
                line,
                column,
                message,
            }
        })?;
        tuning.validate(path)?;
        Ok(tuning)
    }
}

/// The dotted key (`table.key`) of the `key = value` line holding byte offset `pos`, if any.
fn key_at(text: &str, pos: usize) -> Option<String> {
    let pos = pos.min(text.len());
    let line_start = text[..pos].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next()?;
    let (key, _) = line.split_once('=')?;
    let key = key.trim().trim_matches('"');
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
        return None;
    }
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}

/// 1-based (line, column) of byte offset `pos` in `text`.
fn line_column(text: &str, pos: usize) -> (usize, usize) {
    let before = &text[..pos.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}
