//! The board file: a RON description of one board, and its validation.
//!
//! Every length is in metres, every mass in kilograms, every angle in degrees (the only
//! non-SI quantity, because designers think of kicks in degrees). Lengths along the board
//! are *developed* lengths: measured along the base of the unbent blank, before the nose
//! and tail are bent up. On the flat part, developed and projected lengths coincide.
//!
//! ```ron
//! (
//!     name: "R600",
//!     length_m: 0.5,
//!     width_m: 0.133,
//!     sidecut: Radius(0.6),
//!     effective_edge_m: 0.4,
//!     nose: (angle_deg: 15.0, length_m: 0.05, bend_radius_m: 0.01),
//!     tail: (angle_deg: 15.0, length_m: 0.05, bend_radius_m: 0.01),
//!     thickness_m: 0.0012,
//!     material: Mass(0.419),
//!     ballast: Some((
//!         mass_kg: 0.154,
//!         size_m: (0.027, 0.027, 0.027),
//!         placement: Cog((0.0002, 0.011, 0.019)),
//!     )),
//!     resolution_m: 0.0035,
//! )
//! ```

use serde::{Deserialize, Serialize};

/// Default mesh resolution: half the radius of the paper's 7 mm particles, m.
pub const DEFAULT_RESOLUTION_M: f64 = 0.0035;

/// Smallest accepted mesh resolution, m (keeps meshes below about a million triangles).
pub const MIN_RESOLUTION_M: f64 = 0.0005;

/// Largest accepted mesh resolution, m.
pub const MAX_RESOLUTION_M: f64 = 0.05;

/// Largest number of base cells a board mesh may have (about 4 × this many triangles).
pub const MAX_BASE_CELLS: f64 = 2.0e6;

/// Largest accepted kick angle, degrees.
pub const MAX_KICK_ANGLE_DEG: f64 = 75.0;

/// Largest angle one mesh segment of a kick bend may turn through, degrees.
pub const MAX_BEND_STEP_DEG: f64 = 3.0;

/// A board as written in a board file (RON). See the module documentation for an example.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoardSpec {
    /// Name used in reports (e.g. `"R600"`).
    pub name: String,
    /// Overall developed length of the blank, tail tip to nose tip along the base, m.
    pub length_m: f64,
    /// Overall width: the width at the contact points and over the kicks, m.
    pub width_m: f64,
    /// The sidecut: a circular arc on each side between the contact points, or none.
    pub sidecut: Sidecut,
    /// Effective edge L_e: the developed length between the two contact points, where the
    /// sidecut arc meets the full width, m. Centred on the board. Range (0, `length_m`].
    pub effective_edge_m: f64,
    /// The nose kick (toward +X).
    pub nose: Kick,
    /// The tail kick (toward −X).
    pub tail: Kick,
    /// Plate thickness, m. The base is at z = 0, the top surface at z = `thickness_m` on
    /// the flat part.
    pub thickness_m: f64,
    /// How the plate's own mass is given: directly, or as a material density.
    pub material: Material,
    /// The weight fixed on the board, if any.
    #[serde(default)]
    pub ballast: Option<Ballast>,
    /// Largest mesh edge along and across the board, m. Default 3.5 mm, half the radius
    /// of the paper's 7 mm particles. Range [0.0005, 0.05].
    #[serde(default = "default_resolution")]
    pub resolution_m: f64,
}

fn default_resolution() -> f64 {
    DEFAULT_RESOLUTION_M
}

/// The sidecut of a board.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Sidecut {
    /// No sidecut: a straight-sided (rectangular) outline.
    Straight,
    /// A circular arc of this radius, m, on each side, spanning the effective edge.
    Radius(f64),
}

