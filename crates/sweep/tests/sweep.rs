//! carve-sweep: point ids, resume, failures, the physics of a sidecut sweep, bad input.
//! Every sweep here runs the linear spring model for 0.85 s (about half a second a
//! point).

use std::path::{Path, PathBuf};

use carve_sweep::{plan, plan_file, run_local, Event, PointStatus, SweepError, SweepFile};

/// The repository's R600 board file.
fn r600() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/boards/r600.ron")
}

/// A scratch directory for one test, removed when the test passes (kept for a look
/// when it fails).
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn scratch(name: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("carve-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

/// A short R600 run on the linear spring model (past the 0.8 s mark), board by absolute
/// path; `extra` goes into the scenario.
fn base_scenario(board: &Path, extra: &str) -> String {
    format!(
        "// a test base\n(\n    board: {:?},\n    snow: LinearSpring(k_n_per_m3: 1.67e5, mu_b: 0.122),\n    \
         duration_s: 0.85,\n    time_step_s: 1e-4,\n    output_interval_s: 1e-2,\n{extra})\n",
        board.display().to_string()
    )
}

/// Writes `base.ron` and `sweep.ron` (axes as given) into `dir`; returns the sweep file.
fn write_sweep(dir: &Path, extra_base: &str, body: &str) -> PathBuf {
    std::fs::write(dir.join("base.ron"), base_scenario(&r600(), extra_base)).unwrap();
    let sweep = dir.join("sweep.ron");
    std::fs::write(&sweep, format!("(\n    base: \"base.ron\",\n{body})\n")).unwrap();
    sweep
}

fn quiet(_: Event) {}

#[test]
fn point_ids_are_stable_and_distinct() {
    let d = scratch("ids");
    let body =
        "    axes: [\n        (field: \"board.sidecut.Radius\", values: [0.6, 0.8]),\n        \
                (field: \"seed\", values: [0, 1]),\n    ],\n";
    let sweep = write_sweep(&d, "", body);
    let a = plan_file(&sweep, false).unwrap();
    let b = plan_file(&sweep, false).unwrap();
    assert_eq!(a.points.len(), 4);
    let ids: Vec<_> = a.points.iter().map(|p| p.id.clone()).collect();
    assert_eq!(
        ids,
        b.points.iter().map(|p| p.id.clone()).collect::<Vec<_>>()
    );
    let mut unique = ids.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), 4, "{ids:?}");
    assert!(ids.iter().all(|id| id.len() == 16));
    // Grid order: the last axis fastest.
    assert_eq!(a.points[1].values[1].to_string(), "1");
    assert_eq!(a.points[2].values[0].to_string(), "0.8");

    // The same content elsewhere (another folder, comments changed): the same ids.
    let e = scratch("ids-elsewhere");
    let text = std::fs::read_to_string(d.join("base.ron")).unwrap();
    std::fs::write(
        e.join("base.ron"),
        text.replace("// a test base", "// moved"),
    )
    .unwrap();
    std::fs::copy(&sweep, e.join("sweep.ron")).unwrap();
    let moved = plan_file(&e.join("sweep.ron"), false).unwrap();
    assert_eq!(
        ids,
        moved
            .points
            .iter()
            .map(|p| p.id.clone())
            .collect::<Vec<_>>()
    );

    // A different base scenario: different ids.
    write_sweep(&e, "    gravity_m_s2: 9.8,\n", body);
    let other = plan_file(&e.join("sweep.ron"), false).unwrap();
    for p in &other.points {
        assert!(!ids.contains(&p.id), "{} reused", p.id);
    }
    // The resolved files say what was set.
    assert!(
        a.points[2].board_ron.contains("Radius(0.8)"),
        "{}",
        a.points[2].board_ron
    );
    assert!(a.points[1].scenario_ron.contains("seed: 1"));
    assert!(a.points[1].scenario_ron.contains("board: \"board.ron\""));
}

