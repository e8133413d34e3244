//! The figures are written as valid PNG and SVG files.

use carve_plot::{Chart, ErrorPoint, Figure, HeatMap, LegendPos, Marker, Panel, PlotError, Rgb};

fn out_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("carve-plot-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sample_chart() -> Chart {
    let xs: Vec<f64> = (0..50).map(|i| i as f64 * 0.02).collect();
    let mean: Vec<(f64, f64)> = xs.iter().map(|&x| (x, 10.0 * x * x)).collect();
    Chart::new("R600 trajectory")
        .x_label("y displacement (mm)")
        .y_label("x down the fall line (m)")
        .band(
            "test 95% CI",
            xs.clone(),
            xs.iter().map(|x| 10.0 * x * x - 0.5).collect(),
            xs.iter().map(|x| 10.0 * x * x + 0.5).collect(),
            Rgb::GREY,
        )
        .line("test mean", mean, Rgb::BLACK)
        .dashed(
            "linear spring",
            xs.iter().map(|&x| (x, 9.0 * x * x)).collect(),
            Rgb::BLUE,
        )
        .scatter(
            "DEM",
            vec![(0.5, 2.5), (f64::NAN, 1.0)],
            Rgb::RED,
            Marker::Triangle,
        )
        .rect("0.8 s rectangle", (0.4, 2.0), (0.6, 3.0), Rgb::GREEN)
}

fn figure10() -> Chart {
    Chart::new("Maximum edge angle")
        .x_label("board")
        .y_label("max |edge angle| (deg)")
        .x_range(-0.5, 2.5)
        .x_ticks(vec![
            (0.0, "R600".into()),
            (1.0, "R1000".into()),
            (2.0, "Rst".into()),
        ])
        .legend(LegendPos::UpperRight)
        .error_bars(
            "test mean ± 95% CI",
            vec![
                ErrorPoint {
                    x: 0.0,
                    y: 3.0,
                    lo: 2.5,
                    hi: 3.5,
                },
                ErrorPoint {
                    x: 1.0,
                    y: 2.0,
                    lo: 1.5,
                    hi: 2.5,
                },
                ErrorPoint {
                    x: 2.0,
                    y: 1.0,
                    lo: f64::NAN,
                    hi: 1.5,
                },
            ],
            Rgb::BLACK,
        )
        .scatter(
            "spring",
            vec![(0.1, 0.7), (1.1, 0.5), (2.1, 0.2)],
            Rgb::BLUE,
            Marker::Square,
        )
}

fn heat() -> HeatMap {
    let (nx, ny) = (40, 20);
    let values = (0..nx * ny)
        .map(|k| {
            let (i, j) = ((k % nx) as f64, (k / nx) as f64);
            (-((j - 10.0) / 3.0).powi(2)).exp() * i / 40.0
        })
        .collect();
    HeatMap::new("groove depth", (0.0, 2.0), (-0.5, 0.5), nx, ny, values)
        .value_label("depth (mm)")
        .polyline(
            "board path",
            vec![(0.0, 0.0), (1.0, 0.05), (2.0, 0.2)],
            Rgb::RED,
        )
}

fn check_png(path: &std::path::Path) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG magic bytes");
    assert!(
        bytes.len() > 5_000,
        "PNG of {} bytes is too small",
        bytes.len()
    );
}

#[test]
fn chart_png_and_svg() {
    let d = out_dir("chart");
    let fig = Figure::grid(vec![sample_chart().into(), figure10().into()], 2).title("Figure");
    fig.save(&d.join("a.png")).unwrap();
    fig.save(&d.join("a.svg")).unwrap();
    check_png(&d.join("a.png"));
    let mut names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["a.png", "a.svg"], "no temporary file is left");
    let svg = std::fs::read_to_string(d.join("a.svg")).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(100)]);
    for text in [
        "y displacement (mm)",
        "max |edge angle| (deg)",
        "R1000",
        "linear spring",
    ] {
        assert!(svg.contains(text), "SVG lacks `{text}`");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn heat_map_png_and_svg() {
    let d = out_dir("heat");
    let fig = Figure::single(Panel::HeatMap(heat()));
    fig.save(&d.join("h.png")).unwrap();
    check_png(&d.join("h.png"));
    let svg = fig.to_svg_string().unwrap();
    assert!(svg.contains("depth (mm)") && svg.contains("x (m)") && svg.contains("board path"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let d = out_dir("bad");
    let fig = Figure::single(sample_chart());
    assert!(matches!(
        fig.save(&d.join("a.jpg")),
        Err(PlotError::Format(_))
    ));
    let empty = Figure::grid(vec![], 2);
    assert!(matches!(
        empty.save(&d.join("a.png")),
        Err(PlotError::Empty(_))
    ));
    let bad_band = Chart::new("x").band("b", vec![0.0, 1.0], vec![0.0], vec![1.0, 2.0], Rgb::GREY);
    assert!(matches!(
        Figure::single(bad_band).to_svg_string(),
        Err(PlotError::Data { .. })
    ));
    let bad_heat = HeatMap::new("h", (0.0, 1.0), (0.0, 1.0), 3, 3, vec![0.0; 8]);
    assert!(Figure::single(Panel::HeatMap(bad_heat))
        .to_svg_string()
        .is_err());
    // Nothing finite: still renders empty axes.
    let nan = Chart::new("nan")
        .line("l", vec![(f64::NAN, 1.0)], Rgb::BLUE)
        .x_range(f64::NAN, 1.0);
    Figure::single(nan).to_svg_string().unwrap();
    // An unwritable path is a write error that names the file.
    let r = Figure::single(sample_chart()).save(&d.join("missing-dir").join("a.png"));
    match r {
        Err(PlotError::Write(e)) => assert!(e.path.ends_with("missing-dir/a.png"), "{e}"),
        other => panic!("{other:?}"),
    }
    // A figure that fails while drawing leaves no file, whole or partial, and no
    // temporary file: the image is written under a temporary name and renamed at the end.
    let bad_band = Chart::new("x").band("b", vec![0.0, 1.0], vec![0.0], vec![1.0, 2.0], Rgb::GREY);
    for name in ["b.png", "b.svg"] {
        let r = Figure::single(bad_band.clone()).save(&d.join(name));
        assert!(matches!(r, Err(PlotError::Data { .. })), "{r:?}");
    }
    assert_eq!(
        std::fs::read_dir(&d).unwrap().count(),
        0,
        "nothing left in {}",
        d.display()
    );
    let _ = std::fs::remove_dir_all(&d);
}
