//! Files for people: binary STL of the mesh, an SVG drawing, and a JSON mass report.

use serde::Serialize;

use crate::Board;

/// The content of `mass.json`. SI units.
#[derive(Debug, Clone, Serialize)]
pub struct MassReport {
    /// Board name.
    pub name: String,
    /// Total mass, board plus ballast, kg.
    pub mass_kg: f64,
    /// Centre of gravity of board plus ballast, board frame, m.
    pub cog_m: [f64; 3],
    /// Inertia tensor about the centre of gravity, board axes, kg·m² (rows).
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Sidecut depth on each side, m.
    pub sidecut_depth_m: f64,
    /// Waist width, m.
    pub waist_width_m: f64,
    /// Area of the base (flat part and kicks), m².
    pub base_area_m2: f64,
    /// Mass of the plate alone, kg.
    pub board_mass_kg: f64,
    /// Centre of gravity of the plate alone, m.
    pub board_cog_m: [f64; 3],
    /// Mass of the ballast, kg (0 without one).
    pub ballast_mass_kg: f64,
    /// Centre of the ballast box, m (null without one).
    pub ballast_position_m: Option<[f64; 3]>,
    /// Plate volume, m³.
    pub volume_m3: f64,
    /// Plate density (stated or derived), kg/m³.
    pub density_kg_m3: f64,
    /// Projected length, tip to tip along X, m.
    pub projected_length_m: f64,
    /// Number of mesh triangles.
    pub triangles: usize,
    /// Number of base elements.
    pub base_elements: usize,
}

impl Board {
    /// The mass report written as `mass.json`.
    pub fn mass_report(&self) -> MassReport {
        let i = self.mass.inertia;
        MassReport {
            name: self.name.clone(),
            mass_kg: self.mass.mass,
            cog_m: self.mass.cog.to_array(),
            inertia_kg_m2: [
                i.row(0).to_array(),
                i.row(1).to_array(),
                i.row(2).to_array(),
            ],
            sidecut_depth_m: self.sidecut_depth_m,
            waist_width_m: self.waist_width_m,
            base_area_m2: self.base_area_m2,
            board_mass_kg: self.plate.mass,
            board_cog_m: self.plate.cog.to_array(),
            ballast_mass_kg: self.ballast.map_or(0.0, |b| b.mass),
            ballast_position_m: self.ballast.map(|b| b.cog.to_array()),
            volume_m3: self.volume_m3,
            density_kg_m3: self.density_kg_m3,
            projected_length_m: self.projected_length_m(),
            triangles: self.mesh.triangles.len(),
            base_elements: self.base.len(),
        }
    }
}
