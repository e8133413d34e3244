//! Reading input files with errors that say where: the file ([`read_text`],
//! [`ReadError`]), the line and column of a syntax error (`parse_ron`, [`ParseError`],
//! with the `ron` feature), the line of a field ([`locate_field`]) and range checks that
//! name the field, its value and the valid range ([`check`], [`check_interval`],
//! [`Violation`]).
//!
//! Every carve reader (board, scenario, snow material, calibration files) uses these, so
//! a file error reads the same whichever file it is in. Each reader keeps its own error
//! enum (they name what kind of file it is) and converts from these types.

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

/// A file that could not be read.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot read: {source}", path.display())]
pub struct ReadError {
    /// The file.
    pub path: PathBuf,
    /// The operating system's error.
    #[source]
    pub source: io::Error,
}

/// Reads a whole text file; the error names the file.
pub fn read_text(path: &Path) -> Result<String, ReadError> {
    std::fs::read_to_string(path).map_err(|source| ReadError {
        path: path.to_path_buf(),
        source,
    })
}

/// Text that is not valid for the type it was read as: a syntax error, an unknown or
/// missing field (the message names it), a wrong type; with the 1-based line and column.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}:{line}:{col}: {message}", path.display())]
pub struct ParseError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line of the error.
    pub line: usize,
    /// 1-based column of the error.
    pub col: usize,
    /// What the parser reported.
    pub message: String,
}

/// Parses RON `text` into `T`; `path` names the file in the error, which gives the line
/// and column where the parser stopped.
#[cfg(feature = "ron")]
pub fn parse_ron<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T, ParseError> {
    ron::from_str(text).map_err(|e| ParseError {
        path: path.to_path_buf(),
        line: e.span.start.line,
        col: e.span.start.col,
        message: match e.code {
            // The parser's own words do not say what an optional field looks like.
            ron::Error::ExpectedOption => {
                "Expected option: an optional field is written `Some(value)`, or `None`".into()
            }
            code => code.to_string(),
        },
    })
}

/// A field whose value is outside its valid range, before it is located in a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Violation {
    /// Dotted path of the field, e.g. `slope.angle_deg` or `free[0].hi`.
    pub field: String,
    /// The offending value, as written.
    pub value: String,
    /// What is wrong, with the valid range (e.g. `valid range: [0, 10] m`).
    pub reason: String,
}

impl Violation {
    /// A violation of `field` with `value` (as written) and `reason`.
    pub fn new(field: String, value: String, reason: String) -> Self {
        Self {
            field,
            value,
            reason,
        }
    }

    /// The same violation with `prefix` put before the field (`snow.bed.` + `radius_m`).
    pub fn prefixed(mut self, prefix: &str) -> Self {
        self.field = format!("{prefix}{}", self.field);
        self
    }

    /// The 1-based line of the field in `text` (see [`locate_field`]).
    pub fn line_in(&self, text: &str) -> Option<usize> {
        locate_field(text, &self.field)
    }
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "field `{}` = {}: {}",
            self.field, self.value, self.reason
        )
    }
}

/// Ok when `v` is finite and `ok` holds, else a violation of `field` whose reason is
/// `valid range: {range}` (write the unit into `range`).
pub fn check(field: &str, v: f64, ok: bool, range: &str) -> Result<(), Violation> {
    if v.is_finite() && ok {
        Ok(())
    } else {
        Err(Violation::new(
            field.to_string(),
            v.to_string(),
            format!("valid range: {range}"),
        ))
    }
}

