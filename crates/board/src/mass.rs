//! Mass properties: exact integrals over a closed triangle mesh, boxes, and combination.

use glam::{DMat3, DVec3};

use crate::{BoardMesh, MassProperties};

/// Volume, centroid and second moment of a closed, outward-oriented mesh.
#[derive(Debug, Clone, Copy)]
pub struct MeshIntegrals {
    /// Enclosed volume, m³ (positive for an outward-oriented mesh).
    pub volume: f64,
    /// Centroid of the enclosed solid, m.
    pub centroid: DVec3,
    /// ∫ r rᵀ dV about the origin, m⁵.
    pub second_moment: DMat3,
}

/// Integrates over the solid bounded by `mesh` by summing signed tetrahedra
/// (origin, a, b, c). Exact for the polyhedron. The vertices are shifted to their mean
/// first to keep round-off small.
pub fn integrate(mesh: &BoardMesh) -> MeshIntegrals {
    let n = mesh.vertices.len().max(1) as f64;
    let o = mesh.vertices.iter().copied().sum::<DVec3>() / n;
    let mut vol6 = 0.0;
    let mut first = DVec3::ZERO;
    let mut second = DMat3::ZERO;
    let get = |k: u32| {
        mesh.vertices
            .get(k as usize)
            .copied()
            .unwrap_or(DVec3::ZERO)
            - o
    };
    for t in &mesh.triangles {
        let (a, b, c) = (get(t[0]), get(t[1]), get(t[2]));
        let det = a.dot(b.cross(c));
        vol6 += det;
        let s = a + b + c;
        first += det * s;
        // ∫ r rᵀ over the tetrahedron = det/120 · (Σ v vᵀ + s sᵀ), vertex 0 at the origin.
        second += (outer(a, a) + outer(b, b) + outer(c, c) + outer(s, s)) * (det / 120.0);
    }
    let volume = vol6 / 6.0;
    let centroid_rel = if volume != 0.0 {
        first / (24.0 * volume)
    } else {
        DVec3::ZERO
    };
    // Shift the second moment back from o to the board origin:
    // ∫ (r+o)(r+o)ᵀ = ∫ r rᵀ + V (c oᵀ + o cᵀ) + V o oᵀ, c the relative centroid.
    let second_moment =
        second + (outer(centroid_rel, o) + outer(o, centroid_rel) + outer(o, o)) * volume;
    MeshIntegrals {
        volume,
        centroid: centroid_rel + o,
        second_moment,
    }
}

/// The outer product a bᵀ.
pub fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Mass properties of the solid bounded by a mesh, filled with `density` kg/m³.
pub fn of_mesh(m: &MeshIntegrals, density: f64) -> MassProperties {
    let mass = density * m.volume;
    let c = density * m.second_moment; // ∫ ρ r rᵀ about the origin
    let io = DMat3::IDENTITY * (c.x_axis.x + c.y_axis.y + c.z_axis.z) - c;
    MassProperties {
        mass,
        cog: m.centroid,
        inertia: io - point_inertia(mass, m.centroid),
    }
}

/// Inertia of a point mass `m` at `d` about the origin: m (|d|² E − d dᵀ).
pub fn point_inertia(m: f64, d: DVec3) -> DMat3 {
    (DMat3::IDENTITY * d.length_squared() - outer(d, d)) * m
}

/// Mass properties of a solid box of mass `m`, edge lengths `size`, centred at `centre`,
/// axis-aligned.
pub fn of_box(m: f64, size: DVec3, centre: DVec3) -> MassProperties {
    let s2 = size * size;
    MassProperties {
        mass: m,
        cog: centre,
        inertia: DMat3::from_diagonal(DVec3::new(s2.y + s2.z, s2.x + s2.z, s2.x + s2.y))
            * (m / 12.0),
    }
}

/// Combines bodies rigidly: total mass, combined centre of gravity, inertia about it
/// (parallel-axis theorem).
pub fn combine(parts: &[MassProperties]) -> MassProperties {
    let mass: f64 = parts.iter().map(|p| p.mass).sum();
    let cog = if mass > 0.0 {
        parts.iter().map(|p| p.cog * p.mass).sum::<DVec3>() / mass
    } else {
        DVec3::ZERO
    };
    let inertia = parts
        .iter()
        .map(|p| p.inertia + point_inertia(p.mass, p.cog - cog))
        .fold(DMat3::ZERO, |a, b| a + b);
    MassProperties { mass, cog, inertia }
}
