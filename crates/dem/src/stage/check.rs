//! Stage 6, check: the chunks' statistics reduced in chunk order, blow-ups (a non-finite
//! particle, an overlap beyond `max_overlap_ratio`) reported with the particle, time and
//! cause, and the neighbour list marked stale when a particle has moved more than half
//! the skin since it was built.

use super::{ChunkStats, StepStats, Worst};
use crate::error::DemError;
use crate::world::World;

impl World {
    /// Stage 6: the step's statistics, or the blow-up it detected.
    pub(crate) fn check(
        &mut self,
        chunks: &[ChunkStats],
        body_contacts: usize,
        body_worst: Worst,
        rebuilt: bool,
    ) -> Result<StepStats, DemError> {
        let mut s = ChunkStats::default();
        for c in chunks {
            s.kinetic += c.kinetic;
            s.max_speed2 = s.max_speed2.max(c.max_speed2);
            s.max_disp2 = s.max_disp2.max(c.max_disp2);
            s.wall_contacts += c.wall_contacts;
            s.pair_contacts += c.pair_contacts;
            s.overlap = s.overlap.merge(c.overlap);
            if s.non_finite.is_none() {
                s.non_finite = c.non_finite;
            }
        }
        if let Some(i) = s.non_finite {
            return Err(DemError::BlowUp {
                time: self.time,
                step: self.steps,
                particle: i,
                cause: "position or velocity became non-finite".into(),
                checkpoint: self.checkpoint.clone(),
            });
        }
        let worst = s.overlap.merge(body_worst);
        if worst.ratio > self.model.config.max_overlap_ratio {
            return Err(DemError::BlowUp {
                time: self.time,
                step: self.steps,
                particle: worst.particle,
                cause: format!(
                    "overlap reached {:.3} of the radius, beyond max_overlap_ratio {} (time step too large, or too fast an impact)",
                    worst.ratio, self.model.config.max_overlap_ratio
                ),
                checkpoint: self.checkpoint.clone(),
            });
        }
        // A sleeping particle does not move, so its displacement is the one measured when
        // it last moved: the running maximum bounds every particle's.
        self.work.disp_bound2 = self.work.disp_bound2.max(s.max_disp2);
        let half_skin = 0.5 * self.model.config.skin;
        if s.max_disp2 > half_skin * half_skin {
            self.work.list.stale = true;
        }
        Ok(StepStats {
            time: self.time,
            step: self.steps,
            kinetic_energy: s.kinetic,
            max_speed: s.max_speed2.sqrt(),
            pair_contacts: s.pair_contacts,
            wall_contacts: s.wall_contacts,
            body_contacts,
            max_overlap_ratio: worst.ratio,
            rebuilt,
        })
    }
}