/// Ok when `v` is finite and in `[lo, hi]` (`(lo, hi]` when `lo_open`), else a violation
/// whose reason is `valid range: [lo, hi] unit` (or `(lo, hi] unit`). `unit` may be empty.
pub fn check_interval(
    field: &str,
    v: f64,
    lo: f64,
    hi: f64,
    lo_open: bool,
    unit: &str,
) -> Result<(), Violation> {
    let ok = (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    let open = if lo_open { "(" } else { "[" };
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    check(field, v, ok, &format!("{open}{lo}, {hi}]{unit}"))
}

/// The prefix a located message starts with: `file:line: `, `file: ` without a line,
/// `line N: ` without a file, nothing without either.
pub fn location(path: Option<&Path>, line: Option<usize>) -> String {
    match (path, line) {
        (Some(p), Some(l)) => format!("{}:{l}: ", p.display()),
        (Some(p), None) => format!("{}: ", p.display()),
        (None, Some(l)) => format!("line {l}: "),
        (None, None) => String::new(),
    }
}

/// Finds the 1-based line of a dotted field path (`nose.angle_deg`) in RON text: each
/// segment is searched as `name :` after the previous one, outside `//` comments; an
/// index (`free[0]`) is ignored. `None` when a segment is not written in the text (a
/// field left at its default).
pub fn locate_field(text: &str, field: &str) -> Option<usize> {
    let mut from = 0usize;
    let mut found = None;
    for seg in field.split('.') {
        let seg = seg.split('[').next().unwrap_or(seg);
        let pos = find_key(text, seg, from)?;
        found = Some(pos);
        from = pos + seg.len();
    }
    found.map(|p| text[..p].matches('\n').count() + 1)
}

fn find_key(text: &str, key: &str, from: usize) -> Option<usize> {
    let bytes = text.as_bytes();
    let mut start = from;
    while let Some(rel) = text.get(start..)?.find(key) {
        let p = start + rel;
        let end = p + key.len();
        let before_ok = p == 0
            || !bytes
                .get(p - 1)
                .is_some_and(|c| c.is_ascii_alphanumeric() || *c == b'_');
        let after = text.get(end..).unwrap_or("").trim_start();
        let line_start = text[..p].rfind('\n').map_or(0, |i| i + 1);
        let in_comment = text[line_start..p].contains("//");
        if before_ok && after.starts_with(':') && !in_comment {
            return Some(p);
        }
        start = end;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_located_by_their_dotted_path_outside_comments() {
        let text = "(\n  // nose: not here\n  tail: (angle_deg: 1.0),\n  nose: (\n    angle_deg: 2.0,\n  ),\n)\n";
        assert_eq!(locate_field(text, "nose.angle_deg"), Some(5));
        assert_eq!(locate_field(text, "tail.angle_deg"), Some(3));
        assert_eq!(locate_field(text, "nose"), Some(4));
        // A key that only appears as part of a longer name is not it.
        assert_eq!(locate_field("(xangle_deg: 1.0)", "angle_deg"), None);
        assert_eq!(locate_field(text, "ballast.mass_kg"), None);
        assert_eq!(locate_field("(free: [(hi: 1.0)])", "free[0].hi"), Some(1));
    }

    #[test]
    fn checks_name_the_field_value_and_range() {
        assert!(check("a", 1.0, true, "[0, 2]").is_ok());
        let v = check("snow.mu_b", 11.0, false, "[0, 10]").unwrap_err();
        assert_eq!(
            v.to_string(),
            "field `snow.mu_b` = 11: valid range: [0, 10]"
        );
        // Non-finite values are refused whatever the predicate says.
        assert!(check("a", f64::NAN, true, "x").is_err());
        assert!(check("a", f64::INFINITY, true, "x").is_err());
        assert!(check_interval("b", 0.0, 0.0, 1.0, false, "m").is_ok());
        let v = check_interval("b", 0.0, 0.0, 1.0, true, "m").unwrap_err();
        assert_eq!(v.reason, "valid range: (0, 1] m");
        let v = check_interval("c", 2.0, 0.0, 1.0, false, "").unwrap_err();
        assert_eq!(v.reason, "valid range: [0, 1]");
        assert!(check_interval("c", 1.0, 0.0, 1.0, false, "").is_ok());
        assert_eq!(v.clone().prefixed("x.").field, "x.c");
        assert_eq!(v.line_in("(\n\n c: 2.0)"), Some(3));
        assert_eq!(location(Some(Path::new("a.ron")), Some(3)), "a.ron:3: ");
        assert_eq!(location(Some(Path::new("a.ron")), None), "a.ron: ");
        assert_eq!(location(None, Some(3)), "line 3: ");
        assert_eq!(location(None, None), "");
    }

    #[test]
    fn a_missing_file_is_named() {
        let e = read_text(Path::new("/nonexistent/carve/a.ron")).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/carve/a.ron: cannot read: "),
            "{e}"
        );
        assert_eq!(e.source.kind(), io::ErrorKind::NotFound);
    }

    #[cfg(feature = "ron")]
    #[test]
    fn an_optional_field_without_some_says_how_to_write_it() {
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct T {
            a: Option<f64>,
        }
        let p = Path::new("/x/s.ron");
        let e = parse_ron::<T>("(\n  a: 1.0,\n)", p).unwrap_err();
        assert_eq!(e.line, 2, "{e:?}");
        assert!(e.message.contains("`Some(value)`"), "{}", e.message);
        assert!(parse_ron::<T>("(a: Some(1.0))", p).is_ok());
    }

    #[cfg(feature = "ron")]
    #[test]
    fn ron_errors_give_file_line_and_column() {
        #[derive(Debug, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct T {
            a: f64,
        }
        let p = Path::new("t.ron");
        let t: T = parse_ron("(a: 1.5)", p).unwrap();
        assert_eq!(t.a, 1.5);
        let e = parse_ron::<T>("(\n  a: 1.0,\n  colour: 2,\n)", p).unwrap_err();
        assert_eq!((e.line, e.path.as_path()), (3, p));
        assert!(e.col > 1, "{e}");
        assert!(e.to_string().starts_with("t.ron:3:"), "{e}");
        assert!(e.message.contains("colour"), "{e}");
    }
}
