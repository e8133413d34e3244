//! The DEM bed as a snow model the board rides on.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use carve_board::Board;
use carve_dem::{ContactParams, MeshShape, RigidBody as DemBody, World};
use carve_ride::{BoardState, Hold, Pose, RigidBody, Snow, SnowError, StableStep, Wrench};
use glam::DVec3;

use crate::build::{self, Origin};
use crate::error::BedError;
use crate::snow_state::DemSnowStateError;
use crate::spec::{BedSpec, Layout, SlopeGeometry};

/// How the board is put down on the bed before the run (`docs/dem-bed.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Height above the bed's highest particle under the board where lowering starts, m:
    /// above the tops of the particles centred under the board's horizontal bounds, or,
    /// where a particle centred beside them reaches in as high as that, above its cap.
    pub clearance_m: f64,
    /// Lowering speed until the first contact, m/s.
    pub approach_m_s: f64,
    /// After the first contact the board sinks under its weight (its motion normal to
    /// the slope integrated, position across and along and attitude held) until it
    /// moves slower than this, m/s, and the bed carries its weight to `load_tolerance`.
    pub rest_speed_m_s: f64,
    /// Relative difference between the bed's normal force and the weight's normal
    /// component at which the board counts as carried.
    pub load_tolerance: f64,
    /// ... for this many consecutive steps.
    pub rest_steps: u32,
    /// Release the board after this much simulated time of lowering even if it still
    /// sinks (a yielding bed may creep for seconds under a board held level), s.
    pub max_s: f64,
}

impl Default for Placement {
    fn default() -> Self {
        Self {
            clearance_m: 2e-3,
            approach_m_s: 0.05,
            rest_speed_m_s: 1e-4,
            load_tolerance: 0.02,
            rest_steps: 200,
            max_s: 0.5,
        }
    }
}

/// Over the horizontal bounds `lo`..`hi` (their x and y; m): the highest top of the
/// particles centred within them, and the highest point at which a particle centred
/// outside them, closer than its radius, reaches in (its sphere's height at the bounds);
/// −∞ where there is none.
fn heights_under(lo: DVec3, hi: DVec3, position: &[DVec3], radius: &[f64]) -> (f64, f64) {
    let (mut top, mut cap) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for (&x, &r) in position.iter().zip(radius) {
        let dx = (lo.x - x.x).max(x.x - hi.x).max(0.0);
        let dy = (lo.y - x.y).max(x.y - hi.y).max(0.0);
        if dx == 0.0 && dy == 0.0 {
            top = top.max(x.z + r);
        } else if dx * dx + dy * dy < r * r {
            cap = cap.max(x.z + (r * r - dx * dx - dy * dy).sqrt());
        }
    }
    (top, cap)
}

/// Where lowering starts (m): `clearance` above `top`, the highest top of the particles
/// centred under the board, unless `cap`, the highest point of a particle reaching in
/// from beside it, stands at that height or above; then `clearance` above `cap`.
fn start_height(top: f64, cap: f64, clearance: f64) -> f64 {
    let start = top + clearance;
    if cap >= start {
        cap + clearance
    } else {
        start
    }
}

/// A board riding a DEM bed: the bed's world with the board as a kinematic mesh body that
/// the run loop moves each step.
pub struct DemSnow {
    world: World,
    placement: Placement,
    /// Particle positions when the board was released (m).
    released: Vec<DVec3>,
    origin: Origin,
    /// Set when the board was released before it came to rest on the bed.
    placement_note: Option<String>,
    /// How far the board sank after first touching the bed while it was placed, m.
    placement_sink: f64,
    /// Half-width of a strip bed (m), which the board must not leave.
    strip_half_width: Option<f64>,
}

impl std::fmt::Debug for DemSnow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DemSnow")
            .field("particles", &self.world.particles().len())
            .field("origin", &self.origin)
            .finish()
    }
}

