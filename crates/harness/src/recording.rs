//! The recording format (`docs/recordings.md`): a folder per set with `metadata.json`
//! and one CSV per trial; its writer and its reader.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{CsvProblem, RecordingError};

/// The `format` value of a set's metadata.
pub const FORMAT: &str = "carve-recording/1";

/// Name of a set's metadata file.
pub const METADATA_FILE: &str = "metadata.json";

/// Whether a set was measured on a rig or synthesised by `carve synth`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Recorded on a physical rig.
    Measured,
    /// Made by `carve synth` from a truth scenario: not a measurement.
    Synthetic,
}

/// One trial of a set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialEntry {
    /// Trial id (as the rig names it).
    pub id: String,
    /// The trial's CSV, relative to the set's folder.
    pub file: PathBuf,
}

/// Where the motion sensor sits on the board.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mounting {
    /// Sensor origin in the board frame, m (informative: orientation does not depend on
    /// it; the raw accelerations do).
    pub position_m: [f64; 3],
    /// Unit quaternion (w, x, y, z) rotating sensor-frame vectors into the board frame.
    /// (1, 0, 0, 0): the sensor's axes are the board's (the paper's Figure 1 axes).
    pub board_from_sensor_wxyz: [f64; 4],
}

impl Default for Mounting {
    fn default() -> Self {
        Self {
            position_m: [0.0; 3],
            board_from_sensor_wxyz: [1.0, 0.0, 0.0, 0.0],
        }
    }
}

/// Provenance of a synthetic set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// The tool that made it (`carve synth`) and its version.
    pub tool: String,
    /// The truth scenario file, as given on the command line.
    pub truth_scenario: String,
    /// The truth scenario's snow model (`linear-spring`, `dem`).
    pub model: String,
    /// The seed of the scatter and the sensor noise.
    pub seed: u64,
    /// The sensor model used (the truth scenario's `sensor` section, as JSON).
    pub sensor: serde_json::Value,
    /// The scatter used (the truth scenario's `scatter` section, as JSON).
    pub scatter: serde_json::Value,
    /// Per trial, what was drawn: start offsets, heading, ballast angle, biases.
    pub draws: Vec<serde_json::Value>,
}

/// A set's `metadata.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Metadata {
    /// Always [`FORMAT`].
    pub format: String,
    /// Measured or synthetic.
    pub kind: Kind,
    /// Board name, as in the board file (`R600`, `R1000`, `Rst`).
    pub board: String,
    /// Free text: where, when, how.
    #[serde(default)]
    pub description: String,
    /// The trials.
    pub trials: Vec<TrialEntry>,
    /// Centre of the tracked marker sphere in the board frame, m.
    pub marker_offset_m: [f64; 3],
    /// The motion sensor's mounting.
    #[serde(default)]
    pub sensor_mounting: Mounting,
    /// Camera frame rate, Hz.
    pub camera_rate_hz: f64,
    /// Motion sensor output rate, Hz.
    pub imu_rate_hz: f64,
    /// Largest allowed gap between consecutive camera frames and between consecutive
    /// sensor samples, s. Default: 3 frame periods of the slower stream.
    #[serde(default)]
    pub max_gap_s: Option<f64>,
    /// Slope inclination, degrees (informative).
    #[serde(default)]
    pub slope_angle_deg: Option<f64>,
    /// For a synthetic set: how it was made. Required when `kind` is `synthetic`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub synthetic: Option<Provenance>,
}

impl Metadata {
    /// The gap limit in force, s.
    pub fn gap_limit_s(&self) -> f64 {
        self.max_gap_s
            .unwrap_or(3.0 / self.camera_rate_hz.min(self.imu_rate_hz))
    }

    /// Rotation taking sensor-frame vectors into the board frame.
    pub fn board_from_sensor(&self) -> DQuat {
        let [w, x, y, z] = self.sensor_mounting.board_from_sensor_wxyz;
        DQuat::from_xyzw(x, y, z, w).normalize()
    }
}

/// One camera frame: the marker's centre, slope frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraFrame {
    /// Time, s.
    pub t: f64,
    /// Marker centre, slope frame, m.
    pub marker: DVec3,
    /// 1-based CSV line (for error messages).
    pub line: usize,
}