#[test]
fn resume_skips_finished_points() {
    let d = scratch("resume");
    let sweep = write_sweep(
        &d,
        "",
        "    axes: [(field: \"slope.angle_deg\", values: [20.0, 23.0])],\n",
    );
    let plan = plan_file(&sweep, false).unwrap();
    let out = d.join("out");
    let first = run_local(&plan, &out, Some(2), &quiet).unwrap();
    assert_eq!((first.ran, first.skipped), (2, 0));
    let summary = out
        .join("points")
        .join(&plan.points[0].id)
        .join("summary.json");
    let before = std::fs::metadata(&summary).unwrap().modified().unwrap();
    let events = std::sync::Mutex::new(Vec::new());
    let record = |e: Event| events.lock().unwrap().push(e);
    let again = run_local(&plan, &out, Some(2), &record).unwrap();
    assert_eq!((again.ran, again.skipped), (0, 2));
    assert_eq!(
        events.lock().unwrap()[0],
        Event::Planned {
            points: 2,
            finished: 2,
            steps: 0
        }
    );
    assert_eq!(
        std::fs::metadata(&summary).unwrap().modified().unwrap(),
        before
    );
    let g = carve_sweep::gather(&out).unwrap();
    assert_eq!(g.finished, 2);
    assert!(g.plots.iter().all(|p| p.is_file()));
    assert_eq!(g.plots.len(), 2, "one PNG and one SVG for the one axis");
}

#[test]
fn failing_point_is_recorded_and_the_rest_finish() {
    let d = scratch("failing");
    // 5e-4 s is above the spring model's stable step (about 1.3e-4 s for R600): refused
    // when the run is prepared, not when the sweep is planned.
    let sweep = write_sweep(
        &d,
        "",
        "    axes: [(field: \"time_step_s\", values: [1e-4, 5e-4, 5e-5])],\n",
    );
    let plan = plan_file(&sweep, false).unwrap();
    let out = d.join("out");
    let outcome = run_local(&plan, &out, Some(2), &quiet).unwrap();
    assert_eq!(outcome.ran, 2);
    assert_eq!(outcome.failed.len(), 1);
    let (index, id, error) = &outcome.failed[0];
    assert_eq!(*index, 1);
    assert!(error.contains("stable limit"), "{error}");
    let recorded = std::fs::read_to_string(out.join("points").join(id).join("error.txt")).unwrap();
    assert!(recorded.contains("time_step_s"), "{recorded}");
    assert_eq!(
        PointStatus::of(&out, &plan.points[2].id),
        PointStatus::Finished
    );
    let g = carve_sweep::gather(&out).unwrap();
    assert_eq!((g.finished, g.failed.len()), (2, 1));
    let csv = std::fs::read_to_string(&g.csv).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 4);
    assert!(rows[2].contains(",failed,"), "{}", rows[2]);
    assert!(rows[1].contains(",ok,") && rows[3].contains(",ok,"));
    // A re-run tries the failed point again and skips the others.
    let again = run_local(&plan, &out, Some(2), &quiet).unwrap();
    assert_eq!((again.ran, again.skipped, again.failed.len()), (0, 2, 1));
}

#[test]
fn lateral_displacement_falls_as_the_sidecut_radius_grows() {
    let d = scratch("sidecut");
    let sweep = write_sweep(
        &d,
        "",
        "    axes: [(field: \"board.sidecut.Radius\", values: [0.5, 0.6, 0.8, 1.0, 1.2])],\n",
    );
    let plan = plan_file(&sweep, false).unwrap();
    let out = d.join("out");
    let outcome = run_local(&plan, &out, None, &quiet).unwrap();
    assert!(outcome.failed.is_empty(), "{:?}", outcome.failed);
    let g = carve_sweep::gather(&out).unwrap();
    let csv = std::fs::read_to_string(&g.csv).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "y_at_0_8_m").unwrap();
    let y: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap().parse::<f64>().unwrap().abs())
        .collect();
    assert_eq!(y.len(), 5);
    for w in y.windows(2) {
        assert!(
            w[1] < w[0],
            "|y| at 0.8 s should fall as the radius grows: {y:?}"
        );
    }
    // A tighter sidecut turns clearly more: R500 against R1200.
    assert!(y[0] > 1.5 * y[4], "{y:?}");
}

#[test]
fn board_files_structured_values_and_lists() {
    let d = scratch("boards");
    let boards = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/boards");
    let body = format!(
        "    combine: List,\n    axes: [\n        (field: \"board\", values: [{:?}, {:?}]),\n        \
         (field: \"start.velocity_m_s\", values: [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]),\n    ],\n",
        boards.join("r600.ron").display().to_string(),
        boards.join("r1000.ron").display().to_string()
    );
    let sweep = write_sweep(&d, "", &body);
    let plan = plan_file(&sweep, false).unwrap();
    assert_eq!(plan.points.len(), 2);
    assert!(plan.points[0].board_ron.contains("\"R600\""));
    assert!(plan.points[1].board_ron.contains("\"R1000\""));
    assert!(plan.points[1]
        .scenario_ron
        .contains("velocity_m_s: (0.5, 0.0, 0.0)"));
    assert_ne!(plan.points[0].id, plan.points[1].id);
}

