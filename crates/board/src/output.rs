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

impl Board {
    /// Writes the plate mesh as binary STL, coordinates in metres (board frame).
    pub fn write_stl<W: std::io::Write>(&self, mut w: W) -> std::io::Result<()> {
        let mut header = [0u8; 80];
        let text = format!("carve board {} (metres, board frame)", self.name);
        for (h, b) in header.iter_mut().zip(text.bytes()) {
            *h = b;
        }
        w.write_all(&header)?;
        let n = u32::try_from(self.mesh.triangles.len()).unwrap_or(u32::MAX);
        w.write_all(&n.to_le_bytes())?;
        let mut buf = Vec::with_capacity(50 * self.mesh.triangles.len());
        for t in self.mesh.triangles.iter().take(n as usize) {
            let v = t.map(|k| {
                self.mesh
                    .vertices
                    .get(k as usize)
                    .copied()
                    .unwrap_or_default()
            });
            let normal = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero();
            for p in [normal, v[0], v[1], v[2]] {
                for c in p.to_array() {
                    buf.extend_from_slice(&(c as f32).to_le_bytes());
                }
            }
            buf.extend_from_slice(&0u16.to_le_bytes());
        }
        w.write_all(&buf)
    }

    /// An SVG drawing of the board: top view (outline, sidecut) and side view (profile,
    /// kicks), true scale in millimetres, with the main dimensions, the ballast (dashed
    /// box) and the centre of gravity (cross).
    pub fn outline_svg(&self) -> String {
        let mm = 1000.0;
        let s = &self.spec;
        let (lo, hi) = self.mesh.bounds();
        let margin = 40.0;
        let x0 = margin - lo.x * mm; // svg x of board x = 0
        let width_mm = (hi.x - lo.x) * mm + 3.0 * margin + 60.0;
        let half_w = 0.5 * s.width_m * mm;
        let top_cy = margin + 20.0 + half_w; // svg y of board y = 0 in the top view
        let side_top = top_cy + half_w + 70.0;
        let ballast_top = self.ballast.map_or(0.0, |b| {
            b.cog.z + 0.5 * s.ballast.map_or(0.0, |sb| sb.size_m[2])
        });
        let side_z0 = side_top + (hi.z.max(ballast_top) * mm).max(10.0) + 10.0; // svg y of z = 0
        let height_mm = side_z0 + 60.0;
        let mut out = String::new();
        out.push_str(&format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}mm\" height=\"{h:.0}mm\" \
             viewBox=\"0 0 {w:.3} {h:.3}\" font-family=\"sans-serif\" font-size=\"7\">\n\
             <rect x=\"0\" y=\"0\" width=\"{w:.3}\" height=\"{h:.3}\" fill=\"white\"/>\n",
            w = width_mm,
            h = height_mm
        ));
        out.push_str(&format!(
            "<text x=\"{margin}\" y=\"14\" font-size=\"9\">{} — top view (X toward the nose, \
             right; Y up) and side view (Z up). Millimetres, true scale.</text>\n",
            xml_escape(&self.name)
        ));
        // Top view outline.
        let pts: Vec<(f64, f64)> = self.edges[0]
            .iter()
            .chain(self.edges[1].iter().rev())
            .map(|p| (x0 + p.x * mm, top_cy - p.y * mm))
            .collect();
        out.push_str(&polygon(&pts, "#dde6f0", "black"));
        out.push_str(&format!(
            "<line x1=\"{:.3}\" y1=\"{top_cy:.3}\" x2=\"{:.3}\" y2=\"{top_cy:.3}\" stroke=\"grey\" \
             stroke-dasharray=\"4 2\" stroke-width=\"0.3\"/>\n",
            x0 + lo.x * mm - 5.0,
            x0 + hi.x * mm + 5.0
        ));
        // Dimensions, top view.
        let xl = x0 + lo.x * mm;
        let xr = x0 + hi.x * mm;
        out.push_str(&dim_h(
            xl,
            xr,
            top_cy - half_w - 12.0,
            &format!(
                "projected length {:.1} (developed {:.1})",
                (hi.x - lo.x) * mm,
                s.length_m * mm
            ),
        ));
        let le2 = 0.5 * s.effective_edge_m * mm;
        out.push_str(&dim_h(
            x0 - le2,
            x0 + le2,
            top_cy + half_w + 12.0,
            &format!("effective edge {:.1}", s.effective_edge_m * mm),
        ));
        out.push_str(&dim_v(
            xr + 15.0,
            top_cy - half_w,
            top_cy + half_w,
            &format!("width {:.1}", s.width_m * mm),
        ));
        let ww = 0.5 * self.waist_width_m * mm;
        out.push_str(&dim_v(
            x0,
            top_cy - ww,
            top_cy + ww,
            &format!("waist {:.1}", self.waist_width_m * mm),
        ));
        let sidecut = match s.sidecut {
            crate::Sidecut::Straight => "no sidecut (straight)".to_string(),
            crate::Sidecut::Radius(r) => format!(
                "sidecut R {:.0}, depth {:.2} each side",
                r * mm,
                self.sidecut_depth_m * mm
            ),
        };
        out.push_str(&format!(
            "<text x=\"{x0:.3}\" y=\"{:.3}\" text-anchor=\"middle\">{sidecut}</text>\n",
            top_cy + half_w + 24.0
        ));
        // Ballast (dashed box) and centre of gravity (cross) in both views.
        let cross = |cx: f64, cy: f64| {
            format!(
                "<g stroke=\"#06c\" stroke-width=\"0.5\"><line x1=\"{:.3}\" y1=\"{cy:.3}\" \
                 x2=\"{:.3}\" y2=\"{cy:.3}\"/><line x1=\"{cx:.3}\" y1=\"{:.3}\" x2=\"{cx:.3}\" \
                 y2=\"{:.3}\"/></g><text x=\"{:.3}\" y=\"{:.3}\" fill=\"#06c\">cog</text>\n",
                cx - 4.0,
                cx + 4.0,
                cy - 4.0,
                cy + 4.0,
                cx + 3.0,
                cy - 3.0
            )
        };
        let boxed = |cx: f64, cy: f64, w: f64, h: f64| {
            format!(
                "<rect x=\"{:.3}\" y=\"{:.3}\" width=\"{w:.3}\" height=\"{h:.3}\" fill=\"none\" \
                 stroke=\"#06c\" stroke-width=\"0.4\" stroke-dasharray=\"2 1\"/>\n",
                cx - 0.5 * w,
                cy - 0.5 * h
            )
        };
        let ballast_size = s.ballast.map(|b| b.size_m);
        if let (Some(b), Some(size)) = (self.ballast, ballast_size) {
            out.push_str(&boxed(
                x0 + b.cog.x * mm,
                top_cy - b.cog.y * mm,
                size[0] * mm,
                size[1] * mm,
            ));
        }
        out.push_str(&cross(
            x0 + self.mass.cog.x * mm,
            top_cy - self.mass.cog.y * mm,
        ));
        // Side view: base and top profile along the +Y edge.
        let profile = crate::geometry::Profile::new(s);
        let mut side: Vec<(f64, f64)> = Vec::new();
        let mut top: Vec<(f64, f64)> = Vec::new();
        for &st in &self.stations_m {
            let (p, up) = profile.at(st);
            side.push((x0 + p.x * mm, side_z0 - p.z * mm));
            let q = p + s.thickness_m * up;
            top.push((x0 + q.x * mm, side_z0 - q.z * mm));
        }
        side.extend(top.into_iter().rev());
        out.push_str(&polygon(&side, "#889", "black"));
        out.push_str(&format!(
            "<line x1=\"{:.3}\" y1=\"{side_z0:.3}\" x2=\"{:.3}\" y2=\"{side_z0:.3}\" stroke=\"grey\" \
             stroke-dasharray=\"4 2\" stroke-width=\"0.3\"/>\n",
            xl - 5.0,
            xr + 5.0
        ));
        out.push_str(&dim_v(
            xr + 15.0,
            side_z0 - hi.z * mm,
            side_z0,
            &format!("nose height {:.1}", hi.z * mm),
        ));
        if let (Some(b), Some(size)) = (self.ballast, ballast_size) {
            out.push_str(&boxed(
                x0 + b.cog.x * mm,
                side_z0 - b.cog.z * mm,
                size[0] * mm,
                size[2] * mm,
            ));
        }
        out.push_str(&cross(
            x0 + self.mass.cog.x * mm,
            side_z0 - self.mass.cog.z * mm,
        ));
        for (name, k, sign) in [("nose", &s.nose, 1.0), ("tail", &s.tail, -1.0)] {
            let xt = x0 + sign * (0.5 * s.length_m - k.length_m) * mm;
            out.push_str(&format!(
                "<text x=\"{:.3}\" y=\"{:.3}\" text-anchor=\"middle\">{name} kick {}°, \
                 {:.0} long, bend R {:.1}</text>\n",
                xt,
                side_z0 + 18.0,
                k.angle_deg,
                k.length_m * mm,
                k.bend_radius_m * mm
            ));
        }
        out.push_str(&format!(
            "<text x=\"{x0:.3}\" y=\"{:.3}\" text-anchor=\"middle\">thickness {:.2}; \
             base area {:.0} mm²; mass {:.1} g (board {:.1} g); cog ({:.1}, {:.1}, {:.1})</text>\n",
            side_z0 + 34.0,
            s.thickness_m * mm,
            self.base_area_m2 * 1e6,
            self.mass.mass * 1e3,
            self.plate.mass * 1e3,
            self.mass.cog.x * mm,
            self.mass.cog.y * mm,
            self.mass.cog.z * mm
        ));
        out.push_str("</svg>\n");
        out
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn polygon(pts: &[(f64, f64)], fill: &str, stroke: &str) -> String {
    let p: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.3},{y:.3}")).collect();
    format!(
        "<polygon points=\"{}\" fill=\"{fill}\" stroke=\"{stroke}\" stroke-width=\"0.4\"/>\n",
        p.join(" ")
    )
}