/// One motion-sensor sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Time, s.
    pub t: f64,
    /// Orientation: rotates sensor-frame vectors into the slope frame.
    pub orientation: DQuat,
    /// Angular rate, sensor frame, rad/s, if recorded.
    pub gyro: Option<DVec3>,
    /// Specific force (acceleration minus gravity), sensor frame, m/s², if recorded.
    pub accel: Option<DVec3>,
}

/// One trial as read: the camera frames and the sensor samples.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialData {
    /// Trial id.
    pub id: String,
    /// The CSV file.
    pub path: PathBuf,
    /// Camera frames, time order.
    pub camera: Vec<CameraFrame>,
    /// Sensor samples, time order.
    pub imu: Vec<ImuSample>,
}

/// A recording set: metadata and trials.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSet {
    /// The set's folder.
    pub dir: PathBuf,
    /// Its metadata.
    pub meta: Metadata,
    /// Its trials, in the metadata's order.
    pub trials: Vec<TrialData>,
}

/// The orientation columns a CSV may carry (exactly one set).
pub const QUAT_COLUMNS: [&str; 4] = ["q_w_1", "q_x_1", "q_y_1", "q_z_1"];
/// Alternative orientation columns: Z-Y-X Tait–Bryan angles of the sensor relative to
/// the slope frame, q = Rz(yaw) Ry(pitch) Rx(roll) (`docs/frames.md`).
pub const ANGLE_COLUMNS: [&str; 3] = ["roll_deg", "pitch_deg", "yaw_deg"];
/// Marker columns (required).
pub const MARKER_COLUMNS: [&str; 3] = ["marker_x_m", "marker_y_m", "marker_z_m"];
/// Optional raw gyro columns (sensor frame).
pub const GYRO_COLUMNS: [&str; 3] = ["gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s"];
/// Optional raw accelerometer columns (sensor frame, specific force).
pub const ACCEL_COLUMNS: [&str; 3] = ["acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2"];
/// The time column (required, first or anywhere).
pub const TIME_COLUMN: &str = "t_s";

/// Every known column: (base name, unit suffix).
const KNOWN: [(&str, &str); 17] = [
    ("t", "s"),
    ("marker_x", "m"),
    ("marker_y", "m"),
    ("marker_z", "m"),
    ("q_w", "1"),
    ("q_x", "1"),
    ("q_y", "1"),
    ("q_z", "1"),
    ("roll", "deg"),
    ("pitch", "deg"),
    ("yaw", "deg"),
    ("gyro_x", "rad_s"),
    ("gyro_y", "rad_s"),
    ("gyro_z", "rad_s"),
    ("acc_x", "m_s2"),
    ("acc_y", "m_s2"),
    ("acc_z", "m_s2"),
];

/// Quaternion norms further than this from 1 are refused.
pub const QUAT_NORM_TOLERANCE: f64 = 1e-3;

/// Writes one trial's CSV text: rows at the union of camera and sensor times (equal
/// times within 1 ns share a row), empty cells where a stream has no sample.
pub fn trial_csv(camera: &[CameraFrame], imu: &[ImuSample], raw: bool) -> String {
    let mut header = vec![TIME_COLUMN];
    header.extend(MARKER_COLUMNS);
    header.extend(QUAT_COLUMNS);
    if raw {
        header.extend(GYRO_COLUMNS);
        header.extend(ACCEL_COLUMNS);
    }
    let mut s = header.join(",");
    s.push('\n');
    let (mut i, mut j) = (0, 0);
    while i < camera.len() || j < imu.len() {
        let tc = camera.get(i).map_or(f64::INFINITY, |c| c.t);
        let ti = imu.get(j).map_or(f64::INFINITY, |m| m.t);
        let take_c = tc <= ti + 1e-9;
        let take_i = ti <= tc + 1e-9;
        let t = if take_c { tc } else { ti };
        let _ = write!(s, "{t:.9}");
        if take_c {
            let m = camera[i].marker;
            let _ = write!(s, ",{:.7e},{:.7e},{:.7e}", m.x, m.y, m.z);
            i += 1;
        } else {
            s.push_str(",,,");
        }
        if take_i {
            let m = &imu[j];
            let q = m.orientation;
            let _ = write!(s, ",{:.12},{:.12},{:.12},{:.12}", q.w, q.x, q.y, q.z);
            if raw {
                for v in [m.gyro, m.accel] {
                    match v {
                        Some(v) => {
                            let _ = write!(s, ",{:.7e},{:.7e},{:.7e}", v.x, v.y, v.z);
                        }
                        None => s.push_str(",,,"),
                    }
                }
            }
            j += 1;
        } else {
            s.push_str(",,,,");
            if raw {
                s.push_str(",,,,,,");
            }
        }
        s.push('\n');
    }
    s
}

