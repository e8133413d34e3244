//! Errors of the bed: each says what is wrong and what would be valid.

use std::path::PathBuf;

/// What can go wrong building, loading or riding a bed.
#[derive(Debug, thiserror::Error)]
pub enum BedError {
    /// A field outside its valid range.
    #[error("bed field `{field}` = {value}: {valid}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// Its value.
        value: String,
        /// What would be valid.
        valid: String,
    },
    /// The particles do not fit on the slope in one layer.
    #[error("{count} particles of radius {radius} m do not fit in one layer on {width} m × {length} m (at most {fit} do); lower `particles` or enlarge the slope")]
    DoesNotFit {
        /// Particles asked for.
        count: usize,
        /// Their radius, m.
        radius: f64,
        /// Slope width, m.
        width: f64,
        /// Slope length, m.
        length: f64,
        /// How many fit.
        fit: usize,
    },
    /// The solver refused or failed.
    #[error("DEM solver: {0}")]
    Solver(#[from] carve_dem::DemError),
    /// The bed did not come to rest.
    #[error("the bed did not settle within `settle_max_s` = {max_s} s of simulated time ({phase}): {}", not_settled_reason(*speed, *threshold, *awake, *quiet_steps, *sleep_speed, *spin, *angular_threshold))]
    NotSettled {
        /// Which settling phase.
        phase: &'static str,
        /// Fastest spin of an awake particle at the end, rad/s.
        spin: f64,
        /// Spin below which a step counts as quiet, rad/s.
        angular_threshold: f64,
        /// The time limit, s.
        max_s: f64,
        /// Largest speed in the last step, m/s.
        speed: f64,
        /// The speed threshold `settle_speed_m_s`, m/s.
        threshold: f64,
        /// Mobile particles still awake (0 without sleeping).
        awake: usize,
        /// Quiet steps a particle needs to sleep.
        quiet_steps: u32,
        /// Speed below which a step counts as quiet, m/s.
        sleep_speed: f64,
    },
    /// A cache file could not be written.
    #[error("cannot write the bed cache {path}: {source}")]
    CacheWrite {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The board mesh could not be used.
    #[error("board mesh: {0}")]
    Board(String),
    /// The worker threads that settle a bed could not be started.
    #[error("cannot start {threads} worker threads to settle the bed: {reason}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// The system's reason.
        reason: String,
    },
}

/// Why a bed is not at rest, in words that name the criterion that failed.
fn not_settled_reason(
    speed: f64,
    threshold: f64,
    awake: usize,
    quiet_steps: u32,
    sleep_speed: f64,
    spin: f64,
    angular_threshold: f64,
) -> String {
    if speed < threshold && awake > 0 && spin >= angular_threshold {
        format!("every particle is slower than `settle_speed_m_s` = {threshold:.1e} m/s, but {awake} are still awake because some spin (up to {spin:.3} rad/s, at or above `sleep.angular_speed` = {angular_threshold} rad/s) and wake their neighbours: under the spring-only friction cap (HistorySpringCap) the dashpot can push |r F_s| past the rolling threshold near separation and start a particle turning, and the paper's rolling law then never applies a torque that stops it; use `law.tangential: HistoryTotalCap` or free rolling, or raise `sleep.angular_speed`")
    } else if speed >= threshold {
        format!("the fastest particle still moves at {speed:.3e} m/s (threshold `settle_speed_m_s` = {threshold:.1e} m/s); raise settle_max_s, or check that the base holds the bed")
    } else {
        format!("every particle is slower than `settle_speed_m_s` = {threshold:.1e} m/s, but {awake} are still awake: a particle sleeps after `sleep.quiet_steps` = {quiet_steps} consecutive steps below `sleep.speed` = {sleep_speed:.1e} m/s, and these keep being woken by a moving neighbour or a creeping contact; raise settle_max_s or let the bed settle without sleeping")
    }
}

/// What can go wrong reading a snow material file ([`crate::SnowMaterial`]).
#[derive(Debug, thiserror::Error)]
pub enum MaterialError {
    /// The file could not be read (the message names it).
    #[error(transparent)]
    Read(#[from] carve_io::ReadError),
    /// The file is not valid RON for a material: syntax, an unknown or missing field
    /// (named), a wrong type; with the file, line and column.
    #[error(transparent)]
    Parse(#[from] carve_io::ParseError),
    /// A field's value is out of range.
    #[error("{}field `{field}` = {value}: {reason}", located(path, line))]
    Invalid {
        /// The file, when the material came from one.
        path: Option<PathBuf>,
        /// 1-based line of the field, when it could be located.
        line: Option<usize>,
        /// Dotted path of the field, e.g. `mu_dynamic`.
        field: String,
        /// The offending value.
        value: String,
        /// What is wrong, with the valid range.
        reason: String,
    },
}

impl MaterialError {
    /// A range violation, located in `text` read from `path` when given.
    pub(crate) fn invalid(v: carve_io::Violation, file: Option<(&str, &std::path::Path)>) -> Self {
        MaterialError::Invalid {
            path: file.map(|(_, p)| p.to_path_buf()),
            line: file.and_then(|(t, _)| v.line_in(t)),
            field: v.field,
            value: v.value,
            reason: v.reason,
        }
    }
}

/// `file:line: ` before a message (carve-io's [`carve_io::location`]); a value given in
/// code has neither.
fn located(path: &Option<PathBuf>, line: &Option<usize>) -> String {
    match path {
        Some(p) => carve_io::location(Some(p), *line),
        None => String::new(),
    }
}
