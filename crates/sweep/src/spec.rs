//! The sweep file format.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::SweepError;

/// The most points a sweep may have without `--force` (the `force` argument of
/// [`crate::plan`]).
pub const MAX_POINTS: usize = 1000;

/// A sweep file (RON): a base scenario and the axes varied over it.
///
/// ```ron
/// (
///     base: "../paper/r600-spring.ron",
///     combine: Grid,
///     axes: [
///         (field: "board.sidecut.Radius", values: [0.5, 0.6, 0.8, 1.0]),
///         (field: "slope.angle_deg", values: [20.0, 23.0]),
///     ],
/// )
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Name used in reports and in the Slurm job's name. Default: the sweep file's stem.
    #[serde(default)]
    pub name: String,
    /// The base scenario file, relative to the sweep file's folder (or absolute).
    /// Required.
    pub base: PathBuf,
    /// How the axes combine into points. Default [`Combine::Grid`].
    #[serde(default)]
    pub combine: Combine,
    /// The axes, at least one.
    pub axes: Vec<Axis>,
}

/// How the axes combine into points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Combine {
    /// Every combination of the axes' values (the product of their lengths); the last
    /// axis varies fastest.
    #[default]
    Grid,
    /// An explicit list: every axis has the same number of values and point i takes
    /// each axis's i-th value.
    List,
}

/// One axis: a field and the values it takes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// What varies: `board` (a board file, relative to the sweep file's folder), a field
    /// of the board file after `board.` (e.g. `board.sidecut.Radius`, m;
    /// `board.nose.angle_deg`, degrees; `board.ballast.placement.Cog.0`, m), or a field
    /// of the scenario (e.g. `slope.angle_deg`, degrees; `seed`;
    /// `snow.LinearSpring.k_n_per_m3`, N/m³; `snow.Dem.bed.base`). Enum variants are
    /// path segments (`Radius`, `LinearSpring`, `Dem`); array elements are indices
    /// (`start.velocity_m_s.0`). Units are the field's own (`docs/scenario.md`,
    /// `docs/board.md`).
    pub field: String,
    /// The values, at least one: numbers, strings (board files, unit enum variants such
    /// as `"SurfaceNormal"`), booleans, or structured values ([`Value::Structured`]).
    pub values: Vec<Value>,
}

/// An axis value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Value {
    /// `true` or `false`.
    Bool(bool),
    /// An integer (seeds, counts; also accepted by floating-point fields).
    Int(i64),
    /// A number with a fraction or exponent.
    Float(f64),
    /// A string: a board file, a unit enum variant (`"SurfaceNormal"`), a name.
    Text(String),
    /// Anything else, in the field-path form: a sequence (`[0.5, 0.0, 0.0]`) or a map
    /// whose keys are strings, an enum variant as its one key
    /// (`{"RoughParticles": {"mu": 0.5}}`).
    Structured(serde_json::Value),
}

impl Value {
    /// The value as a number, if it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(x) => Some(*x),
            Value::Bool(_) | Value::Text(_) | Value::Structured(_) => None,
        }
    }

    /// The value as JSON (the form fields are set in).
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Value::Bool(b) => serde_json::Value::Bool(*b),
            Value::Int(i) => serde_json::Value::from(*i),
            Value::Float(x) => serde_json::Number::from_f64(*x)
                .map_or(serde_json::Value::Null, serde_json::Value::Number),
            Value::Text(s) => serde_json::Value::String(s.clone()),
            Value::Structured(v) => v.clone(),
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Int(i) => write!(f, "{i}"),
            Value::Float(x) => write!(f, "{x}"),
            Value::Text(s) => write!(f, "{s}"),
            Value::Structured(v) => write!(f, "{v}"),
        }
    }
}

/// Reads and parses a sweep file (structure only; [`crate::plan`] checks the axes).
pub fn load(path: &Path) -> Result<(SweepFile, String), SweepError> {
    let text = std::fs::read_to_string(path).map_err(|source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file: SweepFile = ron::from_str(&text).map_err(|e| SweepError::Parse {
        path: path.to_path_buf(),
        line: e.span.start.line,
        col: e.span.start.col,
        message: e.code.to_string(),
    })?;
    Ok((file, text))
}

/// The 1-based line where an axis's field is named in the sweep file's text.
pub(crate) fn axis_line(text: &str, field: &str) -> Option<usize> {
    let quoted = format!("\"{field}\"");
    text.lines()
        .position(|l| {
            let code = l.split("//").next().unwrap_or("");
            code.contains(&quoted)
        })
        .map(|i| i + 1)
}
