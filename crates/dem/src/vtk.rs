//! Snapshots that ParaView opens.
//!
//! - Legacy ASCII VTK polydata ([`write_particles`], [`write_body`], [`Snapshots`]): one
//!   file for the particles (radius, velocity, force, angular velocity) and one per rigid
//!   body (its mesh in world frame).
//! - VTK XML polydata (`.vtp`) with binary arrays ([`vtp_points`], [`vtp_mesh`]) and the
//!   `.pvd` collection that lists a time series' frames ([`pvd`]). The arrays are stored
//!   raw in an appended block (`<AppendedData encoding="raw">`, little endian, each array
//!   preceded by its length in bytes as a 64-bit unsigned integer, `header_type="UInt64"`),
//!   which ParaView and VTK read directly: 121 bytes a particle with three vectors, a
//!   scalar, a flag and an index (2.8 MB for 22,821 particles).

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::body::RigidBody;
use crate::particles::Particles;
use crate::world::World;

/// Writes points as VTK polydata with per-point scalar and vector fields (each field as
/// long as `points`).
pub fn write_points(
    path: &Path,
    title: &str,
    points: &[DVec3],
    scalars: &[(&str, &[f64])],
    vectors: &[(&str, &[DVec3])],
) -> io::Result<()> {
    let n = points.len();
    let mut s = String::with_capacity(n * (40 + 20 * scalars.len() + 60 * vectors.len()) + 512);
    let _ = writeln!(
        s,
        "# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET POLYDATA"
    );
    let _ = writeln!(s, "POINTS {n} double");
    for x in points {
        let _ = writeln!(s, "{:e} {:e} {:e}", x.x, x.y, x.z);
    }
    let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
    for i in 0..n {
        let _ = writeln!(s, "1 {i}");
    }
    let _ = writeln!(s, "POINT_DATA {n}");
    for (name, v) in scalars {
        let _ = writeln!(s, "SCALARS {name} double 1\nLOOKUP_TABLE default");
        for x in v.iter().take(n) {
            let _ = writeln!(s, "{x:e}");
        }
    }
    for (name, v) in vectors {
        let _ = writeln!(s, "VECTORS {name} double");
        for x in v.iter().take(n) {
            let _ = writeln!(s, "{:e} {:e} {:e}", x.x, x.y, x.z);
        }
    }
    carve_io::write_atomic(path, s).map_err(io::Error::other)
}

/// Writes the particles as VTK polydata: radius, id, velocity, force, angular velocity.
pub fn write_particles(path: &Path, p: &Particles) -> io::Result<()> {
    let ids: Vec<f64> = (0..p.len()).map(|i| i as f64).collect();
    write_points(
        path,
        "carve-dem particles",
        &p.position,
        &[("radius", &p.radius), ("id", &ids)],
        &[
            ("velocity", &p.velocity),
            ("force", &p.force),
            ("angular_velocity", &p.angular_velocity),
        ],
    )
}

/// Writes a body's mesh, in world coordinates, as VTK polydata.
pub fn write_body(path: &Path, b: &RigidBody) -> io::Result<()> {
    let v = &b.shape.vertices;
    let t = &b.shape.triangles;
    let mut s = String::with_capacity(v.len() * 60 + t.len() * 30 + 256);
    s.push_str("# vtk DataFile Version 3.0\ncarve-dem body\nASCII\nDATASET POLYDATA\n");
    let _ = writeln!(s, "POINTS {} double", v.len());
    for &p in v {
        let w = b.to_world(p);
        let _ = writeln!(s, "{:e} {:e} {:e}", w.x, w.y, w.z);
    }
    let _ = writeln!(s, "POLYGONS {} {}", t.len(), 4 * t.len());
    for tri in t {
        let _ = writeln!(s, "3 {} {} {}", tri[0], tri[1], tri[2]);
    }
    carve_io::write_atomic(path, s).map_err(io::Error::other)
}

/// Writes snapshots every `interval` steps into a directory, numbered by step.
#[derive(Clone, Debug)]
pub struct Snapshots {
    /// Output directory (created on first write).
    pub dir: PathBuf,
    /// Steps between snapshots (≥ 1).
    pub interval: u64,
}

impl Snapshots {
    /// Snapshots into `dir` every `interval` steps (an interval of 0 is taken as 1).
    pub fn new(dir: impl Into<PathBuf>, interval: u64) -> Self {
        Self {
            dir: dir.into(),
            interval: interval.max(1),
        }
    }

    /// Writes `particles_STEP.vtk` and `body{k}_STEP.vtk` if the world's step count is a
    /// multiple of the interval; returns whether it wrote.
    pub fn maybe_write(&self, world: &World) -> io::Result<bool> {
        if !world.steps().is_multiple_of(self.interval) {
            return Ok(false);
        }
        self.write(world)?;
        Ok(true)
    }

