//! `carve run --vtk-every S`: the ParaView series parses back (a minimal reader of the
//! `.pvd` collection and of `.vtp` files with raw appended arrays), holds the frames'
//! times, the bed's particle count and the board's mesh, and the run with the series is
//! bit for bit the run without it (and on one thread as on two).

mod common;

use common::{root, shipped_copy, temp};

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn carve() -> Command {
    Command::new(env!("CARGO_BIN_EXE_carve"))
}

/// The attributes of every element named `tag` in `xml`, in order.
fn elements(xml: &str, tag: &str) -> Vec<HashMap<String, String>> {
    let open = format!("<{tag} ");
    xml.split(&open)
        .skip(1)
        .map(|rest| {
            let body = &rest[..rest.find('>').unwrap()];
            let mut attrs = HashMap::new();
            let mut s = body;
            while let Some(eq) = s.find("=\"") {
                let key = s[..eq].trim().to_string();
                let after = &s[eq + 2..];
                let end = after.find('"').unwrap();
                attrs.insert(key, after[..end].replace("&amp;", "&"));
                s = &after[end + 1..];
            }
            attrs
        })
        .collect()
}

/// A `.vtp` file read back: the piece's attributes and each named array's raw bytes.
struct Vtp {
    piece: HashMap<String, String>,
    arrays: HashMap<String, (String, usize, Vec<u8>)>,
}

fn read_vtp(path: &Path) -> Vtp {
    let file = std::fs::read(path).unwrap();
    let marker = b"<AppendedData encoding=\"raw\">";
    let at = file
        .windows(marker.len())
        .position(|w| w == marker)
        .expect("an appended raw block");
    let head = std::str::from_utf8(&file[..at]).unwrap();
    assert!(head.contains("type=\"PolyData\"") && head.contains("header_type=\"UInt64\""));
    let underscore = at + file[at..].iter().position(|&b| b == b'_').unwrap();
    let data = &file[underscore + 1..];
    let piece = elements(head, "Piece").remove(0);
    let mut arrays = HashMap::new();
    for a in elements(head, "DataArray") {
        assert_eq!(a["format"], "appended");
        let off: usize = a["offset"].parse().unwrap();
        let len = u64::from_le_bytes(data[off..off + 8].try_into().unwrap()) as usize;
        let comps: usize = a["NumberOfComponents"].parse().unwrap();
        arrays.insert(
            a["Name"].clone(),
            (
                a["type"].clone(),
                comps,
                data[off + 8..off + 8 + len].to_vec(),
            ),
        );
    }
    Vtp { piece, arrays }
}