impl DemSnow {
    /// The settled bed (cached or built, see [`build::settled_state`]) with `board`'s
    /// mesh as a kinematic body. `contact_mesh` is the board whose mesh the particles
    /// touch (it may be a coarser meshing of the same board); `board` gives the mass
    /// properties. `base_dir` anchors the spec's relative cache folder.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        spec: &BedSpec,
        geom: &SlopeGeometry,
        gravity: DVec3,
        dt: f64,
        board: &Board,
        contact_mesh: &Board,
        board_contact: ContactParams,
        base_dir: &Path,
        progress: &mut dyn FnMut(&str),
    ) -> Result<Self, BedError> {
        let strip_half_width = match spec.layout {
            Layout::Strip { width_m, .. } => {
                // The board's planform must fit with room to turn: its width and 50 mm
                // on each side (the spring model's boards drift under 30 mm by 0.8 s).
                let need = board.spec.width_m + 0.1;
                if width_m < need {
                    return Err(BedError::Invalid {
                        field: "layout.width_m",
                        value: width_m.to_string(),
                        valid: format!(
                            "must be at least the board's width plus 50 mm on each side ({need} m for {}): the board's path must stay on the strip",
                            board.name
                        ),
                    });
                }
                Some(width_m / 2.0)
            }
            _ => None,
        };
        let (state, origin) = build::settled_state(spec, geom, gravity, base_dir, progress)?;
        let shape = MeshShape::new(
            contact_mesh.mesh.vertices.clone(),
            contact_mesh.mesh.triangles.clone(),
            &format!("board {}", board.name),
        )?;
        let mut body = DemBody::kinematic(
            Arc::new(shape),
            0,
            DVec3::new(0.0, 0.0, 1.0),
            glam::DQuat::IDENTITY,
        );
        body.com_local = board.mass.cog;
        body.mass = board.mass.mass;
        // The bed was settled with the spec's own frictions; the run takes its ride
        // frictions (`BedSpec::ride_friction`).
        let (mut world, ids) = build::laid_world(
            &spec.ride_spec(),
            geom,
            gravity,
            dt,
            board_contact,
            vec![body],
        )?;
        world.body_mut(0)?.material = ids.board;
        world.import_state(&state)?;
        Ok(Self {
            released: world.particles().position.clone(),
            world,
            placement: Placement::default(),
            origin,
            placement_note: None,
            placement_sink: 0.0,
            strip_half_width,
        })
    }

    /// The particle world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Where the settled bed came from.
    pub fn origin(&self) -> &Origin {
        &self.origin
    }

    /// Particle positions when the board was released, m.
    pub fn released_positions(&self) -> &[DVec3] {
        &self.released
    }

    /// How far the board sank after it first touched the bed while it was placed, m.
    pub fn placement_sink_m(&self) -> f64 {
        self.placement_sink
    }

    /// Why the board was released before it came to rest, if it was.
    pub fn placement_note(&self) -> Option<&str> {
        self.placement_note.as_deref()
    }

    /// How the board is put down.
    pub fn set_placement(&mut self, p: Placement) {
        self.placement = p;
    }

    /// The bed's state between two steps of a run, as bytes
    /// ([`crate::snow_state`]'s layout): the solver's [`carve_dem::DemState`] (particles,
    /// the board body, every contact history, sleep flags, time, steps) and what
    /// [`Snow::settle`] set and the groove outputs read (the released positions, the
    /// placement's sink and note). [`DemSnow::restore`] of a bed built from the same
    /// scenario continues the run bit for bit.
    pub fn save(&self) -> Vec<u8> {
        crate::snow_state::encode(
            &self.world.state(),
            &self.released,
            self.placement_sink,
            self.placement_note.as_deref(),
        )
    }

    /// Restores a state taken by [`DemSnow::save`] from a bed built from the same
    /// scenario (same particles, walls and board). Checks everything first; on an error
    /// the bed is unchanged and the error names the field.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<(), DemSnowStateError> {
        let saved = crate::snow_state::decode(bytes)?;
        let n = self.world.particles().len();
        if saved.released.len() != n {
            return Err(DemSnowStateError {
                field: "released".into(),
                offset: 0,
                message: format!(
                    "{} positions, the bed has {n} particles (not the bed it was saved from)",
                    saved.released.len()
                ),
            });
        }
        // World::restore checks the solver state against this world and leaves it
        // unchanged when it does not fit, so nothing below runs half-way.
        self.world
            .restore(&saved.dem)
            .map_err(|e| DemSnowStateError {
                field: "dem_state".into(),
                offset: 0,
                message: e.to_string(),
            })?;
        self.released = saved.released;
        self.placement_sink = saved.placement_sink_m;
        self.placement_note = saved.placement_note;
        Ok(())
    }

    fn set_board(&mut self, state: &BoardState) -> Result<(), SnowError> {
        let b = self
            .world
            .body_mut(0)
            .map_err(|e| SnowError(e.to_string()))?;
        b.position = state.origin;
        b.orientation = state.orientation;
        b.velocity = state.velocity;
        b.angular_velocity = state.angular_velocity;
        Ok(())
    }

    /// [`heights_under`] the board's horizontal bounds at `pose` (its world bounding box):
    /// a board edge that runs along the bounds, as the straight Rst's does over its whole
    /// length, lies over the caps of particles centred beside them.
    fn heights_under_board(&mut self, pose: Pose) -> Result<(f64, f64), SnowError> {
        self.set_board(&BoardState::at_rest(pose, DVec3::ZERO))?;
        let (lo, hi) = self.world.bodies()[0].world_aabb();
        let p = self.world.particles();
        let (top, cap) = heights_under(lo, hi, &p.position, &p.radius);
        if top.is_finite() {
            Ok((top, cap))
        } else {
            Err(SnowError(
                "no particles under the board's start position".into(),
            ))
        }
    }
}