#[test]
fn dem_fields_and_estimates() {
    let d = scratch("dem");
    std::fs::write(
        d.join("base.ron"),
        format!(
            "(board: {:?}, snow: Dem(bed: (particles: 2000)), duration_s: 1.2)\n",
            r600().display().to_string()
        ),
    )
    .unwrap();
    std::fs::write(
        d.join("sweep.ron"),
        "(base: \"base.ron\", axes: [(field: \"snow.Dem.bed.base\", values: [\
         {\"FrictionPlane\": {\"mu\": 0.5}}, {\"RoughParticles\": {\"mu\": 0.5}}])])",
    )
    .unwrap();
    let plan = plan_file(&d.join("sweep.ron"), false).unwrap();
    assert!(plan.points[1].scenario_ron.contains("RoughParticles"));
    assert_eq!(plan.points[0].particles, 2000);
    assert_eq!(plan.points[0].steps, 12_000);
    let dem = carve_sweep::slurm::estimate(&plan.points[0], 1);
    // The spring run of the same length: the shortest time asked for.
    let spring = write_sweep(&d, "", "    axes: [(field: \"seed\", values: [1])],\n");
    let spring = plan_file(&spring, false).unwrap();
    let est = carve_sweep::slurm::estimate(&spring.points[0], 1);
    assert_eq!(est.time_s, carve_sweep::slurm::MIN_TIME_S);
    assert!(dem.mem_mib > est.mem_mib);
    assert!(dem.time_s >= est.time_s);
}

/// Plans a sweep written inline (the base is the short spring run).
fn plan_text(name: &str, body: &str, force: bool) -> Result<carve_sweep::Plan, SweepError> {
    let d = scratch(name);
    let sweep = write_sweep(&d, "", body);
    plan_file(&sweep, force)
}

