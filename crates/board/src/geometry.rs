//! Board geometry: the base profile along the board (flat part and kicks), the outline
//! (sidecut), and the structured mesh built from them.
//!
//! The board is a plate of constant thickness. A point of the unbent blank is named by
//! its developed coordinate `s` along the board (m, 0 at mid-length, +s toward the nose)
//! and `y` across. Bending maps it onto the base surface at `(x(s), y, z(s))`; the top
//! surface lies `thickness` along the base's upward normal. On the flat part x = s, z = 0.

use glam::DVec3;

use crate::spec::{BoardSpec, Kick, Sidecut, MAX_BEND_STEP_DEG};
use crate::{BaseElement, BoardMesh};

/// The base profile of a validated spec: the curve (x(s), z(s)) in the board's XZ plane.
#[derive(Debug, Clone, Copy)]
pub struct Profile {
    half_length: f64,
    nose: KickGeom,
    tail: KickGeom,
}

#[derive(Debug, Clone, Copy)]
struct KickGeom {
    /// Developed coordinate where the bend starts (distance from mid-length), m.
    start: f64,
    /// Bend radius on the base, m.
    radius: f64,
    /// Kick angle, rad.
    angle: f64,
}

impl KickGeom {
    fn new(half_length: f64, k: &Kick) -> Self {
        Self {
            start: half_length - k.length_m,
            radius: k.bend_radius_m,
            angle: k.angle_deg.to_radians(),
        }
    }

    /// Developed length of the bend, m.
    fn bend_length(&self) -> f64 {
        self.radius * self.angle
    }

    /// For distance `d` ≥ 0 from mid-length: (distance along X, z, angle of the tangent).
    fn map(&self, d: f64) -> (f64, f64, f64) {
        if d <= self.start || self.angle <= 0.0 {
            return (d, 0.0, 0.0);
        }
        let u = d - self.start;
        let b = self.bend_length();
        if u <= b && self.radius > 0.0 {
            let phi = u / self.radius;
            (
                self.start + self.radius * phi.sin(),
                self.radius * (1.0 - phi.cos()),
                phi,
            )
        } else {
            let (st, ct) = self.angle.sin_cos();
            (
                self.start + self.radius * st + (u - b) * ct,
                self.radius * (1.0 - ct) + (u - b) * st,
                self.angle,
            )
        }
    }
}

impl Profile {
    /// The profile of a (validated) spec.
    pub fn new(spec: &BoardSpec) -> Self {
        let h = 0.5 * spec.length_m;
        Self {
            half_length: h,
            nose: KickGeom::new(h, &spec.nose),
            tail: KickGeom::new(h, &spec.tail),
        }
    }

    /// Base point (x, 0, z) and the unit upward (into the board) normal at developed
    /// coordinate `s`, m.
    pub fn at(&self, s: f64) -> (DVec3, DVec3) {
        if s >= 0.0 {
            let (x, z, a) = self.nose.map(s);
            (DVec3::new(x, 0.0, z), DVec3::new(-a.sin(), 0.0, a.cos()))
        } else {
            let (x, z, a) = self.tail.map(-s);
            (DVec3::new(-x, 0.0, z), DVec3::new(a.sin(), 0.0, a.cos()))
        }
    }

    /// Developed coordinates of the mesh stations, tail tip to nose tip: every breakpoint
    /// (tips, bend ends, contact points, mid-length) plus enough stations between them that
    /// no segment is longer than `res` m or turns more than 3° in a bend.
    pub fn stations(&self, spec: &BoardSpec, res: f64) -> Vec<f64> {
        self.stations_marked(spec, res)
            .into_iter()
            .map(|(s, _)| s)
            .collect()
    }

