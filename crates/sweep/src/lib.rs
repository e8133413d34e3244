//! carve-sweep: design sweeps over scenarios (`docs/sweep.md`).
//!
//! A sweep file (RON, [`SweepFile`]) names a base scenario and axes: a board file, a
//! field of the board file (`board.sidecut.Radius`), or a field of the scenario
//! (`slope.angle_deg`, `seed`, `snow.LinearSpring.mu_b`, `snow.Dem.bed.base`), each with
//! a list of values, combined as a full grid or as an explicit list. [`plan`] resolves
//! every point into a complete scenario and board (canonical RON text) with a stable id,
//! the FNV-1a 64 hash of that text ([`fnv1a64`]), so a point is the same point wherever
//! and whenever it runs.
//!
//! - Locally, [`run_local`] runs the points in parallel (rayon across points), skips
//!   the finished ones, records a failed point's error and goes on.
//! - On a Slurm cluster, [`slurm`] writes a job array, one task per point, each running
//!   `carve sweep-point DIR INDEX` ([`run_indexed`]), and submits it with `sbatch`.
//! - [`gather`] merges the points' `summary.json` into `results.csv` and draws each
//!   metric against each axis (`plots/*.png`, `plots/*.svg`).
//!
//! Output layout of a sweep directory `DIR`:
//!
//! ```text
//! DIR/sweep.json                 the plan: axes, points (index, id, values)
//! DIR/points/<id>/scenario.ron   the resolved scenario (board: "board.ron")
//! DIR/points/<id>/board.ron      the resolved board
//! DIR/points/<id>/summary.json   written last, atomically: the point is finished
//! DIR/points/<id>/error.txt      a failed point's error
//! DIR/results.csv                one row per point, by index
//! DIR/plots/<axis>.png|svg       each metric against that axis
//! DIR/sweep.sbatch               the Slurm job array (with --slurm)
//! ```

mod error;
mod gather;
mod resolve;
mod run;
pub mod slurm;
mod spec;

pub use error::SweepError;
pub use gather::{gather, Gathered, METRICS, PLOTTED_METRICS};
pub use resolve::{fnv1a64, plan, plan_file, Plan, Point};
pub use run::{
    read_plan, run_indexed, run_local, run_point, write_plan, Event, Outcome, PointStatus,
};
pub use spec::{Axis, Combine, SweepFile, Value, MAX_POINTS};
