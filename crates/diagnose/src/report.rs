//! The diagnosis written out: report.json, report.md, the before/after figure and the
//! refitted scenario (`docs/diagnosis.md`, "Outputs").

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use carve_plot::{Chart, Figure, LegendPos, Panel, Rgb};

use crate::catalogue::ModelKind;
use crate::channels::{Channel, Series};
use crate::data::Data;
use crate::error::DiagnoseError;
use crate::{Diagnosis, Verdict};

/// What report.md says when the sinkage is aligned at release
/// (`ObserveOptions::align_z`).
pub const ALIGN_Z_WORDS: &str = "Sinkage Z is measured from the board's height at rest \
    (`align_z`): the recordings' snow surface is not taken to be the base scenario's \
    z = 0, so the sinkage at rest is not compared, only its change after release.";

/// `value ± se` with as many decimals as the standard error's two leading digits need.
pub fn plus_minus(value: f64, se: f64) -> String {
    if !(se.is_finite() && se > 0.0) {
        return format!("{value:.4}");
    }
    if !value.is_finite() {
        return format!("{value}");
    }
    let decimals = (1 - se.log10().floor() as i32).clamp(0, 10) as usize;
    format!("{value:.decimals$} ± {se:.decimals$}")
}

/// report.md: the diagnosis in plain words.
pub fn markdown(d: &Diagnosis) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# carve diagnose: {} on {}\n", d.board, d.model);
    if d.synthetic {
        let _ = writeln!(
            s,
            "**The recordings are SYNTHETIC** (made by `carve synth`), not measured.\n"
        );
    }
    let _ = writeln!(
        s,
        "Scenario `{}` against the recordings in `{}`: {} trials ({}), {:.2} s compared, \
         channels {}. {} forward simulations.\n",
        d.scenario.display(),
        d.recordings.display(),
        d.trials.len(),
        d.trials.join(", "),
        d.duration_s,
        d.channels
            .iter()
            .map(|c| c.key())
            .collect::<Vec<_>>()
            .join(", "),
        d.simulations
    );
    if d.options.observe.align_z {
        let _ = writeln!(s, "{}\n", ALIGN_Z_WORDS);
    }
    if d.options.ensemble_runs > 1 {
        let _ = writeln!(
            s,
            "Every model run is the mean of {} runs from seeded draws of the trials' \
             release scatter (seed {:#x}), the same draws for every setting; the \
             sensitivities step each parameter by its whole typical size.\n",
            d.options.ensemble_runs, d.options.ensemble_seed
        );
    }
    let _ = writeln!(s, "## Verdict\n\n{}\n", d.verdict_text);
    if !d.located.is_empty() {
        let _ = writeln!(s, "## Where the base scenario leaves the recordings\n");
        let _ = writeln!(s, "{}\n", d.located_summary);
        let _ = writeln!(
            s,
            "| channel | leaves the 95% band at | gap at the end | largest gap | band half-width at the end | growth |"
        );
        let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- |");
        for l in &d.located {
            let (sc, u) = l.channel.display();
            let _ = writeln!(
                s,
                "| {} | {} | {:+.3} {u} | {:.3} {u} | {:.3} {u} | {} |",
                l.channel.label(),
                l.first_exit_s
                    .map(|t| format!("{t:.2} s"))
                    .unwrap_or_else(|| "never".into()),
                l.gap_end * sc,
                l.gap_max * sc,
                l.band_half_width_end * sc,
                l.growth_exponent
                    .map(|p| format!("t^{p:.1}"))
                    .unwrap_or_else(|| "-".into())
            );
        }
        s.push('\n');
    }
    if let Some(b) = &d.baseline {
        let _ = writeln!(s, "## Candidates, best first\n");
        let _ = writeln!(
            s,
            "Score: an information criterion on held-out trials, N·L + k·ln N (N = trials × \
             channels, L = mean held-out loss, k = parameters); lower is better. A held-out \
             loss of about 1 means the trials scatter about the simulation as much as about \
             their own mean. Base scenario: score {:.1}, held-out loss {:.3}, board-centre \
             RMSE {:.2} mm.\n",
            b.score,
            b.heldout_loss,
            b.rmse * 1e3
        );
        let _ = writeln!(
            s,
            "| rank | candidate | parameters (± s.e.: jackknife over trials, an ensemble's own noise added, × √max(1, held-out loss)) | score | held-out loss | p | removes | RMSE before → after | confounded with |"
        );
        let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
        for (i, c) in d.candidates.iter().enumerate() {
            let params: Vec<String> = c
                .parameters
                .iter()
                .map(|p| {
                    format!(
                        "{} = {} {}",
                        p.field,
                        plus_minus(p.value, p.value_se),
                        p.field_unit
                    )
                })
                .collect();
            let _ = writeln!(
                s,
                "| {} | {}{} | {} | {:.1} | {:.3} | {:.2e} | {:.0}% | {:.2} → {:.2} mm | {} |",
                i + 1,
                c.name(),
                match (&c.ruled_out, c.flags.is_empty(), c.significant) {
                    (Some(why), _, _) => format!(" (ruled out: {why})"),
                    (None, false, _) => format!(" (flagged: {})", c.flags.join("; ")),
                    (None, true, true) => " **(significant)**".to_string(),
                    (None, true, false) => String::new(),
                },
                params.join("; "),
                c.score,
                c.heldout_loss,
                c.p_value,
                c.improvement * 100.0,
                c.rmse_before * 1e3,
                c.rmse_after * 1e3,
                c.confounded_with
                    .iter()
                    .map(|e| e.key())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        s.push('\n');
    }
    if !d.attribution.is_empty() {
        let _ = writeln!(
            s,
            "## Sparse regression of the residual on the catalogue\n\n\
             The base scenario's residual regressed on every identifiable candidate's \
             sensitivity (sequentially thresholded least squares, threshold {:.0}% of the \
             residual): the terms kept are the regression's own attribution, before any \
             forward refit.\n",
            d.options.stlsq_threshold * 100.0
        );
        let _ = writeln!(
            s,
            "| effect | linearised change | share of residual | kept |"
        );
        let _ = writeln!(s, "| --- | --- | --- | --- |");
        for t in &d.attribution {
            let _ = writeln!(
                s,
                "| {} | {:+.4} | {:.2} | {} |",
                t.effect.key(),
                t.coefficient,
                t.share,
                if t.kept { "yes" } else { "no" }
            );
        }
        s.push('\n');
    }
    if !d.not_judged.is_empty() {
        let _ = writeln!(s, "## Not judged\n");
        for n in &d.not_judged {
            match n.effect {
                Some(e) => {
                    let _ = writeln!(s, "- **{}** ({}): {}", e.key(), e.label(), n.reason);
                }
                None => {
                    let _ = writeln!(s, "- {}", n.reason);
                }
            }
        }
        s.push('\n');
    }
    if !d.smoothness.is_empty() {
        let _ = writeln!(
            s,
            "## Are the candidates' runs smooth?\n\n\
             Nothing explained the mismatch, or the answer left a residual beyond the \
             trials' scatter, so each identifiable candidate was run once more, \
             on the other side of the base from its sensitivity's step (or at twice the step \
             at a bound). A smooth response lands near the sensitivity's straight line; a \
             departure above {} of the predicted change means the runs are chaotic at the \
             fit's step, and the fit cannot follow that candidate.\n\n\
             | candidate | step | second run at | departure | smooth |\n\
             | --- | ---: | ---: | ---: | --- |",
            crate::fit::SMOOTH_DEPARTURE
        );
        for m in &d.smoothness {
            let _ = writeln!(
                s,
                "| {} | {:+.4e} | {:+.4e} | {:.3} | {} |",
                m.effect.key(),
                m.step,
                m.second,
                m.departure,
                if m.smooth { "yes" } else { "no" }
            );
        }
        s.push('\n');
    }
    if !d.failed_runs.is_empty() {
        let _ = writeln!(
            s,
            "## Candidate runs that failed\n\n{} candidate setting(s) could not be run; the \
             fit treated them as infeasible:\n",
            d.failed_runs.len()
        );
        for f in d.failed_runs.iter().take(10) {
            let _ = writeln!(s, "- {f}");
        }
        s.push('\n');
    }
    let _ = writeln!(s, "## The catalogue\n");
    let _ = writeln!(s, "| effect | physics | signature | cannot move |");
    let _ = writeln!(s, "| --- | --- | --- | --- |");
    let model = if d.model == "dem" {
        ModelKind::Dem
    } else {
        ModelKind::Spring
    };
    for e in &crate::judged_effects(&d.options, model) {
        let cannot: Vec<&str> = e.cannot_move().iter().map(|c| c.label()).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            e.key(),
            e.physics(),
            e.signature(),
            if cannot.is_empty() {
                "– (a change of the motion reaches every channel)".to_string()
            } else {
                cannot.join(", ")
            }
        );
    }
    s.push('\n');
    if d.verdict == Verdict::MissingPhysics {
        let _ = writeln!(
            s,
            "The refitted scenario is `refitted.ron`: `carve run refitted.ron --out DIR` \
             reproduces the improved fit. `before_after.png` shows both against the \
             recordings."
        );
    }
    s
}