/// Writes a set: `metadata.json` and each trial's CSV into `dir` (which must exist).
/// Each file is written atomically (`carve-io`), the metadata last, so a set whose
/// writing failed has no metadata naming a missing or partial trial.
pub fn write_set(
    dir: &Path,
    meta: &Metadata,
    trials: &[(Vec<CameraFrame>, Vec<ImuSample>)],
    raw: bool,
) -> Result<(), RecordingError> {
    for (entry, (cam, imu)) in meta.trials.iter().zip(trials) {
        let p = dir.join(&entry.file);
        carve_io::write_atomic(&p, trial_csv(cam, imu, raw))?;
    }
    let p = dir.join(METADATA_FILE);
    let text = serde_json::to_string_pretty(meta).map_err(|e| RecordingError::Metadata {
        path: p.clone(),
        line: 0,
        column: 0,
        message: e.to_string(),
    })?;
    carve_io::write_atomic(&p, text + "\n")?;
    Ok(())
}

/// The largest `metadata.json` the reader accepts, bytes (a real one is a few kB).
pub const MAX_METADATA_BYTES: u64 = 16 << 20;
/// The largest trial CSV the reader accepts, bytes: about 2 million rows of the
/// format's ~130 bytes, hours of camera and sensor data at rig rates.
pub const MAX_TRIAL_BYTES: u64 = 256 << 20;
/// A trial whose camera frames span less than this fraction of the median span of its
/// set's trials is refused ([`RecordingError::ShortTrial`]).
pub const SHORT_TRIAL_RATIO: f64 = 0.75;

/// Reads `path` to a string, refusing a file over `limit` bytes before reading it.
fn read_bounded(
    path: &Path,
    limit: u64,
    what: &'static str,
    estimate: impl Fn(u64) -> String,
) -> Result<String, RecordingError> {
    let io = |source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    };
    let size = std::fs::metadata(path).map_err(io)?.len();
    if size > limit {
        return Err(RecordingError::TooLarge {
            path: path.to_path_buf(),
            size,
            limit,
            what,
            estimate: estimate(size),
        });
    }
    std::fs::read_to_string(path).map_err(io)
}

/// Reads a set from its folder: the metadata, then every trial. Files over
/// [`MAX_METADATA_BYTES`] or [`MAX_TRIAL_BYTES`] are refused before they are read, and a
/// trial much shorter than the others of its set (see [`check_trial_spans`]) is refused.
pub fn read_set(dir: &Path) -> Result<RecordingSet, RecordingError> {
    let mpath = dir.join(METADATA_FILE);
    let text = read_bounded(&mpath, MAX_METADATA_BYTES, "metadata.json", |size| {
        format!("{} MiB of JSON", size >> 20)
    })?;
    let meta = parse_metadata(&text, &mpath)?;
    let mut trials = Vec::with_capacity(meta.trials.len());
    let rate = meta.camera_rate_hz.max(meta.imu_rate_hz);
    for entry in &meta.trials {
        let p = dir.join(&entry.file);
        let text = read_bounded(&p, MAX_TRIAL_BYTES, "trial CSV", |size| {
            let rows = size / 130;
            format!(
                "{rows} rows of ~130 bytes, {:.0} s at the metadata's {rate} Hz",
                rows as f64 / rate
            )
        })?;
        trials.push(parse_trial(&text, &p, &entry.id, &meta)?);
    }
    check_trial_spans(&trials)?;
    Ok(RecordingSet {
        dir: dir.to_path_buf(),
        meta,
        trials,
    })
}

