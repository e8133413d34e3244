//! Each default is defined once, on the type that uses it: a scenario that leaves a field
//! out gets that type's default, and refuses what that type refuses. The slope is one
//! type (carve-ride's) for the scenario, the run and the DEM bed, serialised as before;
//! every shipped scenario still loads.

use std::path::{Path, PathBuf};

use carve_bed::{BedSpec, ContactSpec, SlopeGeometry, SnowMaterial};
use carve_ride::{Slope, STANDARD_GRAVITY_M_S2};
use carve_scenario::{parse, Scenario, SnowModel};
use carve_terrain::SpringParams;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn minimal(snow: &str) -> Scenario {
    let text = format!("(board: \"b.ron\", snow: {snow})");
    parse(&text, Path::new("min.ron")).unwrap()
}

#[test]
fn a_scenario_left_at_its_defaults_takes_the_types_defaults() {
    let s = minimal("LinearSpring()");
    assert_eq!(s.snow.spring_params(), Some(SpringParams::default()));
    assert_eq!(s.snow, SnowModel::linear_spring_default());
    assert_eq!(s.slope, Slope::paper());
    assert_eq!(s.gravity_m_s2, STANDARD_GRAVITY_M_S2);
    // The scenario's gravity vector is the slope's.
    assert_eq!(s.gravity(), s.slope.gravity());

    let d = minimal("Dem()");
    let SnowModel::Dem {
        bed, board_contact, ..
    } = &d.snow
    else {
        panic!("not a DEM scenario");
    };
    assert_eq!(*board_contact, ContactSpec::paper_board());
    assert_eq!(**bed, BedSpec::default());
    // The bed's particles are Table 2's snow material.
    let m = SnowMaterial::table2();
    assert_eq!(
        (bed.radius_m, bed.mass_kg, bed.particle_contact, bed.law),
        (m.radius_m, m.mass_kg, m.contact(), m.law)
    );
}

#[test]
fn a_scenario_refuses_exactly_what_the_spring_parameters_refuse() {
    // Each pair: a value SpringParams accepts at the edge of its range, and one past it.
    let cases = [
        ("mu_b", SpringParams::MAX_MU, SpringParams::MAX_MU * 1.01),
        (
            "slip_speed_m_s",
            SpringParams::MAX_SLIP_SPEED_M_S,
            SpringParams::MAX_SLIP_SPEED_M_S * 1.01,
        ),
        (
            "damping_n_s_per_m3",
            SpringParams::MAX_DAMPING_N_S_PER_M3,
            SpringParams::MAX_DAMPING_N_S_PER_M3 * 1.01,
        ),
        (
            "groove_cell_m",
            SpringParams::MAX_GROOVE_CELL_M,
            SpringParams::MAX_GROOVE_CELL_M * 1.01,
        ),
        ("k_n_per_m3", 1.0, 0.0),
    ];
    for (field, ok, bad) in cases {
        let text = |v: f64| format!("(board: \"b.ron\", snow: LinearSpring({field}: {v:?}))");
        let s = parse(&text(ok), Path::new("s.ron")).unwrap();
        let p = s.snow.spring_params().unwrap();
        assert!(p.check().is_ok(), "{field} = {ok}");
        let e = parse(&text(bad), Path::new("s.ron")).unwrap_err();
        assert!(
            e.to_string()
                .starts_with(&format!("s.ron:1: field `snow.{field}` = ")),
            "{e}"
        );
        // The same value refused by the type, with the same field and range.
        let mut q = p;
        match field {
            "mu_b" => q.mu = bad,
            "slip_speed_m_s" => q.slip_speed = bad,
            "damping_n_s_per_m3" => q.damping_n_s_per_m3 = bad,
            "groove_cell_m" => q.groove_cell_m = bad,
            _ => q.k = bad,
        }
        let v = q.check().unwrap_err();
        assert_eq!(v.field, field);
        assert!(e.to_string().ends_with(&v.reason), "{e} / {}", v.reason);
    }
}

#[test]
fn one_slope_type_serialised_as_before() {
    // The bed's slope type is the ride's, which is the scenario's.
    let s: SlopeGeometry = Slope::paper();
    let text = ron::ser::to_string(&s).unwrap();
    assert_eq!(
        text,
        "(angle_deg:23.0,width_m:1.5,length_m:2.7,start_from_top_m:0.25)"
    );
    let partial: Slope = ron::from_str("(width_m: 0.4)").unwrap();
    assert_eq!(
        partial,
        Slope {
            width_m: 0.4,
            ..Slope::paper()
        }
    );
    assert!(ron::from_str::<Slope>("(angle: 20.0)").is_err());
    let sc = minimal("LinearSpring()");
    let b = sc.slope.bounds();
    assert_eq!(
        (b.x_min, b.x_max, b.y_min, b.y_max),
        (-0.25, 2.45, -0.75, 0.75)
    );
}

#[test]
fn every_shipped_scenario_loads() {
    let mut found = 0;
    for dir in [
        "scenarios/paper",
        "scenarios/truth",
        "scenarios/across-models",
    ] {
        for entry in std::fs::read_dir(root().join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "ron") {
                let s = carve_scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
                // Written back and read again, it is the same scenario.
                let text = ron::ser::to_string(&s).unwrap();
                assert_eq!(parse(&text, &path).unwrap(), s, "{}", path.display());
                found += 1;
            }
        }
    }
    assert!(found >= 16, "{found} shipped scenarios");
    // The calibrated material file DEM scenarios name loads as the bed's type.
    let m = SnowMaterial::load(&root().join("scenarios/calibrated/snow.ron")).unwrap();
    assert!(m.validate().is_ok());
}
