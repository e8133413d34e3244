//! Particles as a LAMMPS `atom_style sphere` data file, so a peer code can start from
//! exactly the same packing (`docs/bench/peers/README.md`).

use std::fmt::Write as _;
use std::path::Path;

use crate::particles::{Mobility, Particles};

/// Writes `particles` as a LAMMPS data file (units si, `atom_style sphere`: columns
/// `id type diameter density x y z`, then a `Velocities` section). Free particles are
/// type 1, fixed ones type 2 (hold them with a LAMMPS group that no integrator fix
/// covers); `types` atom types are declared (at least 2; LIGGGHTS needs spare types for
/// its walls). The box is the particles' bounds padded by `pad` (m) on every side.
/// Positions are written with 17 significant digits, so they read back bit for bit.
/// The file is written atomically ([`carve_io::write_atomic`]): an error (disk full,
/// permission) names the file and leaves no partial file under its name.
pub fn write_data(
    path: &Path,
    particles: &Particles,
    types: usize,
    pad: f64,
) -> Result<(), carve_io::WriteError> {
    let n = particles.len();
    let (mut lo, mut hi) = (
        glam::DVec3::splat(f64::INFINITY),
        glam::DVec3::splat(f64::NEG_INFINITY),
    );
    for (x, r) in particles.position.iter().zip(&particles.radius) {
        lo = lo.min(*x - glam::DVec3::splat(*r));
        hi = hi.max(*x + glam::DVec3::splat(*r));
    }
    if n == 0 {
        (lo, hi) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
    }
    lo -= glam::DVec3::splat(pad);
    hi += glam::DVec3::splat(pad);
    let mut s = String::with_capacity(n * 120 + 512);
    let _ = writeln!(s, "LAMMPS data file written by carve-dem\n");
    let _ = writeln!(s, "{n} atoms\n{} atom types\n", types.max(2));
    let _ = writeln!(s, "{:.17e} {:.17e} xlo xhi", lo.x, hi.x);
    let _ = writeln!(s, "{:.17e} {:.17e} ylo yhi", lo.y, hi.y);
    let _ = writeln!(s, "{:.17e} {:.17e} zlo zhi\n", lo.z, hi.z);
    let _ = writeln!(s, "Atoms # sphere\n");
    for i in 0..n {
        let (x, r, m) = (
            particles.position[i],
            particles.radius[i],
            particles.mass[i],
        );
        let density = m / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
        let t = match particles.mobility[i] {
            Mobility::Free => 1,
            Mobility::Fixed => 2,
        };
        let _ = writeln!(
            s,
            "{} {t} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            2.0 * r,
            density,
            x.x,
            x.y,
            x.z
        );
    }
    let _ = writeln!(s, "\nVelocities\n");
    for i in 0..n {
        let (v, w) = (particles.velocity[i], particles.angular_velocity[i]);
        let _ = writeln!(
            s,
            "{} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z
        );
    }
    carve_io::write_atomic(path, s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ParticleSpec;
    use glam::DVec3;

    #[test]
    fn data_file_has_every_particle_and_reads_back_exactly() {
        let mut p = Particles::new();
        let a = DVec3::new(0.1, -0.2, 0.007_123_456_789_012_3);
        p.push(ParticleSpec::at_rest(a, 0.007, 1.1e-4, 0)).unwrap();
        let mut f = ParticleSpec::at_rest(DVec3::new(0.12, -0.2, -0.007), 0.007, 1.1e-4, 0);
        f.mobility = Mobility::Fixed;
        p.push(f).unwrap();
        let path = std::env::temp_dir().join(format!("carve-lammps-{}.data", std::process::id()));
        write_data(&path, &p, 3, 0.01).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("2 atoms") && text.contains("3 atom types"));
        let atoms: Vec<&str> = text
            .split("Atoms # sphere\n\n")
            .nth(1)
            .unwrap()
            .lines()
            .take(2)
            .collect();
        let cols: Vec<f64> = atoms[0].split(' ').map(|c| c.parse().unwrap()).collect();
        assert_eq!(cols[..2], [1.0, 1.0]);
        assert_eq!(cols[2], 0.014);
        // Density times the sphere's volume is the mass.
        let vol = 4.0 / 3.0 * std::f64::consts::PI * 0.007f64.powi(3);
        assert!((cols[3] * vol - 1.1e-4).abs() < 1e-18);
        assert_eq!([cols[4], cols[5], cols[6]], a.to_array());
        assert!(atoms[1].starts_with("2 2 "), "fixed particles are type 2");
        let _ = std::fs::remove_file(&path);
    }
}