/// The before/after figure: the board-centre path, then each channel's gap to the
/// recordings' mean with the 95 % band, base scenario and refit.
pub fn figure(d: &Diagnosis) -> Option<Figure> {
    let data = d.data.as_ref()?;
    let base = d.baseline_run.as_ref()?;
    let after = d.found().map(|c| c.run.clone());
    let mut panels: Vec<Panel> = Vec::new();
    // The path, Y in mm against X in m.
    let path = |s: &Series| -> Vec<(f64, f64)> {
        let (x, y) = (s.channel(Channel::X), s.channel(Channel::Y));
        x.iter()
            .zip(y)
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|(a, b)| (*a, b * 1e3))
            .collect()
    };
    let mut c = Chart::new("board-centre path")
        .x_label("x from release (m)")
        .y_label("y from release (mm)");
    for (i, t) in data.trials.iter().enumerate() {
        c = c.layer(carve_plot::Layer::Line {
            name: if i == 0 {
                "trials".into()
            } else {
                String::new()
            },
            points: path(t),
            color: Rgb(200, 200, 200),
            width: 1,
            dashed: false,
        });
    }
    c = c.line("recordings' mean", path(&data.mean), Rgb::RED);
    c = c.line("base scenario", path(base), Rgb::BLUE);
    if let Some(a) = &after {
        c = c.dashed("refitted", path(a), Rgb::GREEN);
    }
    panels.push(c.legend(LegendPos::UpperLeft).into());
    for ch in data.active_channels() {
        panels.push(gap_chart(data, ch, base, after.as_deref()).into());
    }
    let n = panels.len();
    Some(
        Figure::grid(panels, if n > 4 { 3 } else { n.max(1) })
            .title(format!(
                "carve diagnose: {} on {}{}: simulation minus recordings' mean",
                d.board,
                d.model,
                if d.synthetic {
                    " (SYNTHETIC recordings)"
                } else {
                    ""
                }
            ))
            .panel_size(520, 400),
    )
}