impl Snow for DemSnow {
    fn name(&self) -> &str {
        "dem"
    }

    /// Lowers the board, held at the requested in-plane position and attitude, onto the
    /// bed: at a constant speed until it first touches, then sinking under its weight
    /// (only its motion normal to the slope free) until it rests on the bed. Returns that
    /// pose; the run then releases it. The attitude is always held, so `hold` changes
    /// nothing: both readings of it are this placement.
    fn settle(
        &mut self,
        body: &RigidBody,
        gravity: DVec3,
        requested: Pose,
        _hold: Hold,
    ) -> Result<Pose, SnowError> {
        let pl = self.placement;
        let dt = self.world.config().dt;
        let mut pose = requested;
        // The base's lowest point in the board frame (the board frame's z = 0 is the base):
        // the clearance above the particles under the board, or above a particle reaching
        // in from beside it that would stand as high (the board must start apart from the
        // bed, or its first step presses a particle in by millimetres).
        let (top, cap) = self.heights_under_board(requested)?;
        pose.origin.z = start_height(top, cap, pl.clearance_m);
        let weight_n = body.mass * (-gravity.z);
        let mut touched = false;
        let mut v = -pl.approach_m_s;
        let mut resting = 0u32;
        let (mut f_last, mut z_touch) = (0.0, f64::NAN);
        let steps = (pl.max_s / dt).ceil() as u64;
        for _ in 0..steps {
            let mut st = BoardState::at_rest(pose, body.cog);
            st.velocity = DVec3::new(0.0, 0.0, v);
            self.set_board(&st)?;
            let stats = self.world.step().map_err(|e| SnowError(e.to_string()))?;
            let f = self.world.bodies()[0].contact_force.z;
            f_last = f;
            if !touched && stats.body_contacts > 0 {
                touched = true;
                z_touch = pose.origin.z;
            }
            if touched {
                // Semi-implicit Euler of the normal motion, as the run loop integrates.
                v += (f - weight_n) / body.mass * dt;
                let carried = (f - weight_n).abs() <= pl.load_tolerance * weight_n;
                resting = if carried && v.abs() < pl.rest_speed_m_s {
                    resting + 1
                } else {
                    0
                };
                if resting >= pl.rest_steps {
                    self.released = self.world.particles().position.clone();
                    self.placement_sink = z_touch - pose.origin.z;
                    return Ok(pose);
                }
            }
            pose.origin.z += v * dt;
        }
        if !touched {
            return Err(SnowError(format!(
                "the board never touched the bed within {} s of lowering",
                pl.max_s
            )));
        }
        self.released = self.world.particles().position.clone();
        self.placement_sink = z_touch - pose.origin.z;
        self.placement_note = Some(format!(
            "released after {} s of lowering while still sinking: the bed carried {f_last:.3} N of the weight's {weight_n:.3} N normal to the slope, the board moved at {v:.2e} m/s and had sunk {:.2} mm since it first touched",
            pl.max_s,
            (z_touch - pose.origin.z) * 1e3
        ));
        Ok(pose)
    }

    fn progress_note(&self) -> Option<String> {
        Some(format!(
            "{} of {} particles awake",
            self.world.awake_count(),
            self.world.particles().len()
        ))
    }

    fn write_outputs(&self, dir: &Path, path_xy: &[(f64, f64)]) -> Result<Vec<PathBuf>, SnowError> {
        crate::groove::write_outputs(self, dir, path_xy).map_err(|e| SnowError(e.to_string()))
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        Some(self.save())
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), SnowError> {
        self.restore(bytes).map_err(|e| SnowError(e.to_string()))
    }

