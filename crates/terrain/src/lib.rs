//! carve-terrain: the linear spring snow model of the seed paper, eq. (5)–(6).
//!
//! For every small element p of the board's base (centre, outward normal, area ΔA_p):
//! penetration d_p below the snow surface, reaction F_Rp = K ΔA_p d_p and friction
//! F_Fp = μ_b F_Rp against the element's sliding velocity, summed into the force and the
//! moment about the board's centre of mass. See `docs/spring-model.md` for the reaction
//! direction, the friction regularisation and the stable-step bound.
//!
//! Two optional terms (off by default, `docs/effects.md`): Voigt damping of the normal
//! springs (`SpringParams::damping_n_s_per_m3`) and plastic sinkage with a penetration
//! hardness (`SpringParams::hardness_pa`), which leaves a groove in the snow.
//!
//! The surface is a [`Surface`]: a [`PlaneSurface`] now (the slope plane z = 0 of the
//! slope frame), a height field later.

mod groove_state;
mod spring;
mod surface;
mod wrench;

pub use groove_state::GROOVE_STATE_VERSION;

pub use spring::{
    LinearSpring, ReactionDirection, SpringElement, SpringParams, TerrainError,
    DEFAULT_GROOVE_CELL_M, LOAD_FACTOR,
};
pub use surface::{PlaneSurface, Surface};