    /// Writes the snapshot of the current step.
    pub fn write(&self, world: &World) -> io::Result<()> {
        std::fs::create_dir_all(&self.dir)?;
        let step = world.steps();
        write_particles(
            &self.dir.join(format!("particles_{step:08}.vtk")),
            world.particles(),
        )?;
        for (k, b) in world.bodies().iter().enumerate() {
            write_body(&self.dir.join(format!("body{k}_{step:08}.vtk")), b)?;
        }
        Ok(())
    }
}

/// One point-data array of a `.vtp` file (as long as the points).
#[derive(Clone, Copy, Debug)]
#[non_exhaustive]
pub enum PointData<'a> {
    /// One `Float64` per point.
    Scalars(&'a [f64]),
    /// Three `Float64` components per point.
    Vectors(&'a [DVec3]),
    /// One `UInt8` per point (flags such as awake, 0 or 1).
    Flags(&'a [u8]),
    /// One `UInt32` per point (indices such as the particle's index in the world).
    Ids(&'a [u32]),
}

impl PointData<'_> {
    fn len(&self) -> usize {
        match self {
            PointData::Scalars(v) => v.len(),
            PointData::Vectors(v) => v.len(),
            PointData::Flags(v) => v.len(),
            PointData::Ids(v) => v.len(),
        }
    }
}

/// The appended raw block of a `.vtp` file and the XML that points into it.
struct Appended {
    xml: String,
    data: Vec<u8>,
}

impl Appended {
    fn new(capacity: usize) -> Self {
        Self {
            xml: String::with_capacity(2048),
            data: Vec::with_capacity(capacity),
        }
    }

    /// Appends one array (its 64-bit length, then its bytes) and writes its
    /// `<DataArray>` element.
    fn array(&mut self, vtk_type: &str, name: Option<&str>, components: usize, bytes: &[u8]) {
        let name = name
            .map(|n| format!(" Name=\"{}\"", xml_escape(n)))
            .unwrap_or_default();
        let _ = writeln!(
            self.xml,
            "        <DataArray type=\"{vtk_type}\"{name} NumberOfComponents=\"{components}\" format=\"appended\" offset=\"{}\"/>",
            self.data.len()
        );
        self.data
            .extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        self.data.extend_from_slice(bytes);
    }

    fn f64s(&mut self, name: Option<&str>, v: &[f64]) {
        let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.array("Float64", name, 1, &b);
    }

    fn vec3s(&mut self, name: Option<&str>, v: &[DVec3]) {
        let b: Vec<u8> = v
            .iter()
            .flat_map(|x| x.to_array())
            .flat_map(|x| x.to_le_bytes())
            .collect();
        self.array("Float64", name, 3, &b);
    }

    fn u8s(&mut self, name: Option<&str>, v: &[u8]) {
        self.array("UInt8", name, 1, v);
    }

    fn i64s(&mut self, name: &str, v: impl Iterator<Item = i64>) {
        let b: Vec<u8> = v.flat_map(|x| x.to_le_bytes()).collect();
        self.array("Int64", Some(name), 1, &b);
    }

    /// The whole file: `piece` is the `<Piece ...>` opening tag's attributes.
    fn finish(self, piece: &str) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.xml.len() + self.data.len() + 512);
        out.extend_from_slice(
            b"<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n",
        );
        out.extend_from_slice(format!("    <Piece {piece}>\n").as_bytes());
        out.extend_from_slice(self.xml.as_bytes());
        out.extend_from_slice(
            b"    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _",
        );
        out.extend_from_slice(&self.data);
        out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
        out
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A `.vtp` file (VTK XML polydata, binary appended arrays) of `points`, each a vertex
/// cell, with the named point-data arrays. An array whose length is not the number of
/// points is refused (`InvalidInput`).
pub fn vtp_points(points: &[DVec3], data: &[(&str, PointData<'_>)]) -> io::Result<Vec<u8>> {
    let n = points.len();
    if let Some((name, d)) = data.iter().find(|(_, d)| d.len() != n) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("point data `{name}` has {} values for {n} points", d.len()),
        ));
    }
    let mut a = Appended::new(n * (24 + 8 * 2) + data.len() * n * 24 + 1024);
    let scalars = data
        .iter()
        .find(|(_, d)| !matches!(d, PointData::Vectors(_)))
        .map(|(name, _)| format!(" Scalars=\"{}\"", xml_escape(name)))
        .unwrap_or_default();
    let vectors = data
        .iter()
        .find(|(_, d)| matches!(d, PointData::Vectors(_)))
        .map(|(name, _)| format!(" Vectors=\"{}\"", xml_escape(name)))
        .unwrap_or_default();
    let _ = writeln!(a.xml, "      <PointData{scalars}{vectors}>");
    for (name, d) in data {
        match d {
            PointData::Scalars(v) => a.f64s(Some(name), v),
            PointData::Vectors(v) => a.vec3s(Some(name), v),
            PointData::Flags(v) => a.u8s(Some(name), v),
            PointData::Ids(v) => {
                let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                a.array("UInt32", Some(name), 1, &b);
            }
        }
    }
    a.xml.push_str("      </PointData>\n      <Points>\n");
    a.vec3s(Some("Points"), points);
    a.xml.push_str("      </Points>\n      <Verts>\n");
    a.i64s("connectivity", 0..n as i64);
    a.i64s("offsets", 1..=n as i64);
    a.xml.push_str("      </Verts>\n");
    Ok(a.finish(&format!(
        "NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\""
    )))
}

/// A `.vtp` file of a triangle mesh (`vertices` in the frame they are given in,
/// `triangles` indexing them) as polygons. A triangle naming a vertex that does not exist
/// is refused (`InvalidInput`).
pub fn vtp_mesh(vertices: &[DVec3], triangles: &[[u32; 3]]) -> io::Result<Vec<u8>> {
    if let Some(t) = triangles
        .iter()
        .find(|t| t.iter().any(|&i| i as usize >= vertices.len()))
    {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "triangle {t:?} names a vertex past the {} given",
                vertices.len()
            ),
        ));
    }
    let mut a = Appended::new(vertices.len() * 24 + triangles.len() * 32 + 1024);
    a.xml.push_str("      <Points>\n");
    a.vec3s(Some("Points"), vertices);
    a.xml.push_str("      </Points>\n      <Polys>\n");
    a.i64s(
        "connectivity",
        triangles.iter().flat_map(|t| t.map(i64::from)),
    );
    a.i64s("offsets", (1..=triangles.len() as i64).map(|k| 3 * k));
    a.xml.push_str("      </Polys>\n");
    Ok(a.finish(&format!(
        "NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\"",
        vertices.len(),
        triangles.len()
    )))
}

