//! Resolving a sweep into points: every point a complete scenario and board, with a
//! stable id.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde_json::Value as Json;

use carve_scenario::{Scenario, SnowModel};

use crate::error::SweepError;
use crate::spec::{axis_line, Axis, Combine, SweepFile, Value, MAX_POINTS};

/// The file name of a point's resolved scenario inside its directory.
pub(crate) const SCENARIO_FILE: &str = "scenario.ron";
/// The file name of a point's resolved board inside its directory.
pub(crate) const BOARD_FILE: &str = "board.ron";
/// The file name of a point's snow material (DEM scenarios with `material`).
pub(crate) const MATERIAL_FILE: &str = "material.ron";

/// A resolved sweep: its axes and every point. Stored in a sweep directory as
/// `sweep.json` ([`crate::write_plan`]), without the points' file texts.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Plan {
    /// The sweep's name (the file's `name`, else its stem).
    pub name: String,
    /// The sweep file.
    pub sweep_path: PathBuf,
    /// The base scenario file.
    pub base_path: PathBuf,
    /// How the axes combined.
    pub combine: Combine,
    /// The axes, as in the file.
    pub axes: Vec<Axis>,
    /// The points, by index.
    pub points: Vec<Point>,
}

/// One point of a sweep: a complete scenario.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Point {
    /// Index in the sweep (grid order: the last axis varies fastest).
    pub index: usize,
    /// Stable id: [`fnv1a64`] of the resolved files' canonical text, 16 hex digits.
    pub id: String,
    /// The value each axis takes here, in axis order.
    pub values: Vec<Value>,
    /// The resolved scenario, canonical RON (`board: "board.ron"`). Empty in a plan
    /// read back from `sweep.json`.
    #[serde(skip)]
    pub scenario_ron: String,
    /// The resolved board, canonical RON. Empty in a plan read back from `sweep.json`.
    #[serde(skip)]
    pub board_ron: String,
    /// The snow material file's text (DEM scenarios with `material`), written beside
    /// the scenario as `material.ron`. `None` in a plan read back from `sweep.json`.
    #[serde(skip)]
    pub material_ron: Option<String>,
    /// Run steps: duration / time step, rounded up.
    pub steps: u64,
    /// DEM particles (0 on the linear spring model).
    pub particles: usize,
    /// Steps the DEM bed may take to settle when it is not cached (0 on the spring
    /// model): settle_max_s / settle_dt_s.
    pub settle_steps: u64,
    /// Rows of `timeseries.csv`: duration / output interval.
    pub samples: u64,
}

