//! Snow surfaces, slope frame.

use glam::DVec3;

/// The undisturbed snow surface as a height field over the slope plane, slope frame.
///
/// A point (x, y, z) is below the surface when z < `height(x, y)`. Implementations must
/// be defined (finite) everywhere; outside their data they extend their edge.
pub trait Surface: Send + Sync {
    /// Surface height at (x, y), m.
    fn height(&self, x: f64, y: f64) -> f64;
    /// Unit normal of the surface at (x, y), pointing out of the snow.
    fn normal(&self, x: f64, y: f64) -> DVec3;
    /// An upper bound of `height` over the whole surface, m (lets a contact search skip
    /// points above it). Default: +∞ (no skipping).
    fn max_height(&self) -> f64 {
        f64::INFINITY
    }
}

/// The slope plane itself: z = 0 in the slope frame, normal +Z. It extends without end;
/// the run loop ends a run when the board centre leaves the slope's rectangle.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlaneSurface;

impl Surface for PlaneSurface {
    #[inline]
    fn height(&self, _x: f64, _y: f64) -> f64 {
        0.0
    }
    #[inline]
    fn normal(&self, _x: f64, _y: f64) -> DVec3 {
        DVec3::Z
    }
    #[inline]
    fn max_height(&self) -> f64 {
        0.0
    }
}
