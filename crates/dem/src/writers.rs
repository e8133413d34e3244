//! Plain-text particle files for other tools: `x y z r` (one particle a line, what many
//! viewers and packing scripts read) and CSV with every per-particle field and a header.
//! Numbers are written in Rust's shortest round-trip form, so reading a file back gives
//! the same bits. Files are written through `carve_io::write_atomic` (a temporary name,
//! synced, then renamed), so a failed write never leaves a partial file.

use std::fmt::Write as _;
use std::path::Path;

use crate::particles::{Mobility, Particles};

/// The header of [`write_csv`]'s files, with the unit of every column.
pub const CSV_HEADER: &str = "index,x_m,y_m,z_m,radius_m,mass_kg,vx_m_s,vy_m_s,vz_m_s,\
wx_rad_s,wy_rad_s,wz_rad_s,fx_n,fy_n,fz_n,material,fixed";

/// Writes one line `x y z r` per particle (m), in index order.
pub fn write_xyzr(path: &Path, particles: &Particles) -> Result<(), carve_io::WriteError> {
    let mut s = String::with_capacity(particles.len() * 96);
    for (x, r) in particles.position.iter().zip(&particles.radius) {
        let _ = writeln!(s, "{} {} {} {}", x.x, x.y, x.z, r);
    }
    carve_io::write_atomic(path, s)
}

/// Writes a CSV file with [`CSV_HEADER`] and one row per particle, in index order:
/// position (m), radius (m), mass (kg), velocity (m/s), angular velocity (rad/s), the
/// last step's contact force (N; zero for fixed particles unless
/// `WorldConfig::fixed_forces`), material id, and 1 for a fixed particle.
pub fn write_csv(path: &Path, particles: &Particles) -> Result<(), carve_io::WriteError> {
    let p = particles;
    let mut s = String::with_capacity(p.len() * 320);
    let _ = writeln!(s, "{CSV_HEADER}");
    for i in 0..p.len() {
        let (x, v, w, f) = (
            p.position[i],
            p.velocity[i],
            p.angular_velocity[i],
            p.force[i],
        );
        let _ = writeln!(
            s,
            "{i},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            x.x,
            x.y,
            x.z,
            p.radius[i],
            p.mass[i],
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z,
            f.x,
            f.y,
            f.z,
            p.material[i],
            u8::from(p.mobility[i] == Mobility::Fixed)
        );
    }
    carve_io::write_atomic(path, s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ParticleSpec;
    use glam::DVec3;

    fn sample() -> Particles {
        let mut p = Particles::new();
        let mut a = ParticleSpec::at_rest(DVec3::new(0.1, -0.2, 1.0 / 3.0), 0.007, 1.1e-4, 0);
        a.velocity = DVec3::new(1e-17, -2.5, 3.0);
        p.push(a).unwrap();
        let mut b = ParticleSpec::at_rest(DVec3::new(-1e-9, 7e5, 0.0), 0.0065, 9e-5, 1);
        b.mobility = Mobility::Fixed;
        p.push(b).unwrap();
        p
    }

    fn numbers(line: &str, sep: char) -> Vec<f64> {
        line.split(sep).map(|t| t.parse().unwrap()).collect()
    }

    #[test]
    fn both_files_read_back_bit_for_bit() {
        let p = sample();
        let dir = std::env::temp_dir().join(format!("carve-writers-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (xyz, csv) = (dir.join("p.xyzr"), dir.join("p.csv"));
        write_xyzr(&xyz, &p).unwrap();
        write_csv(&csv, &p).unwrap();
        let xyz = std::fs::read_to_string(xyz).unwrap();
        let rows: Vec<Vec<f64>> = xyz.lines().map(|l| numbers(l, ' ')).collect();
        assert_eq!(rows.len(), 2);
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(DVec3::new(r[0], r[1], r[2]), p.position[i]);
            assert_eq!(r[3], p.radius[i]);
        }
        let csv = std::fs::read_to_string(csv).unwrap();
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some(CSV_HEADER));
        let rows: Vec<Vec<f64>> = lines.map(|l| numbers(l, ',')).collect();
        assert_eq!(rows.len(), 2);
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(r.len(), CSV_HEADER.split(',').count());
            assert_eq!(r[0], i as f64);
            assert_eq!(DVec3::new(r[1], r[2], r[3]), p.position[i]);
            assert_eq!((r[4], r[5]), (p.radius[i], p.mass[i]));
            assert_eq!(DVec3::new(r[6], r[7], r[8]), p.velocity[i]);
            assert_eq!(r[15], f64::from(p.material[i]));
            assert_eq!(r[16], if i == 1 { 1.0 } else { 0.0 });
        }
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_write_into_a_missing_folder_names_the_file() {
        let path = std::env::temp_dir()
            .join(format!("carve-writers-missing-{}", std::process::id()))
            .join("p.csv");
        let e = write_csv(&path, &sample()).unwrap_err().to_string();
        assert!(e.contains("p.csv"), "{e}");
        assert!(!path.exists());
    }
}
