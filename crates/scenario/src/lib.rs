//! carve-scenario: scenario files, shared by the `carve` command and the validation
//! harness.
//!
//! A scenario (RON, every field documented in [`Scenario`] with its unit and default)
//! names a board file, the slope, the snow model, the start, the duration and the step.
//! [`load`] reads and validates one, with errors that name the file, the line and the
//! field; [`Scenario::prepare`] builds the board, the snow model and the run
//! configuration, refusing a step above the snow model's stable limit; [`output`] writes
//! a run's `timeseries.csv` and `summary.json`.
//!
//! ```ron
//! (
//!     name: "R600 on the linear spring slope",
//!     board: "../boards/r600.ron",
//!     slope: (angle_deg: 23.0, width_m: 1.5, length_m: 2.7, start_from_top_m: 0.25),
//!     snow: LinearSpring(
//!         k_n_per_m3: 1.67e5,
//!         mu_b: 0.122,
//!         slip_speed_m_s: 0.001,
//!         reaction: ElementNormal,
//!     ),
//!     start: (x_m: 0.0, y_m: 0.0, heading_deg: 0.0),
//!     duration_s: 1.2,
//!     time_step_s: 1e-4,
//!     output_interval_s: 1e-3,
//! )
//! ```

mod effects;
mod error;
mod friction_law;
pub mod output;
mod prepare;
mod spec;
mod truth;

pub use effects::{Drag, Effects, SpeedFriction};
pub use error::ScenarioError;
pub use friction_law::{FrictionLaw, FrictionLawSnow, FRICTION_LAW_SLIP_SPEED_M_S};
pub use prepare::{
    apply_material, bed_cache_root, prepare_file, set_bed_cache_root, Prepared, REPORT_TIME_S,
};
pub use spec::{load, parse, Scenario, Slope, SnowModel, Start, MAX_OUTPUT_ROWS};
pub use truth::{Scatter, Sensor};