/// Refuses a trial whose camera frames span less than [`SHORT_TRIAL_RATIO`] of the median
/// span of the set's trials. Such a trial is almost always a file cut at a line end (or a
/// run stopped early); accepted, it would shrink the window in which every trial, and so
/// every model, is compared, and the report would blame the models for the short window.
/// A set of one trial is not checked.
pub fn check_trial_spans(trials: &[TrialData]) -> Result<(), RecordingError> {
    let span = |t: &TrialData| match (t.camera.first(), t.camera.last()) {
        (Some(a), Some(b)) => b.t - a.t,
        _ => 0.0,
    };
    if trials.len() < 2 {
        return Ok(());
    }
    let mut spans: Vec<f64> = trials.iter().map(span).collect();
    spans.sort_by(f64::total_cmp);
    let m = spans.len();
    let median = if m % 2 == 1 {
        spans[m / 2]
    } else {
        0.5 * (spans[m / 2 - 1] + spans[m / 2])
    };
    for t in trials {
        let s = span(t);
        if s < SHORT_TRIAL_RATIO * median {
            return Err(RecordingError::ShortTrial {
                path: t.path.clone(),
                line: t.camera.last().map_or(0, |c| c.line),
                id: t.id.clone(),
                span_s: s,
                median_s: median,
                ratio: SHORT_TRIAL_RATIO,
            });
        }
    }
    Ok(())
}

/// Parses and checks `metadata.json` text; `path` names it in errors.
pub fn parse_metadata(text: &str, path: &Path) -> Result<Metadata, RecordingError> {
    let meta: Metadata = serde_json::from_str(text).map_err(|e| RecordingError::Metadata {
        path: path.to_path_buf(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })?;
    let bad = |field: &str, message: String| RecordingError::MetadataField {
        path: path.to_path_buf(),
        line: locate_json_key(text, field),
        field: field.to_string(),
        message,
    };
    if meta.format != FORMAT {
        return Err(bad(
            "format",
            format!("is `{}`, expected `{FORMAT}`", meta.format),
        ));
    }
    if meta.trials.is_empty() {
        return Err(bad("trials", "lists no trial".into()));
    }
    for (name, v) in [
        ("camera_rate_hz", meta.camera_rate_hz),
        ("imu_rate_hz", meta.imu_rate_hz),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(bad(
                name,
                format!("= {v}: must be positive and finite (Hz)"),
            ));
        }
    }
    if let Some(g) = meta.max_gap_s {
        if !(g.is_finite() && g > 0.0) {
            return Err(bad("max_gap_s", format!("= {g}: must be positive (s)")));
        }
    }
    if !meta.marker_offset_m.iter().all(|v| v.is_finite()) {
        return Err(bad("marker_offset_m", "must be finite (m)".into()));
    }
    let q = meta.sensor_mounting.board_from_sensor_wxyz;
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(n.is_finite() && (n - 1.0).abs() < QUAT_NORM_TOLERANCE) {
        return Err(bad(
            "board_from_sensor_wxyz",
            format!("has norm {n}: must be a unit quaternion (w, x, y, z)"),
        ));
    }
    if meta.kind == Kind::Synthetic && meta.synthetic.is_none() {
        return Err(bad(
            "kind",
            "is `synthetic` but the `synthetic` provenance section is missing".into(),
        ));
    }
    Ok(meta)
}

/// 1-based line of the first `"key":` in JSON text.
fn locate_json_key(text: &str, key: &str) -> Option<usize> {
    let pat = format!("\"{key}\"");
    text.find(&pat).map(|p| text[..p].matches('\n').count() + 1)
}

struct Columns {
    t: usize,
    marker: [usize; 3],
    quat: Option<[usize; 4]>,
    angles: Option<[usize; 3]>,
    gyro: Option<[usize; 3]>,
    accel: Option<[usize; 3]>,
    count: usize,
}

fn find_all<const N: usize>(header: &[&str], names: [&str; N]) -> Option<[usize; N]> {
    let mut out = [0; N];
    for (k, n) in names.iter().enumerate() {
        out[k] = header.iter().position(|h| h == n)?;
    }
    Some(out)
}

