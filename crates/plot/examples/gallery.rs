//! Writes one figure of each kind into a folder: `cargo run -p carve-plot --example
//! gallery -- DIR` (default `out/plot-gallery`).

use carve_plot::{Chart, ErrorPoint, Figure, HeatMap, LegendPos, Marker, Panel, Rgb};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/plot-gallery".into());
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir)?;
    let t: Vec<f64> = (0..=80).map(|i| i as f64 * 0.01).collect();
    let x: Vec<f64> = t.iter().map(|t| 0.5 * 9.81 * 0.3 * t * t).collect();
    let y: Vec<f64> = t.iter().map(|t| 40.0 * t * t).collect();
    let traj = Chart::new("trajectory (Figure 9 style)")
        .x_label("y across the slope (mm)")
        .y_label("x down the fall line (m)")
        .layer(carve_plot::Layer::Band {
            name: "test 95% CI".into(),
            x: x.clone(),
            lo: y.iter().map(|y| y - 3.0).collect(),
            hi: y.iter().map(|y| y + 3.0).collect(),
            color: Rgb::GREY,
            opacity: 0.3,
            vertical: true,
        })
        .line(
            "test mean",
            y.iter().zip(&x).map(|(a, b)| (*a, *b)).collect(),
            Rgb::BLACK,
        )
        .dashed(
            "model",
            y.iter().zip(&x).map(|(a, b)| (0.8 * a, *b)).collect(),
            Rgb::BLUE,
        )
        .rect("0.8 s CI rectangle", (22.0, 0.9), (28.0, 0.98), Rgb::GREEN);
    let posture = Chart::new("max edge angle (Figure 10 style)")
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
                    lo: 2.4,
                    hi: 3.6,
                },
                ErrorPoint {
                    x: 1.0,
                    y: 2.0,
                    lo: 1.6,
                    hi: 2.4,
                },
                ErrorPoint {
                    x: 2.0,
                    y: 1.0,
                    lo: 0.7,
                    hi: 1.3,
                },
            ],
            Rgb::BLACK,
        )
        .scatter(
            "model",
            vec![(0.15, 2.7), (1.15, 1.9), (2.15, 0.8)],
            Rgb::RED,
            Marker::Triangle,
        );
    let (nx, ny) = (120, 60);
    let values = (0..nx * ny)
        .map(|k| {
            let (i, j) = ((k % nx) as f64 / nx as f64, (k / nx) as f64 / ny as f64);
            (-((j - 0.5 - 0.1 * i) / 0.08).powi(2)).exp() * 2.0
        })
        .collect();
    let heat = HeatMap::new("groove depth", (0.0, 2.4), (-0.6, 0.6), nx, ny, values)
        .value_label("depth (mm)")
        .polyline(
            "board centre",
            (0..=24)
                .map(|i| (i as f64 * 0.1, 0.012 * i as f64))
                .collect(),
            Rgb::RED,
        );
    let fig = Figure::grid(vec![traj.into(), posture.into(), Panel::HeatMap(heat)], 3)
        .title("carve-plot gallery");
    for ext in ["png", "svg"] {
        let p = dir.join(format!("gallery.{ext}"));
        fig.save(&p)?;
        println!("wrote {}", p.display());
    }
    Ok(())
}
