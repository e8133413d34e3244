//! The snow-model trait shared by the linear spring terrain and the DEM bed.

use glam::DVec3;

use crate::body::{BoardState, Pose, RigidBody, Wrench};

/// An error reported by a snow model (its message names what went wrong).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct SnowError(pub String);

/// The largest stable time step of a snow model for a given board, with its derivation.
#[derive(Debug, Clone, PartialEq)]
pub struct StableStep {
    /// Largest stable step, s (`f64::INFINITY` when the model sets no limit).
    pub dt_max: f64,
    /// How `dt_max` was obtained, with the numbers (for error messages).
    pub reason: String,
}

/// How the board is held while it comes to rest on the snow ([`Snow::settle`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Hold {
    /// Let go: the board finds its full equilibrium (sinkage, pitch and edge angle).
    #[default]
    Free,
    /// Held at the requested attitude (level) while it sinks, as a hand or a placement
    /// rig holds a board before letting go: only the height is found, and the moment of
    /// an off-centre load acts at the release, tipping the board onto its loaded edge.
    Level,
}

/// A snow model the board rides on.
///
/// Contract with the run loop, which owns the board's rigid-body integration:
///
/// 1. [`Snow::settle`] is called once before the run with the requested initial pose;
///    the model returns the pose in which the board rests on it (the linear spring model
///    solves for the equilibrium sinkage, roll and pitch; the DEM bed lowers the board
///    onto the settled bed).
/// 2. [`Snow::max_stable_step`] is asked once; a step above it is refused.
/// 3. Each step, [`Snow::step`] gets the board's state at time t (slope frame) and the
///    step `dt`; it returns the contact wrench on the board at time t (force, and moment
///    about the board's centre of mass [`BoardState::cog`], slope frame) and advances its
///    own state (if any) from t to t + dt with the board treated as a kinematic body
///    moving with the state's velocities. The run loop then advances the board.
pub trait Snow: Send {
    /// A short name for reports, e.g. `"linear-spring"` or `"dem"`.
    fn name(&self) -> &str;

    /// Returns the pose in which the board rests on the snow, starting from `requested`
    /// (whose in-plane position and heading the model keeps), held as `hold` says.
    /// `gravity` is the gravitational acceleration in the slope frame, m/s². The default
    /// keeps `requested`.
    fn settle(
        &mut self,
        body: &RigidBody,
        gravity: DVec3,
        requested: Pose,
        hold: Hold,
    ) -> Result<Pose, SnowError> {
        let _ = (body, gravity, hold);
        Ok(requested)
    }

    /// The largest stable explicit time step for this board, s.
    fn max_stable_step(&self, body: &RigidBody, gravity: DVec3) -> StableStep;

    /// Contact wrench on the board at `state`, then advance the snow by `dt` seconds.
    fn step(&mut self, state: &BoardState, dt: f64) -> Result<Wrench, SnowError>;

    /// A short note on the model's own state for progress lines (e.g. the DEM bed's awake
    /// particles). Called at the progress interval only. Default none.
    fn progress_note(&self) -> Option<String> {
        None
    }

    /// Writes the model's own outputs after a run into `dir` (e.g. the groove a DEM bed
    /// keeps), given the board centre's path in the slope plane (x, y in m); returns the
    /// files written. Default none.
    fn write_outputs(
        &self,
        dir: &std::path::Path,
        path_xy: &[(f64, f64)],
    ) -> Result<Vec<std::path::PathBuf>, SnowError> {
        let _ = (dir, path_xy);
        Ok(Vec::new())
    }

    /// The model's own state between two steps, as bytes that [`Snow::restore_state`]
    /// of a model built the same way (same scenario) turns back into this state, so
    /// that the run continues bit for bit (for checkpoints).
    ///
    /// `None` (the default) when the model has no state it can save: either it keeps
    /// none (its wrench depends on the board's state alone, as the linear spring model
    /// without a hardness) or saving it is not supported. The caller, which knows the
    /// scenario, tells the two apart.
    fn save_state(&self) -> Option<Vec<u8>> {
        None
    }

    /// Restores a state taken by [`Snow::save_state`] from a model built the same way,
    /// before a continued run's first step (settling is not repeated). On an error the
    /// model is unchanged; the message names the field that could not be used.
    ///
    /// The default, for a model without state, accepts only the empty state.
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), SnowError> {
        if bytes.is_empty() {
            Ok(())
        } else {
            Err(SnowError(format!(
                "the {} snow model keeps no state, but {} bytes of it were given",
                self.name(),
                bytes.len()
            )))
        }
    }

    /// Tells the model that a checkpoint holding its state ([`Snow::save_state`]) was
    /// written whole to `path` (or that a run resumed from it), so that a later failure
    /// can name the last good checkpoint (the DEM bed's blow-up errors do). Default:
    /// nothing.
    fn checkpoint_written(&mut self, path: &std::path::Path) {
        let _ = path;
    }
}

/// Largest step of the run loop's semi-implicit Euler scheme for a linear system with
/// stiffness-to-inertia ratio `omega2` (rad²/s², the squared highest natural frequency)
/// and damping-to-inertia ratio `gamma` (1/s).
///
/// For x'' = −ω² x − γ x', updating v first and then x with the new v, the
/// amplification matrix has trace 2 − ω²dt² − γdt and determinant 1 − γdt; the Jury
/// conditions give stability exactly when ω² dt² + 2 γ dt < 4 (and γ dt < 2). The
/// returned step solves ω² dt² + 2 γ dt = 4. Returns infinity when both are zero.
pub fn stable_step_limit(omega2: f64, gamma: f64) -> f64 {
    let omega2 = omega2.max(0.0);
    let gamma = gamma.max(0.0);
    if omega2 <= 0.0 {
        if gamma <= 0.0 {
            return f64::INFINITY;
        }
        return 2.0 / gamma;
    }
    (-gamma + (gamma * gamma + 4.0 * omega2).sqrt()) / omega2
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form limit separates growing from bounded oscillations of the scheme.
    #[test]
    fn stable_limit_matches_scheme() {
        for &(w2, g) in &[(1.0e4, 0.0), (1.0e4, 50.0), (2.0e3, 400.0)] {
            let dt_max = stable_step_limit(w2, g);
            let grows = |dt: f64| {
                let (mut x, mut v) = (1.0_f64, 0.0_f64);
                for _ in 0..20_000 {
                    v += dt * (-w2 * x - g * v);
                    x += dt * v;
                }
                (x.abs() + v.abs() / w2.sqrt() >= 1.0e3) || !x.is_finite()
            };
            assert!(!grows(0.98 * dt_max), "w2 {w2} g {g}");
            assert!(grows(1.02 * dt_max), "w2 {w2} g {g}");
        }
        assert!(stable_step_limit(0.0, 0.0).is_infinite());
    }
}
