//! The shipped across-models case (`cargo xtask diagnose --case dem-made`,
//! `docs/diagnosis.md`, "Across models"): the three boards' linear spring scenarios,
//! held level at the start (`scenarios/across-models/`), against the sets `carve synth` made on the carving DEM bed
//! (`scenarios/recordings/dem-made`, each trial on its own pour). The whole diagnosis
//! takes 219 runs (about 4 minutes in release); this test checks its cheap parts
//! against the documented numbers: the sets are what the docs say they are (each
//! trial's bed recorded), where each base scenario leaves
//! its set (one run per board, sinkage aligned and not), and that the plastic term,
//! judged alone, is not significant (the evidence does not pick it). The
//! verdict over the whole catalogue (a speed-dependent friction shared by the boards,
//! significant held out by trial and by board) is what `cargo xtask diagnose --case
//! dem-made` prints; it is not re-run here.

mod common;

use carve_diagnose::{BoardCase, Channel, Effect, Options, Verdict};
use common::root;

const BOARDS: [(&str, &str); 3] = [("r600", "R600"), ("r1000", "R1000"), ("rst", "Rst")];

fn cases() -> Vec<BoardCase> {
    BOARDS
        .iter()
        .map(|(key, _)| BoardCase {
            scenario: root().join(format!("scenarios/across-models/{key}-spring-level.ron")),
            recordings: root().join(format!("scenarios/recordings/dem-made/{key}")),
        })
        .collect()
}

fn options(cases: &[BoardCase], align_z: bool) -> Options {
    let mut opts = Options::new(&cases[0].scenario, &cases[0].recordings);
    opts.observe.align_z = align_z;
    opts
}

/// Relative agreement with a documented number (printed to 3 decimals).
fn near(got: f64, documented: f64, what: &str) {
    assert!(
        (got - documented).abs() <= 1e-3 * documented.abs().max(1.0),
        "{what}: {got} against the documented {documented}"
    );
}

#[test]
fn the_sets_are_dem_made_synthetic_five_trial_sets() {
    for (key, name) in BOARDS {
        let set =
            carve_harness::read_set(&root().join(format!("scenarios/recordings/dem-made/{key}")))
                .expect("shipped set");
        assert_eq!(set.meta.board, name);
        assert_eq!(set.meta.kind, carve_harness::Kind::Synthetic);
        assert_eq!(set.trials.len(), 5, "{key}");
        let prov = set.meta.synthetic.as_ref().expect("provenance");
        assert_eq!(prov.model, "dem", "{key}");
        assert_eq!(
            prov.truth_scenario,
            format!("scenarios/truth/{key}-dem-truth.ron")
        );
        assert_eq!(prov.draws.len(), 5);
        // Trial k rode the pour of seed k: the five pours of the bed study, for every board.
        let beds: Vec<Option<u64>> = prov
            .draws
            .iter()
            .map(|d| carve_harness::synth::Draw::from_json(d).unwrap().bed_seed)
            .collect();
        assert_eq!(beds, (1..=5).map(Some).collect::<Vec<_>>(), "{key}");
    }
}