/// Parses the header line, checking names and units.
fn parse_header(line: &str, path: &Path) -> Result<Columns, RecordingError> {
    let err = |column: usize, problem: CsvProblem| RecordingError::Csv {
        path: path.to_path_buf(),
        line: 1,
        column,
        problem,
    };
    let header: Vec<&str> = line.split(',').map(str::trim).collect();
    for (k, h) in header.iter().enumerate() {
        if header[..k].contains(h) {
            return Err(err(k + 1, CsvProblem::DuplicateColumn(h.to_string())));
        }
        // A known quantity with another unit: refuse rather than misread. Columns of
        // unknown quantities are ignored.
        let known = KNOWN.iter().any(|(b, u)| *h == format!("{b}_{u}"));
        if !known {
            let base = KNOWN
                .iter()
                .filter(|(b, _)| h.starts_with(&format!("{b}_")))
                .max_by_key(|(b, _)| b.len());
            if let Some((b, u)) = base {
                return Err(err(
                    k + 1,
                    CsvProblem::WrongUnit {
                        column: h.to_string(),
                        expected: format!("{b}_{u}"),
                    },
                ));
            }
        }
    }
    let missing = |name: &str| err(0, CsvProblem::MissingColumn(name.to_string()));
    let t = header
        .iter()
        .position(|h| *h == TIME_COLUMN)
        .ok_or_else(|| missing(TIME_COLUMN))?;
    let marker = match find_all(&header, MARKER_COLUMNS) {
        Some(m) => m,
        None => {
            let name = MARKER_COLUMNS
                .iter()
                .find(|n| !header.contains(n))
                .copied()
                .unwrap_or("marker_x_m");
            return Err(missing(name));
        }
    };
    let quat = find_all(&header, QUAT_COLUMNS);
    let angles = find_all(&header, ANGLE_COLUMNS);
    if quat.is_none() && angles.is_none() {
        let name = QUAT_COLUMNS
            .iter()
            .find(|n| !header.contains(n))
            .copied()
            .unwrap_or("q_w_1");
        return Err(err(
            0,
            CsvProblem::MissingColumn(format!(
                "{name} (orientation: q_w_1, q_x_1, q_y_1, q_z_1 or roll_deg, pitch_deg, yaw_deg)"
            )),
        ));
    }
    if quat.is_some() && angles.is_some() {
        return Err(err(
            0,
            CsvProblem::Other(
                "both quaternion and angle orientation columns: give one of them".into(),
            ),
        ));
    }
    Ok(Columns {
        t,
        marker,
        quat,
        angles,
        gyro: find_all(&header, GYRO_COLUMNS),
        accel: find_all(&header, ACCEL_COLUMNS),
        count: header.len(),
    })
}