/// A nose or tail kick: the end of the blank bent up about a cylinder, then straight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kick {
    /// Angle the kick's straight part rises against the flat base, degrees. Range
    /// [0, 75]. 0 means a flat end.
    pub angle_deg: f64,
    /// Developed length of the kick, m: from the start of the bend to the tip, measured
    /// along the base. Nose and tail lengths together must be below `length_m`.
    pub length_m: f64,
    /// Radius of the bend, measured on the base (the outer, convex side), m. The bend's
    /// developed length is `bend_radius_m × angle`; it must fit in `length_m`, and the
    /// radius must be at least `thickness_m` so that the top surface does not fold.
    pub bend_radius_m: f64,
}

/// How the board plate's own mass is given.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Material {
    /// The plate's mass, kg (Table 1's "Board" row). The density is derived from it and
    /// the mesh's volume, so the stated mass is honoured exactly.
    Mass(f64),
    /// A material density, kg/m³ (stainless steel ≈ 7930). The mass follows from it.
    Density(f64),
}

/// A weight fixed on the board, modelled as a solid, axis-aligned box of uniform density.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ballast {
    /// Mass of the weight, kg (Table 1: 0.154).
    pub mass_kg: f64,
    /// Edge lengths of the box along board X, Y, Z, m.
    pub size_m: [f64; 3],
    /// Where the weight sits.
    pub placement: Placement,
}

/// Where a ballast sits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Placement {
    /// The centre of gravity of board plus ballast, board frame, m. The stated value wins:
    /// the ballast's centre is derived from it and the plate's own centre of gravity.
    Cog([f64; 3]),
    /// The ballast box's centre, board frame, m. The combined centre of gravity follows.
    Position([f64; 3]),
}

/// A semantic error in a spec: which field, its value, what is wrong, the valid range.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecViolation {
    /// Dotted path of the field, e.g. `nose.angle_deg`.
    pub field: String,
    /// The offending value, as written.
    pub value: String,
    /// What is wrong.
    pub reason: String,
    /// The valid range of the field.
    pub range: String,
}

fn violation(field: &str, value: impl ToString, reason: &str, range: String) -> SpecViolation {
    SpecViolation {
        field: field.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
        range,
    }
}

/// Checks `v` is finite and in `(lo, hi]` (or `[lo, hi]` when `closed_low`).
fn check_range(
    field: &str,
    v: f64,
    lo: f64,
    hi: f64,
    closed_low: bool,
    unit: &str,
) -> Result<(), SpecViolation> {
    let range = if closed_low {
        format!("[{lo}, {hi}] {unit}")
    } else {
        format!("({lo}, {hi}] {unit}")
    };
    if !v.is_finite() {
        return Err(violation(field, v, "not a finite number", range));
    }
    let low_ok = if closed_low { v >= lo } else { v > lo };
    if !low_ok || v > hi {
        let reason = if v < 0.0 { "negative" } else { "out of range" };
        return Err(violation(field, v, reason, range));
    }
    Ok(())
}

/// The largest sidecut radius a board file may give, m: a 1.6 m effective edge on an
/// arc of this radius is straight to 32 µm.
pub const MAX_SIDECUT_RADIUS_M: f64 = 1e4;

/// Sidecut depth h = R − √(R² − (L_e/2)²), m, for radius `r` and effective edge `le`.
/// Returns `None` when no arc of radius `r` spans the chord `le` (R ≤ L_e/2).
pub fn sidecut_depth(r: f64, le: f64) -> Option<f64> {
    let c = 0.5 * le;
    if r.is_nan() || r <= c || !r.is_finite() || !c.is_finite() {
        return None;
    }
    Some(r - (r * r - c * c).sqrt())
}

/// Smallest sidecut radius that leaves a positive waist for width `w` and effective edge
/// `le`, m: the waist w − 2h is positive exactly when R > ((L_e/2)² + (w/2)²) / w.
pub fn min_sidecut_radius(w: f64, le: f64) -> f64 {
    let c = 0.5 * le;
    (c * c + 0.25 * w * w) / w
}

impl BoardSpec {
    /// The sidecut depth h on each side, m (0 for a straight board). Valid after
    /// [`BoardSpec::validate`].
    pub fn sidecut_depth_m(&self) -> f64 {
        match self.sidecut {
            Sidecut::Straight => 0.0,
            Sidecut::Radius(r) => sidecut_depth(r, self.effective_edge_m).unwrap_or(0.0),
        }
    }

