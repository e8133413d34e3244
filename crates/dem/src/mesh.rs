//! Triangle-mesh shapes for rigid bodies, and the sphere–mesh contact query.
//!
//! A sphere touching a mesh gets one contact per local minimum of its distance to the
//! surface, not one per triangle: where it rests on a flat face split into several
//! triangles, or on a shared edge or vertex, it gets exactly one contact. Each triangle
//! within reach that faces the centre yields its closest point and the feature it lies
//! on (face, edge, vertex); an edge or vertex point is kept only if no neighbouring
//! triangle has a closer point (the Voronoi-region test), and only once (by the
//! lowest-index facing triangle that owns the feature). At a convex ridge this gives the
//! ridge contact; in a concave corner it gives one contact per face.

use std::collections::HashMap;

use glam::DVec3;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::shape::TriMesh;

use crate::error::DemError;

const NONE: u32 = u32::MAX;

/// A triangle mesh with the topology the contact query needs.
#[derive(Clone)]
pub struct MeshShape {
    trimesh: TriMesh,
    /// Vertices in the body frame (m).
    pub vertices: Vec<DVec3>,
    /// Triangles, counter-clockwise seen from outside (outward normals).
    pub triangles: Vec<[u32; 3]>,
    /// Outward unit normal of each triangle.
    pub normals: Vec<DVec3>,
    /// For triangle t and edge e (from vertex e to vertex e+1), the triangle across it.
    edge_neighbor: Vec<[u32; 3]>,
    /// For triangle t and edge e, the unit vector in the neighbour's plane, perpendicular
    /// to the edge, pointing into the neighbour (zero where there is none).
    into_neighbor: Vec<[DVec3; 3]>,
    /// `vertex_offsets[v]..[v+1]` index `vertex_links`: the vertices joined to v by an edge.
    vertex_offsets: Vec<u32>,
    vertex_links: Vec<u32>,
    /// `vertex_tri_offsets[v]..[v+1]` index `vertex_tris`: the triangles using v, ascending.
    vertex_tri_offsets: Vec<u32>,
    vertex_tris: Vec<u32>,
}

impl std::fmt::Debug for MeshShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshShape")
            .field("vertices", &self.vertices.len())
            .field("triangles", &self.triangles.len())
            .finish()
    }
}

/// Where on a triangle a closest point lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Feature {
    /// Inside the face.
    Face,
    /// On edge e (from local vertex e to e+1).
    Edge(u8),
    /// At local vertex v.
    Vertex(u8),
}

/// One contact of a sphere with a mesh, in the mesh's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshContact {
    /// Closest point on the surface (m).
    pub point: DVec3,
    /// Unit normal from the surface toward the sphere's centre.
    pub normal: DVec3,
    /// Distance from the surface to the centre (m).
    pub distance: f64,
    /// Triangle that reported it.
    pub triangle: u32,
}

