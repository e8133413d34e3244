//! carve-board: a board file turned into what the snow models need.
//!
//! A [`BoardSpec`] (read from a RON board file) becomes a [`Board`]: a closed triangle
//! mesh ([`BoardMesh`], convertible to a parry `TriMesh`), the base as small elements
//! ([`BaseElement`]) for the linear spring model of eq. (5)–(6), the two edges as
//! polylines, and the mass properties of board plus ballast ([`MassProperties`]).
//!
//! # Board frame
//!
//! Origin at the centre of the flat base (mid-length, on the centreline, z = 0 on the
//! underside of the flat base); X toward the nose, Y across, Z up from the base
//! (right-handed). SI units throughout (m, kg, m², kg·m²); kick angles in the file are in
//! degrees.
//!
//! The modelling choices the paper leaves open are described in `docs/board.md`.

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};

mod error;
pub mod geometry;
pub mod mass;
pub mod output;
pub mod spec;

pub use error::{BoardError, FieldError};
pub use spec::{Ballast, BoardSpec, Kick, Material, Placement, Sidecut, SpecViolation};

/// A board ready for simulation. All quantities in the board frame (see the crate docs).
#[derive(Debug, Clone)]
pub struct Board {
    /// Name from the board file.
    pub name: String,
    /// Closed, outward-oriented triangle mesh of the plate (without the ballast), m.
    pub mesh: BoardMesh,
    /// Small elements of the base (flat part and kicks) for eq. (5)–(6).
    pub base: Vec<BaseElement>,
    /// The two edges as polylines along the base outline: [+Y side, −Y side], tail to
    /// nose, m.
    pub edges: [Vec<DVec3>; 2],
    /// Mass properties of board plus ballast.
    pub mass: MassProperties,
    /// Mass properties of the plate alone (no ballast).
    pub plate: MassProperties,
    /// The ballast's own mass properties (cog = the box centre), if the board has one.
    pub ballast: Option<MassProperties>,
    /// The validated spec the board was built from.
    pub spec: BoardSpec,
    /// Volume of the plate mesh, m³.
    pub volume_m3: f64,
    /// Density of the plate, kg/m³ (stated, or derived from the stated plate mass).
    pub density_kg_m3: f64,
    /// Sidecut depth on each side, m (0 for a straight board).
    pub sidecut_depth_m: f64,
    /// Waist width (narrowest width, at mid-length), m.
    pub waist_width_m: f64,
    /// Total area of the base elements (flat part and kicks), m².
    pub base_area_m2: f64,
    /// Developed station coordinates of the mesh along the board, tail to nose, m.
    pub stations_m: Vec<f64>,
    /// Number of mesh cells across the width.
    pub cells_across: usize,
    /// Points whose convex hull is the plate's convex hull: the four corners of the
    /// cross-section at the breakpoints and in the bends, m. (The mesh's own vertices
    /// hold long runs of coplanar points on which parry's quickhull can fail.)
    pub hull_points: Vec<DVec3>,
}

/// A triangle mesh in the board frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardMesh {
    /// Vertex positions, m.
    pub vertices: Vec<DVec3>,
    /// Triangles as indices into `vertices`, wound counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// One small element p of the base, for the linear spring model of eq. (5)–(6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseElement {
    /// Centre of the element, board frame, m (on the base surface).
    pub centre: DVec3,
    /// Unit normal pointing out of the board into the snow (−Z on the flat part; tilted
    /// on the kicks).
    pub normal: DVec3,
    /// Area ΔA_p, m².
    pub area: f64,
}

/// Mass, centre of gravity and inertia of a rigid body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Mass, kg (for [`Board::mass`]: board plus ballast).
    pub mass: f64,
    /// Centre of gravity, board frame, m.
    pub cog: DVec3,
    /// Inertia tensor about the centre of gravity, board axes, kg·m².
    pub inertia: DMat3,
}

impl BoardMesh {
    /// The mesh as a parry `TriMesh` (board frame, m).
    pub fn to_trimesh(&self) -> Result<parry3d_f64::shape::TriMesh, BoardError> {
        parry3d_f64::shape::TriMesh::new(self.vertices.clone(), self.triangles.clone())
            .map_err(|e| BoardError::Mesh(format!("{e:?}")))
    }

    /// Axis-aligned bounds (min, max) of the vertices, m.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.vertices.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        )
    }
}

/// Reads and builds a board from a RON board file. Alias of [`Board::from_file`].
pub fn load(path: &Path) -> Result<Board, BoardError> {
    Board::from_file(path)
}

/// Parses a board file's text into a spec without validating it; errors name `path`.
pub fn parse_spec(text: &str, path: &Path) -> Result<BoardSpec, BoardError> {
    carve_io::parse_ron::<BoardSpec>(text, path).map_err(BoardError::from)
}

/// Finds the 1-based line of a dotted field path in RON text: carve-io's
/// [`carve_io::locate_field`], re-exported here for the callers written against this crate.
pub use carve_io::locate_field;

