//! `carve board` end to end: files written, contents sane, no overwrite without --force.

use std::path::{Path, PathBuf};
use std::process::Command;

fn carve() -> Command {
    Command::new(env!("CARGO_BIN_EXE_carve"))
}

fn boards() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/boards")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("carve-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn writes_stl_svg_and_mass_json() {
    for (file, total_kg, cog) in [
        ("r600.ron", 0.573, [0.0002, 0.011, 0.019]),
        ("rst.ron", 0.757, [-0.0011, 0.0081, 0.016]),
    ] {
        let out = scratch(file);
        let o = carve()
            .arg("board")
            .arg(boards().join(file))
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("mass.json")).unwrap()).unwrap();
        for key in [
            "mass_kg",
            "cog_m",
            "inertia_kg_m2",
            "sidecut_depth_m",
            "waist_width_m",
            "base_area_m2",
        ] {
            assert!(json.get(key).is_some(), "mass.json lacks {key}");
        }
        assert!((json["mass_kg"].as_f64().unwrap() - total_kg).abs() < 1e-9);
        for (k, c) in cog.iter().enumerate() {
            assert!((json["cog_m"][k].as_f64().unwrap() - c).abs() < 1e-9);
        }
        let inertia = json["inertia_kg_m2"].as_array().unwrap();
        assert_eq!(inertia.len(), 3);
        assert!(inertia.iter().all(|r| r.as_array().unwrap().len() == 3));

        // Binary STL: 80-byte header, count, 50 bytes per triangle.
        let stl = std::fs::read(out.join("board.stl")).unwrap();
        let n = u32::from_le_bytes(stl[80..84].try_into().unwrap()) as usize;
        assert_eq!(n, json["triangles"].as_u64().unwrap() as usize);
        assert_eq!(stl.len(), 84 + 50 * n);
        // Every coordinate finite and within the board's half-metre size.
        for t in 0..n {
            for c in 0..12 {
                let o = 84 + 50 * t + 4 * c;
                let v = f32::from_le_bytes(stl[o..o + 4].try_into().unwrap());
                assert!(v.is_finite() && v.abs() <= 1.0);
            }
        }

        let svg = std::fs::read_to_string(out.join("outline.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("effective edge 400.0"));
        assert!(svg.contains("width 133.0"));
        assert!(svg.contains("waist "));
        assert!(svg.contains("nose kick 15°"));
        assert_eq!(svg.matches("<polygon").count(), 2, "top and side views");
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
fn refuses_a_non_empty_directory_without_force() {
    let out = scratch("force");
    let run = |force: bool| {
        let mut c = carve();
        c.arg("board")
            .arg(boards().join("r1000.ron"))
            .arg("--out")
            .arg(&out);
        if force {
            c.arg("--force");
        }
        c.output().unwrap()
    };
    assert!(run(false).status.success());
    let stamp = std::fs::metadata(out.join("mass.json")).unwrap().len();
    let o = run(false);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("not empty") && err.contains("--force"),
        "{err}"
    );
    assert!(run(true).status.success());
    assert_eq!(
        std::fs::metadata(out.join("mass.json")).unwrap().len(),
        stamp
    );
    // An existing but empty directory is fine.
    let empty = scratch("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = carve()
        .arg("board")
        .arg(boards().join("rst.ron"))
        .arg("--out")
        .arg(&empty)
        .output()
        .unwrap();
    assert!(o.status.success());
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&empty);
}

#[test]
fn a_bad_board_file_is_reported_and_writes_nothing() {
    let dir = scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(boards().join("r600.ron"))
        .unwrap()
        .replace("sidecut: Radius(0.6)", "sidecut: Radius(0.3)");
    let bad = dir.join("bad.ron");
    std::fs::write(&bad, text).unwrap();
    let out = dir.join("out");
    let o = carve()
        .arg("board")
        .arg(&bad)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("{}:10:", bad.display())), "{err}");
    assert!(
        err.contains("`sidecut`") && err.contains("valid range"),
        "{err}"
    );
    assert!(!out.exists(), "a failed run created the output directory");
    let _ = std::fs::remove_dir_all(&dir);
}
