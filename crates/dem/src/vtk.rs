//! Snapshots that ParaView opens: legacy VTK polydata, one file for the particles (radius,
//! velocity, force, angular velocity) and one per rigid body (its mesh in world frame).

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
    std::fs::write(path, s)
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
    std::fs::write(path, s)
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
        if world.steps() % self.interval != 0 {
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