fn gap_chart(data: &Data, ch: Channel, base: &Series, after: Option<&Series>) -> Chart {
    let ci = ch.index();
    let (sc, unit) = ch.display();
    let ks: Vec<usize> = (0..data.grid.len()).filter(|&k| data.mask[ci][k]).collect();
    let t: Vec<f64> = ks.iter().map(|&k| data.grid[k]).collect();
    let half: Vec<f64> = ks.iter().map(|&k| data.half_width(ch, k) * sc).collect();
    let gap = |s: &Series| -> Vec<(f64, f64)> {
        ks.iter()
            .filter(|&&k| s.values[ci][k].is_finite())
            .map(|&k| {
                (
                    data.grid[k],
                    (s.values[ci][k] - data.mean.values[ci][k]) * sc,
                )
            })
            .collect()
    };
    let mut c = Chart::new(ch.label())
        .x_label("t (s)")
        .y_label(format!("simulation - recordings ({unit})"))
        .band(
            "recordings' 95% CI",
            t.clone(),
            half.iter().map(|h| -h).collect(),
            half,
            Rgb::RED,
        )
        .line("base scenario", gap(base), Rgb::BLUE);
    if let Some(a) = after {
        c = c.dashed("refitted", gap(a), Rgb::GREEN);
    }
    c.legend(LegendPos::UpperLeft)
}

/// Writes report.json, report.md, before_after.png and .svg, and (when the verdict found
/// missing physics) refitted.ron into `out`; returns the files written.
pub fn write_outputs(d: &Diagnosis, out: &Path) -> Result<Vec<PathBuf>, DiagnoseError> {
    let err = |p: &Path, e: &dyn std::fmt::Display| DiagnoseError::Write {
        path: p.to_path_buf(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(out).map_err(|e| err(out, &e))?;
    let mut files = Vec::new();
    let mut write = |name: &str, text: String| -> Result<(), DiagnoseError> {
        let p = out.join(name);
        carve_io::write_atomic(&p, text).map_err(|e| err(&p, &e))?;
        files.push(p);
        Ok(())
    };
    let json = serde_json::to_string_pretty(d).map_err(|e| err(&out.join("report.json"), &e))?;
    write("report.json", json + "\n")?;
    write("report.md", markdown(d))?;
    if let Some(s) = &d.refitted {
        let text = ron::ser::to_string_pretty(s, ron::ser::PrettyConfig::default())
            .map_err(|e| err(&out.join("refitted.ron"), &e))?;
        write(
            "refitted.ron",
            format!(
                "// Written by carve diagnose: the base scenario {} with the missing physics it \
                 found switched on (report.md). `carve run` this file to reproduce the fit.\n{text}\n",
                d.scenario.display()
            ),
        )?;
    }
    if let Some(fig) = figure(d) {
        for ext in ["png", "svg"] {
            let p = out.join(format!("before_after.{ext}"));
            fig.save(&p).map_err(|e| err(&p, &e))?;
            files.push(p);
        }
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::plus_minus;

    #[test]
    fn plus_minus_keeps_two_digits_of_the_error() {
        assert_eq!(plus_minus(0.11283, 2.1e-5), "0.112830 ± 0.000021");
        assert_eq!(plus_minus(602.7414, 3.414), "602.7 ± 3.4");
        assert_eq!(plus_minus(0.02, f64::NAN), "0.0200");
    }
}