impl Point {
    /// `field = value, ...` for messages.
    pub fn describe(&self, axes: &[Axis]) -> String {
        axes.iter()
            .zip(&self.values)
            .map(|(a, v)| format!("{} = {v}", a.field))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// FNV-1a, 64 bits, of `bytes`: the point id's hash (`carve_io`'s, the same on every
/// machine and run, unlike std's randomly keyed hasher).
pub use carve_io::fnv1a64;

/// Loads a sweep file and resolves it ([`plan`]).
pub fn plan_file(path: &Path, force: bool) -> Result<Plan, SweepError> {
    let (file, text) = crate::spec::load(path)?;
    plan(&file, &text, path, force)
}

/// Resolves a parsed sweep file (`text` its source, `path` where it is) into points.
/// Refuses an empty axis list or axis, a field that does not exist, a value its field
/// does not accept, and more than [`MAX_POINTS`] points unless `force`. Every point is
/// checked as a scenario and a board before anything runs.
pub fn plan(file: &SweepFile, text: &str, path: &Path, force: bool) -> Result<Plan, SweepError> {
    let p = path.to_path_buf();
    let line = |field: &str| axis_line(text, field);
    if file.axes.is_empty() {
        return Err(SweepError::NoAxes { path: p });
    }
    for (i, a) in file.axes.iter().enumerate() {
        if a.values.is_empty() {
            return Err(SweepError::EmptyAxis {
                path: p,
                line: line(&a.field),
                field: a.field.clone(),
            });
        }
        if file.axes[..i].iter().any(|b| b.field == a.field) {
            return Err(SweepError::DuplicateAxis {
                path: p,
                line: line(&a.field),
                field: a.field.clone(),
            });
        }
    }
    let count: u128 = match file.combine {
        Combine::Grid => file
            .axes
            .iter()
            .fold(1u128, |n, a| n.saturating_mul(a.values.len() as u128)),
        Combine::List => {
            let n = file.axes[0].values.len();
            if file.axes.iter().any(|a| a.values.len() != n) {
                let detail = file
                    .axes
                    .iter()
                    .map(|a| format!("`{}` has {}", a.field, a.values.len()))
                    .collect::<Vec<_>>()
                    .join(", ");
                return Err(SweepError::ListLengths { path: p, detail });
            }
            n as u128
        }
    };
    if count > MAX_POINTS as u128 && !force {
        return Err(SweepError::TooManyPoints {
            path: p,
            count,
            limit: MAX_POINTS,
        });
    }

    let sweep_dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let base_path = if file.base.is_absolute() {
        file.base.clone()
    } else {
        sweep_dir.join(&file.base)
    };
    let base_text = std::fs::read_to_string(&base_path).map_err(|source| {
        SweepError::from(carve_scenario::ScenarioError::Io {
            path: base_path.clone(),
            source,
        })
    })?;
    let base = carve_scenario::parse(&base_text, &base_path)?;
    let base_dir = base_path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let board_path = if base.board.is_absolute() {
        base.board.clone()
    } else {
        base_dir.join(&base.board)
    };
    let board_text = std::fs::read_to_string(&board_path).map_err(|source| {
        SweepError::from(carve_board::BoardError::Io {
            path: board_path.clone(),
            source,
        })
    })?;
    let base_board = carve_board::parse_spec(&board_text, &board_path)?;

    let ctx = Ctx {
        path: p.clone(),
        text,
        sweep_dir,
        base_dir,
        base_json: scenario_json(&base),
        board_json: to_json(&base_board),
        boards: std::sync::Mutex::new(HashMap::new()),
    };

    // Each value on its own, over the base: a bad value is named with its axis.
    for a in &file.axes {
        for v in &a.values {
            ctx.resolve(std::slice::from_ref(a), std::slice::from_ref(v), 0)
                .map_err(|e| match e {
                    SweepError::PointInvalid { message, .. } => SweepError::BadValue {
                        path: p.clone(),
                        line: line(&a.field),
                        field: a.field.clone(),
                        value: v.to_string(),
                        reason: message,
                    },
                    other => other,
                })?;
        }
    }

    let n = count as usize;
    let mut points = Vec::with_capacity(n);
    let mut seen: HashMap<String, usize> = HashMap::new();
    for index in 0..n {
        let values: Vec<Value> = match file.combine {
            Combine::List => file.axes.iter().map(|a| a.values[index].clone()).collect(),
            Combine::Grid => {
                let mut rest = index;
                let mut vals = vec![Value::Bool(false); file.axes.len()];
                for (k, a) in file.axes.iter().enumerate().rev() {
                    vals[k] = a.values[rest % a.values.len()].clone();
                    rest /= a.values.len();
                }
                vals
            }
        };
        let point = ctx.resolve(&file.axes, &values, index)?;
        if let Some(&other) = seen.get(&point.id) {
            return Err(SweepError::PointInvalid {
                path: p,
                index,
                values: point.describe(&file.axes),
                message: format!("the same scenario as point {other} (id {})", point.id),
            });
        }
        seen.insert(point.id.clone(), index);
        points.push(point);
    }
    let name = if file.name.is_empty() {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into())
    } else {
        file.name.clone()
    };
    Ok(Plan {
        name,
        sweep_path: p,
        base_path,
        combine: file.combine,
        axes: file.axes.clone(),
        points,
    })
}

/// A board spec's violation as a message.
fn violation(v: &carve_board::SpecViolation) -> String {
    format!(
        "board field `{}` = {}: {}; valid range: {}",
        v.field, v.value, v.reason, v.range
    )
}

fn to_json<T: serde::Serialize>(v: &T) -> Json {
    serde_json::to_value(v).unwrap_or(Json::Null)
}

/// The scenario as JSON, with the sections left out when at their defaults put back so
/// that their fields can be named.
fn scenario_json(s: &Scenario) -> Json {
    let mut j = to_json(s);
    if let Json::Object(map) = &mut j {
        map.entry("effects")
            .or_insert_with(|| to_json(&carve_scenario::Effects::default()));
    }
    j
}

struct Ctx<'a> {
    path: PathBuf,
    text: &'a str,
    sweep_dir: PathBuf,
    base_dir: PathBuf,
    base_json: Json,
    board_json: Json,
    boards: std::sync::Mutex<HashMap<PathBuf, Json>>,
}

