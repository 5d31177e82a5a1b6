//! Scene errors that name the file, line, column and field.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::de::{DeTable, DeValue};

/// A mistake in a scene file, located precisely enough for a user to fix it.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The scene file (or `<string>` for scenes parsed from memory).
    pub file: PathBuf,
    /// 1-based line of the offending text.
    pub line: usize,
    /// 1-based column (in characters) of the offending text.
    pub column: usize,
    /// Dotted path of the field, e.g. `robots[2].pose` or `safety.gain`;
    /// empty when the mistake is not inside any field (e.g. a syntax error
    /// before the first key).
    pub field: String,
    /// What is wrong, in words.
    pub message: String,
    /// The offending source line, for display.
    pub source_line: String,
}

impl std::error::Error for SceneError {}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: ", self.file.display(), self.line, self.column)?;
        if !self.field.is_empty() {
            write!(f, "field `{}`: ", self.field)?;
        }
        write!(f, "{}", self.message)?;
        if !self.source_line.is_empty() {
            let gutter = self.line.to_string().len();
            write!(
                f,
                "\n{:gutter$} |\n{} | {}\n{:gutter$} | {:>col$}",
                "",
                self.line,
                self.source_line,
                "",
                "^",
                col = self.column
            )?;
        }
        Ok(())
    }
}

impl SceneError {
    /// An error at byte range `span` of `src`; the field is found from the
    /// span unless given.
    pub(crate) fn at(
        file: &Path,
        src: &str,
        span: Range<usize>,
        field: Option<String>,
        message: impl Into<String>,
    ) -> Self {
        let start = span.start.min(src.len());
        let (line, column) = line_column(src, start);
        let source_line = src.lines().nth(line - 1).unwrap_or("").to_string();
        let field = field.unwrap_or_else(|| field_at(src, span));
        Self {
            file: file.to_path_buf(),
            line,
            column,
            field,
            message: message.into(),
            source_line,
        }
    }

    /// Converts a TOML parse or deserialization error.
    pub(crate) fn from_toml(file: &Path, src: &str, err: &toml::de::Error) -> Self {
        let span = err.span().unwrap_or(0..0);
        let mut message = err.message().trim().to_string();
        let mut field = None;
        // serde reports a missing field at the start of its table; name the
        // table and the field together.
        if let Some(name) = message
            .strip_prefix("missing field `")
            .and_then(|s| s.strip_suffix('`'))
        {
            // An empty span at the start is the document itself.
            let table = if span.is_empty() {
                String::new()
            } else {
                field_at(src, span.clone())
            };
            field = Some(if table.is_empty() {
                name.to_string()
            } else {
                format!("{table}.{name}")
            });
            message = "this required field is missing".to_string();
        }
        Self::at(file, src, span, field, message)
    }
}

/// 1-based line and column (in characters) of byte offset `at`.
fn line_column(src: &str, at: usize) -> (usize, usize) {
    let before = &src[..floor_char_boundary(src, at)];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The dotted path of the innermost key or value of `src` that contains
/// `span`; empty if none does (or the document does not parse).
pub(crate) fn field_at(src: &str, span: Range<usize>) -> String {
    let Ok(doc) = DeTable::parse(src) else {
        return String::new();
    };
    let mut path = String::new();
    locate_in_table(doc.get_ref(), &span, &mut path);
    path
}

fn contains(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end
}

fn union(a: Range<usize>, b: Range<usize>) -> Range<usize> {
    a.start.min(b.start)..a.end.max(b.end)
}

/// The source extent of a value: for tables written with headers
/// (`[table]`, `[[array]]`) the parser's span covers only the header, so
/// take in every key and value below it too.
fn extent(value: &toml::Spanned<DeValue<'_>>) -> Range<usize> {
    let mut r = value.span();
    match value.get_ref() {
        DeValue::Table(t) => {
            for (k, v) in t.iter() {
                r = union(union(r, k.span()), extent(v));
            }
        }
        DeValue::Array(items) => {
            for item in items.iter() {
                r = union(r, extent(item));
            }
        }
        _ => {}
    }
    r
}

fn locate_in_table(table: &DeTable<'_>, span: &Range<usize>, path: &mut String) -> bool {
    for (key, value) in table.iter() {
        let in_key = contains(&key.span(), span);
        let in_value = contains(&extent(value), span);
        if !(in_key || in_value) {
            continue;
        }
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(key.get_ref());
        if in_value && !in_key {
            locate_in_value(value.get_ref(), span, path);
        }
        return true;
    }
    false
}

fn locate_in_value(value: &DeValue<'_>, span: &Range<usize>, path: &mut String) {
    match value {
        DeValue::Table(t) => {
            locate_in_table(t, span, path);
        }
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                if contains(&extent(item), span) {
                    path.push_str(&format!("[{i}]"));
                    locate_in_value(item.get_ref(), span, path);
                    return;
                }
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_characters() {
        let src = "a = 1\nbé = 2\n";
        let at = src.find('2').unwrap();
        assert_eq!(line_column(src, at), (2, 6));
    }

    #[test]
    fn field_paths_follow_tables_and_arrays() {
        let src =
            "[safety]\ngain = 1.0\n\n[[robots]]\nid = 0\n\n[[robots]]\nid = 1\npose = [0, 0, 7]\n";
        let at = src.find('7').unwrap();
        assert_eq!(field_at(src, at..at + 1), "robots[1].pose[2]");
        let at = src.find("gain").unwrap();
        assert_eq!(field_at(src, at..at + 4), "safety.gain");
    }
}