#[test]
fn where_the_spring_model_leaves_the_dem_made_sets() {
    let t0 = std::time::Instant::now();
    let cases = cases();

    // The datum: the spring board sits some 28 mm deeper than the DEM board from
    // release on, the height of the bed's settled top above the spring model's z = 0.
    let raw = carve_diagnose::locate_boards(&cases, &options(&cases, false)).expect("locate");
    for b in &raw {
        let z = b.located.iter().find(|l| l.channel == Channel::Z).unwrap();
        eprintln!(
            "{}: Z gap at the end {:.3} mm, base held-out loss {:.3}",
            b.name,
            z.gap_end * 1e3,
            b.baseline_loss
        );
    }
    for (b, (gap_mm, loss)) in
        raw.iter()
            .zip([(-27.813, 86.994), (-28.723, 93.835), (-27.511, 153.863)])
    {
        let z = b.located.iter().find(|l| l.channel == Channel::Z).unwrap();
        near(
            z.gap_end * 1e3,
            gap_mm,
            &format!("{} Z gap at the end, mm", b.name),
        );
        assert_eq!(z.first_exit_s, Some(0.0), "{}", b.name);
        near(
            b.baseline_loss,
            loss,
            &format!("{} base held-out loss", b.name),
        );
    }

    // Sinkage aligned at rest (the shipped case): every board's spring run is ahead and
    // faster; its Y stays inside the DEM trials' band (band RMS under 1), a few
    // centimetres to -Y for R600 and R1000 and millimetres to +Y for Rst at the end:
    // each trial rides its own pour, so the packing's push is trial scatter, not a mean
    // gap. Held level at the start as the DEM board is, its edge angle is inside too.
    let aligned = carve_diagnose::locate_boards(&cases, &options(&cases, true)).expect("locate");
    let documented = [
        // (base held-out loss, Y, X and Z gap at the end mm, band RMS of y and edge)
        (2.272, -35.738, 169.700, -2.036, 0.399, 0.560),
        (2.279, -17.181, 141.912, -3.292, 0.248, 0.450),
        (1.722, 7.203, 85.751, -1.271, 0.162, 0.383),
    ];
    for (b, (loss, y_mm, x_mm, z_mm, y_rms, edge_rms)) in aligned.iter().zip(documented) {
        near(
            b.baseline_loss,
            loss,
            &format!("{} aligned base loss", b.name),
        );
        let gap = |c: Channel| b.located.iter().find(|l| l.channel == c).unwrap();
        near(
            gap(Channel::Y).gap_end * 1e3,
            y_mm,
            &format!("{} Y gap", b.name),
        );
        near(
            gap(Channel::X).gap_end * 1e3,
            x_mm,
            &format!("{} X gap", b.name),
        );
        // Aligned, what is left of Z is the sinkage after release: millimetres.
        near(
            gap(Channel::Z).gap_end * 1e3,
            z_mm,
            &format!("{} Z gap", b.name),
        );
        assert!(gap(Channel::Speed).gap_end > 0.0, "{}", b.name);
        let rms = |k: &str| b.baseline_band_rms[k];
        assert!(
            (rms("y") - y_rms).abs() < 0.005,
            "{} y {}",
            b.name,
            rms("y")
        );
        assert!(
            (rms("edge") - edge_rms).abs() < 0.005,
            "{} edge {}",
            b.name,
            rms("edge")
        );
    }
    eprintln!("located in {:.1} s", t0.elapsed().as_secs_f64());
}

#[test]
fn the_plastic_term_alone_explains_nothing_significant() {
    // A groove in the spring snow (plastic sinkage) would turn the spring boards further
    // to +Y, as the DEM boards turn, but it also tilts them steadily onto the loaded
    // edge, which the DEM boards do not do: over the three boards the fit finds a small
    // softness that lowers the held-out loss by about 1 % and is not significant
    // (docs/diagnosis.md, "Across models").
    let t0 = std::time::Instant::now();
    let cases = cases();
    let mut opts = options(&cases, true);
    opts.effects = vec![Effect::Plastic];
    let d = carve_diagnose::diagnose_boards(&cases, &opts, &mut |l| eprintln!("{l}"))
        .expect("diagnose");
    assert_eq!(d.verdict, Verdict::Unexplained, "{}", d.verdict_text);
    near(d.baseline_loss, 2.091, "pooled base held-out loss");
    let c = d
        .candidates
        .iter()
        .find(|c| c.name == "plastic")
        .expect("plastic judged");
    near(c.parameters[0].change * 1e3, 1.136, "softness, 1/kPa");
    assert!(!c.significant);
    near(c.heldout_loss, 2.064, "plastic held-out loss");
    eprintln!(
        "plastic alone: {} simulations in {:.1} s",
        d.simulations,
        t0.elapsed().as_secs_f64()
    );
}

#[test]
fn an_ensemble_against_the_dem_made_sets_samples_their_pours() {
    // A DEM model fitted to these sets must average over the pours the trials rode, not
    // ride one bed: member k takes trial k's bed, the trials' pours in turn.
    let set = carve_harness::read_set(&root().join("scenarios/recordings/dem-made/r600"))
        .expect("shipped set");
    let draws = carve_diagnose::sim::ensemble_draws(&set, 7, 11).unwrap();
    let beds: Vec<Option<u64>> = draws.iter().map(|d| d.bed_seed).collect();
    assert_eq!(beds, [1, 2, 3, 4, 5, 1, 2].map(Some));
    // Their releases are the ensemble's own, not the trials'.
    let recorded =
        carve_harness::synth::Draw::from_json(&set.meta.synthetic.as_ref().unwrap().draws[0])
            .unwrap();
    assert_ne!(draws[0].dx_m, recorded.dx_m);
    // A set whose trials rode no pour of their own gives no bed seed.
    let spring = carve_harness::read_set(&root().join("scenarios/recordings/synthetic-paper/r600"))
        .expect("shipped set");
    let draws = carve_diagnose::sim::ensemble_draws(&spring, 3, 11).unwrap();
    assert!(draws.iter().all(|d| d.bed_seed.is_none()));
}
