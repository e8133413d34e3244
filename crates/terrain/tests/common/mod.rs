//! Fixtures shared by the linear spring tests: a flat base of elements and a uniform box.

#![allow(dead_code)]

use carve_ride::RigidBody;
use carve_terrain::SpringElement;
use glam::{DMat3, DVec3};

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
