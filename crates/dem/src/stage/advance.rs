//! Stage 5, advance walls and bodies: the rigid bodies take their step (a free body from
//! gravity and the contact wrench of stage 2), the walls move with their velocity, and
//! time and step count go on.

use crate::world::World;

impl World {
    /// Stage 5: bodies and walls advance by one step; time and step count too.
    pub(crate) fn advance_walls_and_bodies(&mut self) {
        let dt = self.model.config.dt;
        let g = self.model.config.gravity;
        for b in &mut self.bodies {
            b.advance(g, dt);
        }
        for w in &mut self.walls {
            w.point += w.velocity * dt;
        }
        self.time += dt;
        self.steps += 1;
    }
}