/// Parses one trial's CSV text; `path` names it in errors. Checks: the header (missing
/// columns, wrong units), the field count of each row, numbers (non-finite refused),
/// strictly increasing times (duplicates and steps back refused), groups of cells all
/// present or all empty, gaps in each stream up to the metadata's limit, unit
/// quaternions, at least two camera frames and two sensor samples, and a final newline
/// (a file without one is refused as cut short).
pub fn parse_trial(
    text: &str,
    path: &Path,
    id: &str,
    meta: &Metadata,
) -> Result<TrialData, RecordingError> {
    let err = |line: usize, column: usize, problem: CsvProblem| RecordingError::Csv {
        path: path.to_path_buf(),
        line,
        column,
        problem,
    };
    let mut lines = text.lines().enumerate();
    let header_line = lines
        .next()
        .map(|(_, l)| l)
        .ok_or_else(|| err(1, 0, CsvProblem::Other("empty file: no header".into())))?;
    let cols = parse_header(header_line.trim_start_matches('\u{feff}'), path)?;
    if !text.ends_with('\n') {
        // A copy or export cut inside the last number leaves a row that still has every
        // field and parses: only the missing newline shows it.
        return Err(err(text.lines().count(), 0, CsvProblem::NoFinalNewline));
    }
    let gap_limit = meta.gap_limit_s();
    let mut camera: Vec<CameraFrame> = Vec::new();
    let mut imu: Vec<ImuSample> = Vec::new();
    let mut last_t: Option<f64> = None;
    for (k, raw_line) in lines {
        let line = k + 1;
        if raw_line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = raw_line.split(',').map(str::trim).collect();
        if cells.len() != cols.count {
            return Err(err(
                line,
                cells.len().min(cols.count) + 1,
                CsvProblem::FieldCount {
                    expected: cols.count,
                    found: cells.len(),
                },
            ));
        }
        let number = |c: usize| -> Result<Option<f64>, RecordingError> {
            let s = cells[c];
            if s.is_empty() {
                return Ok(None);
            }
            let v: f64 = s
                .parse()
                .map_err(|_| err(line, c + 1, CsvProblem::NotANumber(s.to_string())))?;
            if !v.is_finite() {
                return Err(err(line, c + 1, CsvProblem::NonFinite(s.to_string())));
            }
            Ok(Some(v))
        };
        let group = |idx: &[usize]| -> Result<Option<Vec<f64>>, RecordingError> {
            let vals: Vec<Option<f64>> =
                idx.iter().map(|&c| number(c)).collect::<Result<_, _>>()?;
            if vals.iter().all(Option::is_none) {
                return Ok(None);
            }
            if let Some(p) = vals.iter().position(Option::is_none) {
                return Err(err(line, idx[p] + 1, CsvProblem::EmptyCell));
            }
            Ok(Some(vals.into_iter().flatten().collect()))
        };
        let t = number(cols.t)?.ok_or_else(|| err(line, cols.t + 1, CsvProblem::EmptyCell))?;
        if let Some(prev) = last_t {
            if t == prev {
                return Err(err(line, cols.t + 1, CsvProblem::DuplicateTime(t)));
            }
            if t < prev {
                return Err(err(line, cols.t + 1, CsvProblem::TimeGoesBack { t, prev }));
            }
        }
        last_t = Some(t);
        if let Some(m) = group(&cols.marker)? {
            if let Some(prev) = camera.last() {
                if t - prev.t > gap_limit {
                    return Err(err(
                        line,
                        cols.t + 1,
                        CsvProblem::Gap {
                            stream: "camera",
                            from: prev.t,
                            to: t,
                            limit: gap_limit,
                        },
                    ));
                }
            }
            camera.push(CameraFrame {
                t,
                marker: DVec3::new(m[0], m[1], m[2]),
                line,
            });
        }
        let orientation = if let Some(q) = cols.quat {
            match group(&q)? {
                Some(v) => {
                    let q = DQuat::from_xyzw(v[1], v[2], v[3], v[0]);
                    let n = q.length();
                    if (n - 1.0).abs() > QUAT_NORM_TOLERANCE {
                        return Err(err(
                            line,
                            cols.quat.map_or(0, |q| q[0] + 1),
                            CsvProblem::NotUnit(n),
                        ));
                    }
                    Some(q.normalize())
                }
                None => None,
            }
        } else if let Some(a) = cols.angles {
            group(&a)?.map(|v| {
                carve_ride::orientation_from_angles(
                    v[2].to_radians(),
                    v[1].to_radians(),
                    v[0].to_radians(),
                )
            })
        } else {
            None
        };
        let gyro = match cols.gyro {
            Some(g) => group(&g)?.map(|v| DVec3::new(v[0], v[1], v[2])),
            None => None,
        };
        let accel = match cols.accel {
            Some(g) => group(&g)?.map(|v| DVec3::new(v[0], v[1], v[2])),
            None => None,
        };
        match orientation {
            Some(orientation) => {
                if let Some(prev) = imu.last() {
                    if t - prev.t > gap_limit {
                        return Err(err(
                            line,
                            cols.t + 1,
                            CsvProblem::Gap {
                                stream: "sensor",
                                from: prev.t,
                                to: t,
                                limit: gap_limit,
                            },
                        ));
                    }
                }
                imu.push(ImuSample {
                    t,
                    orientation,
                    gyro,
                    accel,
                });
            }
            None => {
                if gyro.is_some() || accel.is_some() {
                    let c = cols
                        .quat
                        .map_or_else(|| cols.angles.map_or(0, |a| a[0]), |q| q[0]);
                    return Err(err(line, c + 1, CsvProblem::EmptyCell));
                }
            }
        }
        if camera.last().is_none_or(|c| c.t != t) && imu.last().is_none_or(|m| m.t != t) {
            return Err(err(
                line,
                cols.marker[0] + 1,
                CsvProblem::Other("row has neither a camera frame nor a sensor sample".into()),
            ));
        }
    }
    let last_line = text.lines().count().max(1);
    if camera.len() < 2 {
        return Err(err(last_line, 0, CsvProblem::TooShort("camera frames")));
    }
    if imu.len() < 2 {
        return Err(err(last_line, 0, CsvProblem::TooShort("sensor samples")));
    }
    Ok(TrialData {
        id: id.to_string(),
        path: path.to_path_buf(),
        camera,
        imu,
    })
}