/// Why a field path cannot be set.
enum PathErr {
    Missing {
        at: String,
        seg: String,
        available: Vec<String>,
    },
    Through {
        at: String,
        what: String,
    },
}

fn set_path(root: &mut Json, segs: &[&str], new: Json) -> Result<(), PathErr> {
    let mut cur = root;
    let mut at = String::new();
    for (i, seg) in segs.iter().enumerate() {
        let last = i + 1 == segs.len();
        let next = match cur {
            Json::Object(map) => {
                if !map.contains_key(*seg) {
                    return Err(PathErr::Missing {
                        at,
                        seg: seg.to_string(),
                        available: map.keys().cloned().collect(),
                    });
                }
                map.get_mut(*seg)
            }
            Json::Array(items) => {
                let n = items.len();
                match seg.parse::<usize>() {
                    Ok(k) if k < n => items.get_mut(k),
                    _ => {
                        return Err(PathErr::Missing {
                            at,
                            seg: seg.to_string(),
                            available: (0..n).map(|k| k.to_string()).collect(),
                        })
                    }
                }
            }
            Json::Null => {
                return Err(PathErr::Through {
                    at,
                    what: "None".into(),
                })
            }
            other => {
                return Err(PathErr::Through {
                    at,
                    what: other.to_string(),
                })
            }
        };
        let Some(next) = next else {
            return Err(PathErr::Missing {
                at,
                seg: seg.to_string(),
                available: Vec::new(),
            });
        };
        if !at.is_empty() {
            at.push('.');
        }
        at.push_str(seg);
        if last {
            *next = new;
            return Ok(());
        }
        cur = next;
    }
    Ok(())
}