/// A horizontal dimension from x1 to x2 at height y, with end ticks and a label.
fn dim_h(x1: f64, x2: f64, y: f64, label: &str) -> String {
    format!(
        "<g stroke=\"#a00\" stroke-width=\"0.3\"><line x1=\"{x1:.3}\" y1=\"{y:.3}\" x2=\"{x2:.3}\" \
         y2=\"{y:.3}\"/><line x1=\"{x1:.3}\" y1=\"{:.3}\" x2=\"{x1:.3}\" y2=\"{:.3}\"/>\
         <line x1=\"{x2:.3}\" y1=\"{:.3}\" x2=\"{x2:.3}\" y2=\"{:.3}\"/></g>\
         <text x=\"{:.3}\" y=\"{:.3}\" text-anchor=\"middle\" fill=\"#a00\">{}</text>\n",
        y - 3.0,
        y + 3.0,
        y - 3.0,
        y + 3.0,
        0.5 * (x1 + x2),
        y - 2.0,
        xml_escape(label)
    )
}

/// A vertical dimension from y1 to y2 at x, with end ticks and a label to its right.
fn dim_v(x: f64, y1: f64, y2: f64, label: &str) -> String {
    format!(
        "<g stroke=\"#a00\" stroke-width=\"0.3\"><line x1=\"{x:.3}\" y1=\"{y1:.3}\" x2=\"{x:.3}\" \
         y2=\"{y2:.3}\"/><line x1=\"{:.3}\" y1=\"{y1:.3}\" x2=\"{:.3}\" y2=\"{y1:.3}\"/>\
         <line x1=\"{:.3}\" y1=\"{y2:.3}\" x2=\"{:.3}\" y2=\"{y2:.3}\"/></g>\
         <text x=\"{:.3}\" y=\"{:.3}\" fill=\"#a00\">{}</text>\n",
        x - 3.0,
        x + 3.0,
        x - 3.0,
        x + 3.0,
        x + 2.0,
        0.5 * (y1 + y2) + 2.5,
        xml_escape(label)
    )
}