/// A `.pvd` collection: each frame's time (s) and file (relative to the `.pvd`'s folder),
/// in the order given. Times are written in Rust's shortest round-trip form, so a reader
/// gets the same `f64` back.
pub fn pvd(frames: &[(f64, &str)]) -> String {
    let mut s = String::with_capacity(128 + frames.len() * 80);
    s.push_str(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, file) in frames {
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{t:?}\" group=\"\" part=\"0\" file=\"{}\"/>",
            xml_escape(file)
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The appended block and the offsets of a `.vtp` file's arrays, in order.
    fn arrays(file: &[u8]) -> Vec<Vec<u8>> {
        let marker = b"<AppendedData encoding=\"raw\">\n   _";
        let start = file
            .windows(marker.len())
            .position(|w| w == marker)
            .unwrap();
        let head = std::str::from_utf8(&file[..start]).unwrap();
        let data = &file[start + marker.len()..];
        head.split("offset=\"")
            .skip(1)
            .map(|s| {
                let off: usize = s[..s.find('"').unwrap()].parse().unwrap();
                let len = u64::from_le_bytes(data[off..off + 8].try_into().unwrap()) as usize;
                data[off + 8..off + 8 + len].to_vec()
            })
            .collect()
    }

    #[test]
    fn points_round_trip_through_the_appended_block() {
        let p = [DVec3::new(1.0, 2.0, 3.0), DVec3::new(-0.5, 0.25, 1e-9)];
        let r = [0.007, 0.008];
        let awake = [1u8, 0];
        let f = vtp_points(
            &p,
            &[
                ("radius", PointData::Scalars(&r)),
                ("awake", PointData::Flags(&awake)),
            ],
        )
        .unwrap();
        let a = arrays(&f);
        assert_eq!(a.len(), 5, "radius, awake, points, connectivity, offsets");
        assert_eq!(
            a[0],
            [0.007f64.to_le_bytes(), 0.008f64.to_le_bytes()].concat()
        );
        assert_eq!(a[1], vec![1u8, 0]);
        let z1 = f64::from_le_bytes(a[2][40..48].try_into().unwrap());
        assert_eq!(z1, 1e-9);
        assert_eq!(a[4], [1i64.to_le_bytes(), 2i64.to_le_bytes()].concat());
        assert!(vtp_points(&p, &[("radius", PointData::Scalars(&r[..1]))]).is_err());
    }

    #[test]
    fn a_mesh_has_its_polygons_and_refuses_a_missing_vertex() {
        let v = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        let t = [[0, 1, 2], [0, 2, 3]];
        let f = vtp_mesh(&v, &t).unwrap();
        let text = String::from_utf8_lossy(&f);
        assert!(text.contains("NumberOfPoints=\"4\"") && text.contains("NumberOfPolys=\"2\""));
        let a = arrays(&f);
        assert_eq!(a[2], [3i64.to_le_bytes(), 6i64.to_le_bytes()].concat());
        assert_eq!(a[1].len(), 6 * 8);
        assert!(vtp_mesh(&v, &[[0, 1, 4]]).is_err());
    }

    #[test]
    fn pvd_lists_times_that_read_back_exactly() {
        let s = pvd(&[(0.0, "a_0.vtp"), (0.1 + 0.2, "a&1.vtp")]);
        assert!(s.contains("timestep=\"0.30000000000000004\""));
        assert!(s.contains("file=\"a&amp;1.vtp\""));
        assert_eq!(s.matches("<DataSet").count(), 2);
    }
}
