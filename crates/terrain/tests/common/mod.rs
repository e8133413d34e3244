//! Fixtures shared by the linear spring tests: a flat base of elements and a uniform box.

#![allow(dead_code)]

use carve_ride::{RigidBody, RunConfig, SlopeBounds};
use carve_terrain::SpringElement;
use glam::{DMat3, DVec3};

/// Gravitational acceleration, m/s².
pub const G: f64 = 9.81;

/// A flat rectangular base of `nx` × `ny` elements, length `l` and width `w` (m), with a
/// circular sidecut of radius `r` (m) over the whole length when `r` is finite: the width
/// at x is w − 2 (√(r² − x²) ... ) measured from the tips.
pub fn base(l: f64, w: f64, r: Option<f64>, nx: usize, ny: usize) -> Vec<SpringElement> {
    let mut out = Vec::new();
    let dx = l / nx as f64;
    for i in 0..nx {
        let x = -l / 2.0 + (i as f64 + 0.5) * dx;
        let depth = match r {
            Some(r) => {
                let tip = r - (r * r - (l / 2.0).powi(2)).sqrt();
                let here = r - (r * r - x * x).sqrt();
                tip - here
            }
            None => 0.0,
        };
        let half = w / 2.0 - depth;
        let dy = 2.0 * half / ny as f64;
        for j in 0..ny {
            let y = -half + (j as f64 + 0.5) * dy;
            out.push(SpringElement {
                centre: DVec3::new(x, y, 0.0),
                normal: DVec3::NEG_Z,
                area: dx * dy,
            });
        }
    }
    out
}

/// A uniform box of mass `m` and sides (a, b, c) with its centre of mass at `cog`.
pub fn body(m: f64, sides: DVec3, cog: DVec3) -> RigidBody {
    let (a, b, c) = (sides.x, sides.y, sides.z);
    let i =
        DMat3::from_diagonal(DVec3::new(b * b + c * c, a * a + c * c, a * a + b * b) * (m / 12.0));
    RigidBody::new(m, cog, i).unwrap()
}

/// A box with the R600's Table 1 mass (0.573 kg) and outline, centre of mass at `cog`.
pub fn paper_like(cog: DVec3) -> RigidBody {
    body(0.573, DVec3::new(0.5, 0.133, 0.04), cog)
}

/// Gravity in the slope frame of a slope inclined at `deg` degrees.
pub fn slope_gravity(deg: f64) -> DVec3 {
    let t = deg.to_radians();
    G * DVec3::new(t.sin(), 0.0, -t.cos())
}

/// A run on the paper's 2.7 × 1.5 m slope (the start 0.25 m below the top edge).
pub fn config(dt: f64, duration: f64, gravity: DVec3) -> RunConfig {
    RunConfig {
        dt,
        duration,
        output_interval: 1e-3,
        gravity,
        bounds: SlopeBounds {
            x_min: -0.25,
            x_max: 2.45,
            y_min: -0.75,
            y_max: 0.75,
        },
        report_time: 0.8,
        attack_min_speed: 1e-2,
        progress_every: 1000,
        effects: Default::default(),
    }
}