impl Ctx<'_> {
    fn line(&self, field: &str) -> Option<usize> {
        axis_line(self.text, field)
    }

    fn board_file(&self, axis: &Axis, v: &Value) -> Result<Json, SweepError> {
        let Value::Text(file) = v else {
            return Err(SweepError::BadValue {
                path: self.path.clone(),
                line: self.line(&axis.field),
                field: axis.field.clone(),
                value: v.to_string(),
                reason: "a board axis takes board files (strings), relative to the sweep file"
                    .into(),
            });
        };
        let f = PathBuf::from(file);
        let f = if f.is_absolute() {
            f
        } else {
            self.sweep_dir.join(f)
        };
        if let Some(j) = self.boards.lock().ok().and_then(|m| m.get(&f).cloned()) {
            return Ok(j);
        }
        let bad = |reason: String| SweepError::BadValue {
            path: self.path.clone(),
            line: self.line(&axis.field),
            field: axis.field.clone(),
            value: v.to_string(),
            reason,
        };
        let text = std::fs::read_to_string(&f)
            .map_err(|e| bad(format!("{}: cannot read board file: {e}", f.display())))?;
        let spec = carve_board::parse_spec(&text, &f).map_err(|e| bad(e.to_string()))?;
        spec.validate()
            .map_err(|v| bad(format!("{}: {}", f.display(), violation(&v))))?;
        let j = to_json(&spec);
        if let Ok(mut m) = self.boards.lock() {
            m.insert(f, j.clone());
        }
        Ok(j)
    }

    /// Applies `values` of `axes` to the base and builds the point.
    fn resolve(&self, axes: &[Axis], values: &[Value], index: usize) -> Result<Point, SweepError> {
        let mut scen = self.base_json.clone();
        let mut board = self.board_json.clone();
        // Board files first, then fields in axis order.
        for (a, v) in axes.iter().zip(values) {
            if a.field == "board" {
                board = self.board_file(a, v)?;
            }
        }
        for (a, v) in axes.iter().zip(values) {
            if a.field == "board" {
                continue;
            }
            let (root, rest, what) = match a.field.strip_prefix("board.") {
                Some(rest) => (&mut board, rest, "the board"),
                None => (&mut scen, a.field.as_str(), "the scenario"),
            };
            let segs: Vec<&str> = rest.split('.').collect();
            set_path(root, &segs, v.to_json()).map_err(|e| match e {
                PathErr::Missing { at, seg, available } => SweepError::UnknownField {
                    path: self.path.clone(),
                    line: self.line(&a.field),
                    field: a.field.clone(),
                    detail: format!(
                        "{} has no field `{seg}`; it has {}",
                        if at.is_empty() {
                            what.to_string()
                        } else {
                            format!("{what}'s `{at}`")
                        },
                        if available.is_empty() {
                            "nothing".into()
                        } else {
                            available
                                .iter()
                                .map(|k| format!("`{k}`"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        }
                    ),
                },
                PathErr::Through { at, what: was } => SweepError::BadValue {
                    path: self.path.clone(),
                    line: self.line(&a.field),
                    field: a.field.clone(),
                    value: v.to_string(),
                    reason: format!(
                        "`{at}` is {was} in {what}, not a structure with fields: give it a \
                         value in the base, or sweep `{at}` itself with whole values"
                    ),
                },
            })?;
        }
        let describe = || {
            axes.iter()
                .zip(values)
                .map(|(a, v)| format!("{} = {v}", a.field))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let invalid = |message: String| SweepError::PointInvalid {
            path: self.path.clone(),
            index,
            values: describe(),
            message,
        };

        // The resolved files: the board beside the scenario, a material file copied in.
        let mut material_ron = None;
        if let Json::Object(map) = &mut scen {
            map.insert("board".into(), Json::String(BOARD_FILE.into()));
            if let Some(Json::Object(dem)) = map.get_mut("snow").and_then(|s| s.get_mut("Dem")) {
                if let Some(Json::String(m)) = dem.get("material").cloned() {
                    let f = PathBuf::from(&m);
                    let f = if f.is_absolute() {
                        f
                    } else {
                        self.base_dir.join(f)
                    };
                    let text = std::fs::read_to_string(&f).map_err(|e| {
                        invalid(format!(
                            "snow.Dem.material: {}: cannot read: {e}",
                            f.display()
                        ))
                    })?;
                    material_ron = Some(text);
                    dem.insert("material".into(), Json::String(MATERIAL_FILE.into()));
                }
            }
        }
        let scenario: Scenario =
            serde_json::from_value(scen).map_err(|e| invalid(format!("scenario: {e}")))?;
        let spec: carve_board::BoardSpec =
            serde_json::from_value(board).map_err(|e| invalid(format!("board: {e}")))?;
        let cfg = ron::ser::PrettyConfig::default();
        let scenario_ron = ron::ser::to_string_pretty(&scenario, cfg.clone())
            .map_err(|e| invalid(format!("scenario: {e}")))?;
        let board_ron =
            ron::ser::to_string_pretty(&spec, cfg).map_err(|e| invalid(format!("board: {e}")))?;
        let scenario = carve_scenario::parse(&scenario_ron, Path::new(SCENARIO_FILE)).map_err(
            |e| match e {
                // The line would be the generated file's: name the field only.
                carve_scenario::ScenarioError::Invalid {
                    field,
                    value,
                    reason,
                    ..
                } => invalid(format!("field `{field}` = {value}: {reason}")),
                other => invalid(other.to_string()),
            },
        )?;
        carve_board::parse_spec(&board_ron, Path::new(BOARD_FILE))
            .map_err(|e| invalid(e.to_string()))?
            .validate()
            .map_err(|v| invalid(violation(&v)))?;

        let mut canonical = format!("{SCENARIO_FILE}\n{scenario_ron}\n{BOARD_FILE}\n{board_ron}\n");
        if let Some(m) = &material_ron {
            canonical.push_str(&format!("{MATERIAL_FILE}\n{m}\n"));
        }
        let id = format!("{:016x}", fnv1a64(canonical.as_bytes()));
        let steps = ((scenario.duration_s / scenario.time_step_s) - 1e-9).ceil() as u64;
        let samples = ((scenario.duration_s / scenario.output_interval_s) - 1e-9).ceil() as u64;
        let (particles, settle_steps) = match &scenario.snow {
            SnowModel::Dem { bed, .. } => (
                bed.particles,
                ((bed.settle_max_s / bed.settle_dt_s) - 1e-9).ceil() as u64,
            ),
            SnowModel::LinearSpring { .. } => (0, 0),
        };
        Ok(Point {
            index,
            id,
            values: values.to_vec(),
            scenario_ron,
            board_ron,
            material_ron,
            steps,
            particles,
            settle_steps,
            samples,
        })
    }
}