#[test]
fn bad_input_is_refused_with_file_line_and_field() {
    let e = plan_text(
        "bad-field",
        "    axes: [\n        (field: \"seed\", values: [0]),\n        \
         (field: \"slope.angel_deg\", values: [20.0]),\n    ],\n",
        false,
    )
    .unwrap_err();
    let m = e.to_string();
    assert!(matches!(e, SweepError::UnknownField { .. }), "{m}");
    assert!(m.contains("sweep.ron:5:"), "{m}");
    assert!(
        m.contains("`angel_deg`") && m.contains("`angle_deg`"),
        "{m}"
    );

    let e = plan_text(
        "bad-variant",
        "    axes: [(field: \"snow.Dem.bed.base\", values: [0.5])],\n",
        false,
    )
    .unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains("has no field `Dem`; it has `LinearSpring`"),
        "{m}"
    );

    let e = plan_text(
        "bad-board-field",
        "    axes: [(field: \"board.sidecut.Radiu\", values: [0.5])],\n",
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("the board's `sidecut` has no field `Radiu`; it has `Radius`"),
        "{e}"
    );

    let e = plan_text(
        "empty-axis",
        "    axes: [\n        (field: \"seed\", values: []),\n    ],\n",
        false,
    )
    .unwrap_err();
    assert!(
        matches!(e, SweepError::EmptyAxis { line: Some(4), .. }),
        "{e}"
    );
    assert!(e.to_string().contains("axis `seed` has no values"), "{e}");

    let e = plan_text("no-axes", "    axes: [],\n", false).unwrap_err();
    assert!(matches!(e, SweepError::NoAxes { .. }), "{e}");

    let e = plan_text(
        "bad-type",
        "    axes: [(field: \"slope.angle_deg\", values: [\"steep\"])],\n",
        false,
    )
    .unwrap_err();
    assert!(matches!(e, SweepError::BadValue { .. }), "{e}");
    assert!(
        e.to_string().contains("axis `slope.angle_deg` = steep"),
        "{e}"
    );

    let e = plan_text(
        "bad-range",
        "    axes: [(field: \"board.sidecut.Radius\", values: [0.6, 0.01])],\n",
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("axis `board.sidecut.Radius` = 0.01") && e.contains("sidecut"),
        "{e}"
    );

    let e = plan_text(
        "through-none",
        "    axes: [(field: \"effects.drag.cd_area_m2\", values: [0.01])],\n",
        false,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("`effects.drag` is None"), "{e}");

    let e = plan_text(
        "list-lengths",
        "    combine: List,\n    axes: [(field: \"seed\", values: [0, 1]), \
         (field: \"slope.angle_deg\", values: [20.0])],\n",
        false,
    )
    .unwrap_err();
    assert!(matches!(e, SweepError::ListLengths { .. }), "{e}");

    let e = plan_text(
        "duplicate",
        "    axes: [(field: \"seed\", values: [0]), (field: \"seed\", values: [1])],\n",
        false,
    )
    .unwrap_err();
    assert!(matches!(e, SweepError::DuplicateAxis { .. }), "{e}");

    let e = plan_text("parse", "    axis: [],\n", false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("sweep.ron:") && e.contains("axis"), "{e}");

    // 7 x 11 x 13 = 1001 points: over the limit without force, planned with it.
    let body = "    axes: [\n        (field: \"seed\", values: [0, 1, 2, 3, 4, 5, 6]),\n        \
                (field: \"slope.angle_deg\", values: [15.0, 16.0, 17.0, 18.0, 19.0, 20.0, 21.0, 22.0, 23.0, 24.0, 25.0]),\n        \
                (field: \"snow.LinearSpring.mu_b\", values: [0.10, 0.11, 0.12, 0.13, 0.14, 0.15, 0.16, 0.17, 0.18, 0.19, 0.20, 0.21, 0.22]),\n    ],\n";
    let e = plan_text("too-many", body, false).unwrap_err();
    assert!(
        matches!(
            e,
            SweepError::TooManyPoints {
                count: 1001,
                limit: 1000,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("--force"), "{e}");
    assert_eq!(
        plan_text("too-many-forced", body, true)
            .unwrap()
            .points
            .len(),
        1001
    );
}

#[test]
fn missing_base_names_the_file() {
    let d = scratch("missing-base");
    let file: SweepFile =
        ron::from_str("(base: \"nope.ron\", axes: [(field: \"seed\", values: [0])])").unwrap();
    let e = plan(&file, "", &d.join("sweep.ron"), false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("nope.ron") && e.contains("cannot read"), "{e}");
}

#[test]
fn the_job_array_script_asks_for_what_it_is_given() {
    let d = scratch("script");
    let sweep = write_sweep(
        &d,
        "",
        "    axes: [(field: \"seed\", values: [0, 1, 2, 3, 4])],\n",
    );
    let plan = plan_file(&sweep, false).unwrap();
    let out = d.join("out");
    carve_sweep::write_plan(&plan, &out).unwrap();
    let mut opts = carve_sweep::slurm::SlurmOptions {
        partition: Some("short".into()),
        time: Some("01:30:00".into()),
        mem: Some("2G".into()),
        cpus_per_task: 2,
        carve: PathBuf::from("/shared/bin/carve"),
        workdir: d.to_path_buf(),
    };
    let path = carve_sweep::slurm::write_script(&plan, &out, &[0, 2, 3], &opts).unwrap();
    let s = std::fs::read_to_string(&path).unwrap();
    for line in [
        "#SBATCH --array=0,2-3\n",
        "#SBATCH --partition=short\n",
        "#SBATCH --time=01:30:00\n",
        "#SBATCH --mem=2G\n",
        "#SBATCH --cpus-per-task=2\n",
        "exec '/shared/bin/carve' sweep-point '",
    ] {
        assert!(s.contains(line), "{line:?} not in\n{s}");
    }
    // Unless given, the estimates: spring runs ask for the shortest time.
    opts.partition = None;
    opts.time = None;
    opts.mem = None;
    let s = std::fs::read_to_string(
        carve_sweep::slurm::write_script(&plan, &out, &[0, 1, 2, 3, 4], &opts).unwrap(),
    )
    .unwrap();
    assert!(s.contains("#SBATCH --array=0-4\n"), "{s}");
    assert!(s.contains("#SBATCH --time=00:10:00\n"), "{s}");
    assert!(s.contains("#SBATCH --mem=257M\n"), "{s}");
    assert!(!s.contains("--partition"), "{s}");
}