impl Board {
    /// Reads a RON board file and builds the board. Errors name the file, the line and
    /// the field, and the valid range.
    pub fn from_file(path: &Path) -> Result<Board, BoardError> {
        let text = carve_io::read_text(path).map_err(BoardError::from)?;
        Self::from_str_at(&text, path)
    }

    /// Builds a board from the text of a board file; `path` is used in error messages.
    pub fn from_str_at(text: &str, path: &Path) -> Result<Board, BoardError> {
        let spec = parse_spec(text, path)?;
        Self::from_spec(spec).map_err(|e| match e {
            BoardError::Invalid(mut f) => {
                f.path = Some(PathBuf::from(path));
                f.line = locate_field(text, &f.field);
                BoardError::Invalid(f)
            }
            // Should not happen for a spec that passed its checks; still name the file.
            BoardError::Mesh(m) => BoardError::Mesh(format!("{m} (board file {})", path.display())),
            other => other,
        })
    }

    /// Validates a spec and builds the board.
    pub fn from_spec(spec: BoardSpec) -> Result<Board, BoardError> {
        spec.validate().map_err(|v| {
            BoardError::Invalid(Box::new(FieldError {
                path: None,
                line: None,
                field: v.field,
                value: v.value,
                reason: v.reason,
                range: v.range,
            }))
        })?;
        let built = geometry::build(&spec);
        let integrals = mass::integrate(&built.mesh);
        if integrals.volume.is_nan() || integrals.volume <= 0.0 || !integrals.volume.is_finite() {
            return Err(BoardError::Mesh(format!(
                "mesh volume {} m³ is not positive",
                integrals.volume
            )));
        }
        let density = match spec.material {
            Material::Mass(m) => m / integrals.volume,
            Material::Density(d) => d,
        };
        let plate = mass::of_mesh(&integrals, density);
        let ballast = spec.ballast.map(|b| {
            let size = DVec3::from_array(b.size_m);
            let centre = match b.placement {
                Placement::Position(p) => DVec3::from_array(p),
                Placement::Cog(c) => {
                    (DVec3::from_array(c) * (plate.mass + b.mass_kg) - plate.cog * plate.mass)
                        / b.mass_kg
                }
            };
            mass::of_box(b.mass_kg, size, centre)
        });
        let total = match &ballast {
            Some(b) => mass::combine(&[plate, *b]),
            None => plate,
        };
        let base_area_m2 = built.base.iter().map(|e| e.area).sum();
        Ok(Board {
            name: spec.name.clone(),
            mesh: built.mesh,
            base: built.base,
            edges: built.edges,
            mass: total,
            plate,
            ballast,
            volume_m3: integrals.volume,
            density_kg_m3: density,
            sidecut_depth_m: spec.sidecut_depth_m(),
            waist_width_m: spec.waist_width_m(),
            base_area_m2,
            stations_m: built.stations,
            cells_across: built.cells_across,
            hull_points: built.hull_points,
            spec,
        })
    }

    /// Projected length (tail tip to nose tip along X), m.
    pub fn projected_length_m(&self) -> f64 {
        let (lo, hi) = self.mesh.bounds();
        hi.x - lo.x
    }

    /// The plate's convex hull (parry's `try_convex_hull` of [`Board::hull_points`]):
    /// points and outward triangles, m, for broad-phase bounds.
    ///
    /// The hull is computed on the points scaled to a unit box and scaled back: parry
    /// treats a plate 1 mm thick and 0.5 m long as flat and returns a two-sided polygon
    /// otherwise. An affine map preserves the hull and its orientation.
    pub fn convex_hull(&self) -> Result<(Vec<DVec3>, Vec<[u32; 3]>), BoardError> {
        let (lo, hi) = self.hull_points.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        );
        let centre = 0.5 * (lo + hi);
        let ext = (hi - lo).max(DVec3::splat(1e-12));
        let scaled: Vec<DVec3> = self
            .hull_points
            .iter()
            .map(|p| (*p - centre) / ext)
            .collect();
        let (pts, tris) = parry3d_f64::transformation::try_convex_hull(&scaled)
            .map_err(|e| BoardError::Mesh(format!("convex hull: {e:?}")))?;
        Ok((pts.into_iter().map(|p| p * ext + centre).collect(), tris))
    }

    /// The plate's convex hull as a parry `ConvexPolyhedron` (from
    /// [`Board::convex_hull`]).
    pub fn convex_polyhedron(&self) -> Result<parry3d_f64::shape::ConvexPolyhedron, BoardError> {
        let (pts, tris) = self.convex_hull()?;
        parry3d_f64::shape::ConvexPolyhedron::from_convex_mesh(pts, &tris)
            .ok_or_else(|| BoardError::Mesh("parry rejected the convex hull".into()))
    }

    /// The mesh as a parry `TriMesh`. Shorthand for `self.mesh.to_trimesh()`.
    pub fn trimesh(&self) -> Result<parry3d_f64::shape::TriMesh, BoardError> {
        self.mesh.to_trimesh()
    }
}