    /// The waist width w − 2h, m: the narrowest width, at mid-length.
    pub fn waist_width_m(&self) -> f64 {
        self.width_m - 2.0 * self.sidecut_depth_m()
    }

    /// The same board with its ballast on the other side of the centre line: the
    /// ballast's board-Y coordinate negated (the plate, its outline and its kicks are
    /// symmetric across the line, so nothing else changes). A run beside its mirror on
    /// one DEM bed tells the turn the loaded side causes apart from the push that the
    /// packing under the path gives both alike (docs/bed-study.md, "The turn toward the
    /// loaded side").
    pub fn with_ballast_mirrored(&self) -> BoardSpec {
        let mut m = self.clone();
        if let Some(b) = &mut m.ballast {
            match &mut b.placement {
                Placement::Cog(p) | Placement::Position(p) => p[1] = -p[1],
            }
        }
        m
    }

    /// Checks every field and every relation between fields. Returns the first violation.
    pub fn validate(&self) -> Result<(), SpecViolation> {
        check_range("length_m", self.length_m, 0.0, 10.0, false, "m")?;
        check_range("width_m", self.width_m, 0.0, 2.0, false, "m")?;
        check_range(
            "effective_edge_m",
            self.effective_edge_m,
            0.0,
            self.length_m,
            false,
            "m (up to length_m)",
        )?;
        check_range(
            "thickness_m",
            self.thickness_m,
            0.0,
            0.25 * self.width_m.min(self.length_m),
            false,
            "m (up to a quarter of the width)",
        )?;
        check_range(
            "resolution_m",
            self.resolution_m,
            MIN_RESOLUTION_M,
            MAX_RESOLUTION_M,
            true,
            "m",
        )?;
        // Keep the mesh to a size that fits in memory: cells along × cells across. Along
        // a sidecut the stations follow the arc, whose length R asin(c/R) is at most
        // π/2 times its chord: the factor 2 covers it.
        let cells = 2.0
            * (self.length_m / self.resolution_m).ceil()
            * (self.width_m / self.resolution_m).ceil().max(2.0);
        if cells > MAX_BASE_CELLS {
            let lo = (2.0 * self.length_m * self.width_m / MAX_BASE_CELLS).sqrt();
            return Err(violation(
                "resolution_m",
                self.resolution_m,
                &format!(
                    "the mesh would have about {cells:.0} base cells (at most {MAX_BASE_CELLS:.0})"
                ),
                format!(
                    "[{:.6}, {MAX_RESOLUTION_M}] m for this board's size",
                    lo.max(MIN_RESOLUTION_M)
                ),
            ));
        }
        if let Sidecut::Radius(r) = self.sidecut {
            let c = 0.5 * self.effective_edge_m;
            let rmin = min_sidecut_radius(self.width_m, self.effective_edge_m);
            if !r.is_finite() {
                return Err(violation(
                    "sidecut",
                    format!("Radius({r})"),
                    "not a finite number",
                    format!("Radius(R) with R > {rmin:.6} m, or Straight"),
                ));
            }
            if r > MAX_SIDECUT_RADIUS_M {
                // Beyond this the arc is straight to well under a micrometre, and R² on
                // the way to the depth overflows for huge R (a NaN mesh).
                return Err(violation(
                    "sidecut",
                    format!("Radius({r})"),
                    "a radius this large is a straight edge; write Straight",
                    format!(
                        "Radius(R) with {rmin:.6} m < R <= {MAX_SIDECUT_RADIUS_M} m, or Straight"
                    ),
                ));
            }
            if r <= c {
                return Err(violation(
                    "sidecut",
                    format!("Radius({r})"),
                    &format!(
                        "no circular arc of this radius spans the effective edge \
                         ({} m needs R > L_e/2 = {c} m)",
                        self.effective_edge_m
                    ),
                    format!("Radius(R) with R > {rmin:.6} m, or Straight"),
                ));
            }
            let waist = self.width_m - 2.0 * (r - (r * r - c * c).sqrt());
            if waist <= 0.0 {
                return Err(violation(
                    "sidecut",
                    format!("Radius({r})"),
                    &format!("the waist width would be {waist:.6} m, zero or less"),
                    format!("Radius(R) with R > {rmin:.6} m, or Straight"),
                ));
            }
        }
        for (name, k) in [("nose", &self.nose), ("tail", &self.tail)] {
            check_range(
                &format!("{name}.angle_deg"),
                k.angle_deg,
                0.0,
                MAX_KICK_ANGLE_DEG,
                true,
                "degrees",
            )?;
            check_range(
                &format!("{name}.length_m"),
                k.length_m,
                0.0,
                self.length_m,
                true,
                "m",
            )?;
            let rb_range = if k.angle_deg > 0.0 {
                let hi = k.length_m / k.angle_deg.to_radians();
                format!(
                    "[{} (thickness_m), {hi:.6}] m (so the bend fits in {name}.length_m)",
                    self.thickness_m
                )
            } else {
                "[0, ∞) m (unused while the angle is 0)".to_string()
            };
            if !k.bend_radius_m.is_finite() || k.bend_radius_m < 0.0 {
                let reason = if k.bend_radius_m < 0.0 {
                    "negative"
                } else {
                    "not a finite number"
                };
                return Err(violation(
                    &format!("{name}.bend_radius_m"),
                    k.bend_radius_m,
                    reason,
                    rb_range,
                ));
            }
            if k.angle_deg > 0.0 {
                if k.length_m <= 0.0 {
                    return Err(violation(
                        &format!("{name}.length_m"),
                        k.length_m,
                        "a kick with a non-zero angle needs a positive length",
                        format!("(0, {}] m", self.length_m),
                    ));
                }
                if k.bend_radius_m < self.thickness_m {
                    return Err(violation(
                        &format!("{name}.bend_radius_m"),
                        k.bend_radius_m,
                        "smaller than the thickness: the top surface would fold",
                        rb_range,
                    ));
                }
                if k.bend_radius_m * k.angle_deg.to_radians() > k.length_m {
                    return Err(violation(
                        &format!("{name}.bend_radius_m"),
                        k.bend_radius_m,
                        "the bend is longer than the kick",
                        rb_range,
                    ));
                }
            }
        }
        if self.nose.length_m + self.tail.length_m >= self.length_m {
            return Err(violation(
                "nose.length_m",
                self.nose.length_m,
                &format!(
                    "nose and tail kicks meet: {} + {} m ≥ length_m {} m",
                    self.nose.length_m, self.tail.length_m, self.length_m
                ),
                format!(
                    "[0, {}) m (length_m − tail.length_m)",
                    self.length_m - self.tail.length_m
                ),
            ));
        }
        match self.material {
            Material::Mass(m) => check_range("material", m, 0.0, 1.0e4, false, "kg (Mass)")?,
            Material::Density(d) => {
                check_range("material", d, 0.0, 1.0e5, false, "kg/m³ (Density)")?
            }
        }
        if let Some(b) = &self.ballast {
            check_range("ballast.mass_kg", b.mass_kg, 0.0, 1.0e4, false, "kg")?;
            for (i, s) in b.size_m.iter().enumerate() {
                check_range(&format!("ballast.size_m[{i}]"), *s, 0.0, 10.0, false, "m").map_err(
                    |mut v| {
                        v.field = "ballast.size_m".to_string();
                        v
                    },
                )?;
            }
            let (name, p) = match b.placement {
                Placement::Cog(p) => ("Cog", p),
                Placement::Position(p) => ("Position", p),
            };
            if p.iter().any(|c| !c.is_finite() || c.abs() > 10.0) {
                return Err(violation(
                    "ballast.placement",
                    format!("{name}({p:?})"),
                    "not a finite position within 10 m of the board origin",
                    "each coordinate in [-10, 10] m".to_string(),
                ));
            }
        }
        Ok(())
    }
}