    /// Remembers `path` in the world, whose blow-up errors name it as the last good
    /// checkpoint to go back to.
    fn checkpoint_written(&mut self, path: &Path) {
        self.world.set_last_checkpoint(Some(path.to_path_buf()));
    }

    fn max_stable_step(&self, _body: &RigidBody, _gravity: DVec3) -> StableStep {
        let l = self.world.step_limit();
        StableStep {
            dt_max: l.dt,
            reason: l.reason.clone(),
        }
    }

    fn step(&mut self, state: &BoardState, dt: f64) -> Result<Wrench, SnowError> {
        if self.world.config().dt != dt {
            self.world
                .set_dt(dt)
                .map_err(|e| SnowError(e.to_string()))?;
        }
        self.set_board(state)?;
        self.world.step().map_err(|e| SnowError(e.to_string()))?;
        let b = &self.world.bodies()[0];
        if let Some(hw) = self.strip_half_width {
            let (lo, hi) = b.world_aabb();
            if lo.y < -hw || hi.y > hw {
                return Err(SnowError(format!(
                    "the board left the strip bed (|y| up to {:.3} m, the strip ends at {hw} m) at t = {:.4} s: widen `layout.width_m`",
                    lo.y.abs().max(hi.y.abs()),
                    self.world.time()
                )));
            }
        }
        Ok(Wrench {
            force: b.contact_force,
            moment: b.contact_torque,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.007;

    fn heights(particles: &[(f64, f64, f64)]) -> (f64, f64) {
        let pos: Vec<DVec3> = particles
            .iter()
            .map(|&(x, y, z)| DVec3::new(x, y, z))
            .collect();
        let lo = DVec3::new(-0.2, -0.1, 0.05);
        let hi = DVec3::new(0.2, 0.1, 0.08);
        heights_under(lo, hi, &pos, &vec![R; pos.len()])
    }

    #[test]
    fn particles_beside_the_board_reach_in_with_their_caps() {
        // Centred inside (on the bounds counts as inside): the top.
        let (top, cap) = heights(&[(0.0, 0.0, 0.010), (0.2, 0.1, 0.012)]);
        assert_eq!(top, 0.012 + R);
        assert_eq!(cap, f64::NEG_INFINITY);
        // Centred 3 mm beside the long side: the sphere's height 3 mm from its centre.
        let (top, cap) = heights(&[(0.0, 0.0, 0.010), (0.0, 0.103, 0.020)]);
        assert_eq!(top, 0.010 + R);
        let expected = 0.020 + (R * R - 0.003f64.powi(2)).sqrt();
        assert!((cap - expected).abs() < 1e-15, "{cap} against {expected}");
        // Beside a corner, 3 mm and 4 mm off: 5 mm from the corner.
        let (_, cap) = heights(&[(0.0, 0.0, 0.010), (0.203, -0.104, 0.020)]);
        let expected = 0.020 + (R * R - 0.005f64.powi(2)).sqrt();
        assert!((cap - expected).abs() < 1e-15, "{cap} against {expected}");
        // A radius or more away: not under the board at all.
        let (_, cap) = heights(&[(0.0, 0.0, 0.010), (0.0, 0.1071, 0.030), (0.0, -0.108, 0.03)]);
        assert_eq!(cap, f64::NEG_INFINITY);
    }

    #[test]
    fn lowering_starts_clear_of_every_particle_under_the_board() {
        let c = 2e-3;
        // A cap below the start changes nothing (the clearance is from the tops).
        assert_eq!(start_height(0.017, 0.0185, c), 0.017 + c);
        assert_eq!(start_height(0.017, f64::NEG_INFINITY, c), 0.017 + c);
        // A cap at or above it: the clearance above the cap.
        assert_eq!(start_height(0.017, 0.0191, c), 0.0191 + c);
        assert_eq!(start_height(0.017, 0.0235, c), 0.0235 + c);
        // Whatever the particles, the start is above every one of them.
        for (top, cap) in [(0.01, 0.005), (0.01, 0.0119), (0.01, 0.012), (0.01, 0.02)] {
            let z = start_height(top, cap, c);
            assert!(z >= top + c && z > cap, "{z} for {top}, {cap}");
        }
    }
}