fn f64s(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

/// The frames of a `.pvd` collection: (time, file).
fn read_pvd(path: &Path) -> Vec<(f64, String)> {
    let xml = std::fs::read_to_string(path).unwrap();
    assert!(xml.contains("type=\"Collection\""));
    elements(&xml, "DataSet")
        .into_iter()
        .map(|d| (d["timestep"].parse().unwrap(), d["file"].clone()))
        .collect()
}

/// The reduced DEM bed of validate --quick (its settled bed is cached under the data
/// root's .carve/beds), run for 20 ms.
fn short_dem(dir: &Path) -> PathBuf {
    shipped_copy(dir, "r600-dem-quick.ron", "0.85", "0.02", "short-dem.ron")
}

#[test]
fn dem_series_parses_back_and_leaves_the_run_unchanged() {
    let dir = temp("dem");
    let scenario = short_dem(&dir);
    let with = dir.join("with");
    let o = carve()
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&with)
        .args(["--vtk-every", "0.005", "--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let without = dir.join("without");
    let o = carve()
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&without)
        .args(["--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let one_thread = dir.join("one-thread");
    let o = carve()
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&one_thread)
        .args(["--threads", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = |d: &Path| std::fs::read(d.join("timeseries.csv")).unwrap();
    assert!(csv(&with) == csv(&without), "the series changed the run");
    assert!(
        csv(&without) == csv(&one_thread),
        "the run depends on --threads"
    );
    assert!(!without.join("particles.pvd").exists());

    // Frames at 0, 5, 10, 15 ms and, when the run loop's last step starts at 20 ms (its
    // step count is rounded up), 20 ms.
    let particles = read_pvd(&with.join("particles.pvd"));
    let board = read_pvd(&with.join("board.pvd"));
    let times: Vec<f64> = particles.iter().map(|f| f.0).collect();
    assert!((4..=5).contains(&times.len()), "{times:?}");
    for (k, t) in times.iter().enumerate() {
        assert!((t - 0.005 * k as f64).abs() < 1e-12, "frame {k} at {t}");
    }
    assert_eq!(board.iter().map(|f| f.0).collect::<Vec<_>>(), times);

    let sc = carve_scenario::load(&scenario).unwrap();
    let carve_scenario::SnowModel::Dem { bed, .. } = &sc.snow else {
        panic!("a DEM scenario");
    };
    // The frames hold the bed's particles; the fixed base is written once.
    let n = bed.particles;
    let base = read_vtp(&with.join("vtk/base.vtp"));
    assert_eq!(
        base.piece["NumberOfPoints"],
        (carve_bed::total_particles(bed, &sc.slope.geometry()) - n).to_string()
    );
    let first = read_vtp(&with.join(&particles[0].1));
    let last = read_vtp(&with.join(&particles[3].1));
    for f in [&first, &last, &base] {
        let n: usize = f.piece["NumberOfPoints"].parse().unwrap();
        assert_eq!(f.piece["NumberOfPoints"], n.to_string());
        assert_eq!(f.piece["NumberOfVerts"], n.to_string());
        for (name, ty, comps) in [
            ("velocity", "Float64", 3),
            ("force", "Float64", 3),
            ("displacement", "Float64", 3),
            ("awake", "UInt8", 1),
            ("radius", "Float64", 1),
            ("id", "UInt32", 1),
            ("Points", "Float64", 3),
        ] {
            let (t, c, bytes) = &f.arrays[name];
            assert_eq!((t.as_str(), *c), (ty, comps), "{name}");
            let width = match ty {
                "UInt8" => 1,
                "UInt32" => 4,
                _ => 8,
            };
            assert_eq!(
                bytes.len(),
                n * comps * width,
                "{name} holds one value per point"
            );
        }
    }
    // Values round-trip: the bed's radius exactly, the start's displacement is zero, the
    // points move by the displacement between frames.
    assert_eq!(first.piece["NumberOfPoints"], n.to_string());
    let radius = f64s(&first.arrays["radius"].2);
    assert!(
        radius.iter().all(|&r| r == bed.radius_m),
        "the bed's radius"
    );
    assert!(f64s(&first.arrays["displacement"].2)
        .iter()
        .all(|&d| d == 0.0));
    let (p0, p3) = (
        f64s(&first.arrays["Points"].2),
        f64s(&last.arrays["Points"].2),
    );
    let d3 = f64s(&last.arrays["displacement"].2);
    for i in 0..p0.len() {
        assert!((p3[i] - p0[i] - d3[i]).abs() < 1e-12, "point component {i}");
    }
    assert!(
        d3.iter().any(|&d| d != 0.0),
        "the board moved some particles"
    );
    assert!(last.arrays["awake"].2.iter().all(|&a| a <= 1));
    assert!(f64s(&last.arrays["force"].2).iter().any(|&f| f != 0.0));

    // The board: the mesh's triangles as polygons, at the pose of its run.
    let b0 = read_vtp(&with.join(&board[0].1));
    let mesh = carve_board::Board::from_file(&root().join("scenarios/boards/r600.ron")).unwrap();
    assert_eq!(
        b0.piece["NumberOfPolys"],
        mesh.mesh.triangles.len().to_string()
    );
    assert_eq!(
        b0.piece["NumberOfPoints"],
        mesh.mesh.vertices.len().to_string()
    );
    let offsets = &b0.arrays["offsets"].2;
    assert_eq!(offsets.len(), 8 * mesh.mesh.triangles.len());
    let csv = std::fs::read_to_string(with.join("timeseries.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<f64> = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap_or(f64::NAN))
        .collect();
    let col = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
    let pts = f64s(&b0.arrays["Points"].2);
    let lowest_x = pts.chunks(3).map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let highest_x = pts
        .chunks(3)
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let x = col("x_m");
    assert!(
        lowest_x < x && x < highest_x,
        "the board spans its centre x = {x}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn spring_series_has_the_board_only() {
    let dir = temp("spring");
    let out = dir.join("out");
    let o = carve()
        .arg("run")
        .arg(root().join("scenarios/paper/r600-spring.ron"))
        .arg("--out")
        .arg(&out)
        .args(["--vtk-every", "0.25"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let frames = read_pvd(&out.join("board.pvd"));
    let times: Vec<f64> = frames.iter().map(|f| f.0).collect();
    assert_eq!(times.len(), 5, "0 to 1.0 s of a 1.2 s run: {times:?}");
    assert!((times[4] - 1.0).abs() < 1e-12);
    assert!(!out.join("particles.pvd").exists());
    for (_, f) in &frames {
        assert!(out.join(f).is_file(), "{f}");
    }
    let o = carve()
        .arg("run")
        .arg(root().join("scenarios/paper/r600-spring.ron"))
        .arg("--out")
        .arg(dir.join("bad"))
        .args(["--vtk-every", "0"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("positive number of seconds"));
    let _ = std::fs::remove_dir_all(&dir);
}