    /// As [`Profile::stations`], each with a flag: true for the stations the convex hull
    /// needs: the tips, the ends of the flat part, the bends (ends and inside), and a
    /// contact point that lies on a kick. Between those the plate is ruled and no wider
    /// than at the ends, so other stations add only coplanar and collinear points, on
    /// which parry's quickhull builds inverted slivers.
    pub fn stations_marked(&self, spec: &BoardSpec, res: f64) -> Vec<(f64, bool)> {
        let h = self.half_length;
        let le = 0.5 * spec.effective_edge_m;
        let kicked = |k: &KickGeom| k.angle > 0.0 && k.start < h;
        let (nk, tk) = (kicked(&self.nose), kicked(&self.tail));
        // Ends of the flat part (distance from mid-length on each side).
        let fnose = if nk { self.nose.start } else { h };
        let ftail = if tk { self.tail.start } else { h };
        // A contact point on the flat part is a hull vertex only when the flat part's far
        // end is narrower than full width (it lies inside the sidecut); otherwise it is
        // collinear with the full-width flat ends and would only add a degenerate point.
        let sidecut = matches!(spec.sidecut, Sidecut::Radius(_));
        let tail_contact = sidecut && ((tk && le > ftail) || (le < ftail && le > fnose));
        let nose_contact = sidecut && ((nk && le > fnose) || (le < fnose && le > ftail));
        let mut breaks = vec![
            (-h, true),
            (-self.tail.start, tk),
            (-(self.tail.start + self.tail.bend_length()), tk),
            (-le, tail_contact),
            (0.0, false),
            (le, nose_contact),
            (self.nose.start, nk),
            (self.nose.start + self.nose.bend_length(), nk),
            (h, true),
        ];
        breaks.retain(|(b, _)| b.is_finite() && *b >= -h && *b <= h);
        breaks.sort_by(|a, b| a.0.total_cmp(&b.0));
        breaks.dedup_by(|a, b| {
            let same = (a.0 - b.0).abs() < 1e-9;
            if same {
                b.1 |= a.1;
            }
            same
        });
        let step = MAX_BEND_STEP_DEG.to_radians();
        let mut out = Vec::new();
        for w in breaks.windows(2) {
            let ((a, a_hull), (b, _)) = (w[0], w[1]);
            let len = b - a;
            // Angle turned over this interval (non-zero only inside a bend).
            let turn = (self.at(b).1.angle_between(self.at(a).1)).abs();
            // Along a sidecut the outline is a circular arc, steeper than the centreline
            // near the contact points: there the stations are spaced evenly in the arc's
            // angle, so no edge segment is longer than `res`.
            let n_turn = (turn / step).ceil();
            let arc = match spec.sidecut {
                Sidecut::Radius(r) if a.abs().max(b.abs()) <= le + 1e-12 => {
                    let fa = (a / r).clamp(-1.0, 1.0).asin();
                    let fb = (b / r).clamp(-1.0, 1.0).asin();
                    Some((r, fa, fb))
                }
                _ => None,
            };
            let arc_len = arc.map_or(len, |(r, fa, fb)| (r * (fb - fa)).max(len));
            let n = (arc_len / res).ceil().max(n_turn).max(1.0) as usize;
            for k in 0..n {
                let f = k as f64 / n as f64;
                let s = match arc {
                    Some((r, fa, fb)) => r * (fa + (fb - fa) * f).sin(),
                    None => a + len * f,
                };
                out.push((s, (k == 0 && a_hull) || turn > 1e-6));
            }
        }
        if let Some(last) = breaks.last() {
            out.push((last.0, true));
        }
        out
    }
}

/// Half-width of the outline at developed coordinate `s`, m.
pub fn half_width(spec: &BoardSpec, s: f64) -> f64 {
    let w2 = 0.5 * spec.width_m;
    match spec.sidecut {
        Sidecut::Straight => w2,
        Sidecut::Radius(r) => {
            let c = 0.5 * spec.effective_edge_m;
            if s.abs() >= c {
                w2
            } else {
                let h = spec.sidecut_depth_m();
                w2 - h + r - (r * r - s * s).max(0.0).sqrt()
            }
        }
    }
}

/// Everything the mesh builder produces.
pub struct Built {
    /// The closed mesh.
    pub mesh: BoardMesh,
    /// The base elements (one per base quad).
    pub base: Vec<BaseElement>,
    /// The two base edges, [+Y, −Y], tail to nose.
    pub edges: [Vec<DVec3>; 2],
    /// Developed station coordinates, m.
    pub stations: Vec<f64>,
    /// Number of cells across the width.
    pub cells_across: usize,
    /// The points whose convex hull is the plate's convex hull (corners of the hull
    /// stations), m.
    pub hull_points: Vec<DVec3>,
}