impl MeshShape {
    /// Builds the shape; `what` names the body in errors. Triangles must be
    /// consistently oriented with outward normals and non-degenerate.
    pub fn new(
        vertices: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        what: &str,
    ) -> Result<Self, DemError> {
        let bad = |reason: String| DemError::InvalidMesh {
            what: what.to_string(),
            reason,
        };
        if triangles.is_empty() {
            return Err(bad("no triangles".into()));
        }
        for (i, v) in vertices.iter().enumerate() {
            if !v.is_finite() {
                return Err(bad(format!("vertex {i} is not finite: {v}")));
            }
        }
        let mut normals = Vec::with_capacity(triangles.len());
        for (t, tri) in triangles.iter().enumerate() {
            for &v in tri {
                if v as usize >= vertices.len() {
                    return Err(bad(format!(
                        "triangle {t} names vertex {v}, but there are {} vertices",
                        vertices.len()
                    )));
                }
            }
            let [a, b, c] = tri.map(|v| vertices[v as usize]);
            let cross = (b - a).cross(c - a);
            let len = cross.length();
            let scale = (b - a).length().max((c - a).length()).max(1e-300);
            if len.is_nan() || len <= 1e-12 * scale * scale {
                return Err(bad(format!("triangle {t} is degenerate (zero area)")));
            }
            normals.push(cross / len);
        }
        let mut edge_map: HashMap<(u32, u32), (u32, u8)> = HashMap::new();
        let mut edge_neighbor = vec![[NONE; 3]; triangles.len()];
        for (t, tri) in triangles.iter().enumerate() {
            for e in 0..3u8 {
                let (a, b) = (tri[e as usize], tri[(e as usize + 1) % 3]);
                let key = (a.min(b), a.max(b));
                if let Some(&(other, oe)) = edge_map.get(&key) {
                    if edge_neighbor[other as usize][oe as usize] != NONE {
                        return Err(bad(format!(
                            "edge ({a}, {b}) is shared by more than two triangles (non-manifold)"
                        )));
                    }
                    edge_neighbor[other as usize][oe as usize] = t as u32;
                    edge_neighbor[t][e as usize] = other;
                } else {
                    edge_map.insert(key, (t as u32, e));
                }
            }
        }
        let nv = vertices.len();
        let mut links: Vec<Vec<u32>> = vec![Vec::new(); nv];
        let mut tris_of: Vec<Vec<u32>> = vec![Vec::new(); nv];
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                links[a as usize].push(b);
                links[b as usize].push(a);
                tris_of[a as usize].push(t as u32);
            }
        }
        let mut vertex_offsets = Vec::with_capacity(nv + 1);
        let mut vertex_links = Vec::new();
        vertex_offsets.push(0);
        for mut l in links {
            l.sort_unstable();
            l.dedup();
            vertex_links.extend(l);
            vertex_offsets.push(vertex_links.len() as u32);
        }
        let mut vertex_tri_offsets = Vec::with_capacity(nv + 1);
        let mut vertex_tris = Vec::new();
        vertex_tri_offsets.push(0);
        for l in tris_of {
            // Pushed in ascending triangle order already.
            vertex_tris.extend(l);
            vertex_tri_offsets.push(vertex_tris.len() as u32);
        }
        let mut into_neighbor = vec![[DVec3::ZERO; 3]; triangles.len()];
        for (t, tri) in triangles.iter().enumerate() {
            for e in 0..3 {
                let other = edge_neighbor[t][e];
                if other == NONE {
                    continue;
                }
                let (a, b) = (tri[e], tri[(e + 1) % 3]);
                let (va, vb) = (vertices[a as usize], vertices[b as usize]);
                let o = triangles[other as usize];
                let w = o.iter().copied().find(|&v| v != a && v != b).unwrap_or(a);
                let edge = (vb - va).normalize();
                let r = vertices[w as usize] - va;
                into_neighbor[t][e] = (r - edge * edge.dot(r)).normalize();
            }
        }
        let trimesh = TriMesh::new(vertices.clone(), triangles.clone())
            .map_err(|e| bad(format!("parry rejected it: {e:?}")))?;
        Ok(Self {
            trimesh,
            vertices,
            triangles,
            normals,
            edge_neighbor,
            into_neighbor,
            vertex_offsets,
            vertex_links,
            vertex_tri_offsets,
            vertex_tris,
        })
    }

    /// The parry mesh (with its BVH).
    pub fn trimesh(&self) -> &TriMesh {
        &self.trimesh
    }

    /// Local bounding box (m).
    pub fn local_aabb(&self) -> (DVec3, DVec3) {
        let a = self.trimesh.local_aabb();
        (a.mins, a.maxs)
    }

    /// The contacts of a sphere of radius `radius` centred at `p` (mesh frame), pushed
    /// into `out` (cleared first).
    pub fn sphere_contacts(&self, p: DVec3, radius: f64, out: &mut Vec<MeshContact>) {
        out.clear();
        let aabb = Aabb::new(p - DVec3::splat(radius), p + DVec3::splat(radius));
        let r2 = radius * radius;
        for t in self.trimesh.bvh().intersect_aabb(&aabb) {
            let tri = self.triangles[t as usize];
            let [a, b, c] = tri.map(|v| self.vertices[v as usize]);
            // A centre behind a face's plane never touches that face: its contact, if any,
            // is an edge or vertex that a front-facing neighbour reports.
            if (p - a).dot(self.normals[t as usize]) <= 0.0 {
                continue;
            }
            let (q, feature) = closest_point_on_triangle(p, a, b, c);
            let d = p - q;
            let dist2 = d.length_squared();
            if dist2 >= r2 {
                continue;
            }
            let dist = dist2.sqrt();
            let n_face = self.normals[t as usize];
            let keep = match feature {
                Feature::Face => true,
                Feature::Edge(e) => self.keep_edge(t, e, p, d),
                Feature::Vertex(v) => self.keep_vertex(t, tri[v as usize], p, q, d),
            };
            if !keep {
                continue;
            }
            let normal = if dist > 1e-300 { d / dist } else { n_face };
            // Rounding can make two triangles both claim a point on their shared edge.
            if out
                .iter()
                .any(|o| (o.point - q).length_squared() <= 1e-24 + 1e-18 * r2)
            {
                continue;
            }
            out.push(MeshContact {
                point: q,
                normal,
                distance: dist,
                triangle: t,
            });
        }
    }

    /// An edge point is a local minimum if the triangle across does not bring the
    /// surface closer, and is reported by the lower-index triangle of the two.
    fn keep_edge(&self, t: u32, e: u8, p: DVec3, d: DVec3) -> bool {
        let other = self.edge_neighbor[t as usize][e as usize];
        if other == NONE {
            return d.dot(self.normals[t as usize]) > 0.0;
        }
        // Tolerance 1e-12 relative, compared squared to spare the square root.
        let x = d.dot(self.into_neighbor[t as usize][e as usize]);
        if x > 0.0 && x * x > 1e-24 * d.length_squared() {
            return false;
        }
        // On the outer side of both faces (a convex or flat edge).
        if d.dot(self.normals[t as usize] + self.normals[other as usize]) <= 0.0 {
            return false;
        }
        // Both triangles may find this point (a flat edge right under the centre, or a
        // convex ridge): the lower index reports it, unless it faces away and was skipped.
        t < other || !self.faces(other, p)
    }

    /// Whether `p` lies in front of triangle `t`'s plane.
    #[inline]
    fn faces(&self, t: u32, p: DVec3) -> bool {
        let v0 = self.vertices[self.triangles[t as usize][0] as usize];
        (p - v0).dot(self.normals[t as usize]) > 0.0
    }

    /// A vertex is a local minimum when no edge leaving it leads closer to the centre;
    /// it is reported by its lowest-index triangle.
    fn keep_vertex(&self, t: u32, v: u32, p: DVec3, q: DVec3, d: DVec3) -> bool {
        let (s, e) = (
            self.vertex_tri_offsets[v as usize] as usize,
            self.vertex_tri_offsets[v as usize + 1] as usize,
        );
        // Reported by the lowest-index triangle around v that faces the centre.
        let owner = self.vertex_tris[s..e]
            .iter()
            .copied()
            .find(|&o| self.faces(o, p));
        if owner != Some(t) {
            return false;
        }
        let (s, e) = (
            self.vertex_offsets[v as usize] as usize,
            self.vertex_offsets[v as usize + 1] as usize,
        );
        let d2 = d.length_squared();
        for &w in &self.vertex_links[s..e] {
            let dir = self.vertices[w as usize] - q;
            let x = d.dot(dir);
            if x > 0.0 && x * x > 1e-24 * d2 * dir.length_squared() {
                return false;
            }
        }
        true
    }
}

/// Closest point on triangle (a, b, c) to p, and the feature it lies on
/// (Ericson, Real-Time Collision Detection, 5.1.5).
pub fn closest_point_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, Feature) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + v * ab, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + w * ac, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + w * (c - b), Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, Feature::Face)
}

/// A box mesh (12 triangles, outward normals) with half-extents `h`, centred at the origin.
pub fn box_mesh(h: DVec3) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let v: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { -h.z } else { h.z },
            )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
    ];
    let mut t = Vec::new();
    for q in quads {
        t.push([q[0], q[1], q[2]]);
        t.push([q[0], q[2], q[3]]);
    }
    (v, t)
}