/// Builds the structured mesh of a validated spec.
///
/// Vertices form two (stations × (cells_across + 1)) grids, one on the base and one on the
/// top surface; quads are split into two triangles; the sides and the two tip faces close
/// the plate. All triangles are wound counter-clockwise seen from outside.
pub fn build(spec: &BoardSpec) -> Built {
    let profile = Profile::new(spec);
    let res = spec.resolution_m;
    let marked = profile.stations_marked(spec, res);
    let stations: Vec<f64> = marked.iter().map(|(s, _)| *s).collect();
    let ny = ((spec.width_m / res).ceil() as usize).max(2);
    let ns = stations.len();
    let row = ny + 1;
    let t = spec.thickness_m;

    let mut vertices = Vec::with_capacity(2 * ns * row);
    let mut edges = [Vec::with_capacity(ns), Vec::with_capacity(ns)];
    let mut tops = Vec::with_capacity(ns * row);
    let mut hull_points = Vec::new();
    for &(s, hull) in &marked {
        let (p, up) = profile.at(s);
        let hw = half_width(spec, s);
        if hull {
            for y in [-hw, hw] {
                let b = p + DVec3::new(0.0, y, 0.0);
                hull_points.push(b);
                hull_points.push(b + t * up);
            }
        }
        for j in 0..=ny {
            let y = hw * (-1.0 + 2.0 * j as f64 / ny as f64);
            let b = p + DVec3::new(0.0, y, 0.0);
            vertices.push(b);
            tops.push(b + t * up);
        }
        edges[0].push(p + DVec3::new(0.0, hw, 0.0));
        edges[1].push(p + DVec3::new(0.0, -hw, 0.0));
    }
    let top0 = vertices.len() as u32;
    vertices.extend(tops);

    let bi = |i: usize, j: usize| (i * row + j) as u32;
    let ti = |i: usize, j: usize| top0 + (i * row + j) as u32;
    let mut triangles = Vec::with_capacity(4 * ns * row);
    let mut base = Vec::with_capacity(ns * ny);
    for i in 0..ns.saturating_sub(1) {
        for j in 0..ny {
            // Base (outward −Z on the flat part).
            let (a, b, c, d) = (bi(i, j), bi(i, j + 1), bi(i + 1, j + 1), bi(i + 1, j));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
            let [va, vb, vc, vd] = [a, b, c, d].map(|k| vertices[k as usize]);
            let n1 = (vb - va).cross(vc - va);
            let n2 = (vc - va).cross(vd - va);
            let area = 0.5 * (n1.length() + n2.length());
            let normal = (n1 + n2).normalize_or_zero();
            base.push(BaseElement {
                centre: 0.25 * (va + vb + vc + vd),
                normal,
                area,
            });
            // Top (outward +Z).
            let (a, b, c, d) = (ti(i, j), ti(i, j + 1), ti(i + 1, j + 1), ti(i + 1, j));
            triangles.push([a, c, b]);
            triangles.push([a, d, c]);
        }
        // +Y side.
        let (b0, b1, t0, t1) = (bi(i, ny), bi(i + 1, ny), ti(i, ny), ti(i + 1, ny));
        triangles.push([b0, t0, t1]);
        triangles.push([b0, t1, b1]);
        // −Y side.
        let (b0, b1, t0, t1) = (bi(i, 0), bi(i + 1, 0), ti(i, 0), ti(i + 1, 0));
        triangles.push([b0, t1, t0]);
        triangles.push([b0, b1, t1]);
    }
    // Tail tip face (outward −X) and nose tip face (outward +X).
    let last = ns.saturating_sub(1);
    for j in 0..ny {
        let (b0, b1, t0, t1) = (bi(0, j), bi(0, j + 1), ti(0, j), ti(0, j + 1));
        triangles.push([b0, t0, t1]);
        triangles.push([b0, t1, b1]);
        let (b0, b1, t0, t1) = (bi(last, j), bi(last, j + 1), ti(last, j), ti(last, j + 1));
        triangles.push([b0, t1, t0]);
        triangles.push([b0, b1, t1]);
    }
    Built {
        mesh: BoardMesh {
            vertices,
            triangles,
        },
        base,
        edges,
        stations,
        cells_across: ny,
        hull_points,
    }
}
