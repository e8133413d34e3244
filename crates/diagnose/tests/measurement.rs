//! The measurement effects act on the camera only: a marker shift or a camera clock
//! offset leaves the motion sensor's channels (edge angle, pitch, specific force) bit
//! for bit as they were, which is what `Effect::cannot_move` states; off, they leave
//! every channel bit for bit as a faithful rig's. A marker 5 mm higher shows as a
//! sinkage gap of 5 mm (times the cosine of the small tilt) from release.

mod common;

use glam::DVec3;

use carve_diagnose::channels::{grid, observe_run, Measurement, ObserveOptions};
use carve_diagnose::{Channel, Effect};
use common::*;

#[test]
fn camera_effects_leave_the_sensor_channels_untouched() {
    let dir = temp("measurement");
    let mut s = truth_template(&dir, 0.4);
    s.sensor = None;
    s.scatter = None;
    let path = dir.join("base.ron");
    write(&s, &path);
    let mut prep = carve_scenario::prepare_file(&path).unwrap();
    let result = carve_harness::synth::run_prepared(&mut prep).unwrap();
    let rig = proof_rig();
    let opts = ObserveOptions::default();
    let g = grid(opts.grid_step_s, 0.4);
    let gravity = prep.config.gravity;
    let faithful = observe_run(&result, gravity, &Measurement::default(), &rig, &g, &opts);
    let zero = Measurement {
        camera_time_offset_s: 0.0,
        marker_shift_m: DVec3::ZERO,
    };
    let same = observe_run(&result, gravity, &zero, &rig, &g, &opts);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for c in Channel::ALL {
        assert_eq!(
            bits(&faithful.values[c.index()]),
            bits(&same.values[c.index()])
        );
    }
    for (effect, m) in [
        (
            Effect::MarkerZ,
            Measurement {
                marker_shift_m: DVec3::new(0.0, 0.0, 0.005),
                ..Measurement::default()
            },
        ),
        (
            Effect::TimeOffset,
            Measurement {
                camera_time_offset_s: 0.01,
                ..Measurement::default()
            },
        ),
    ] {
        let seen = observe_run(&result, gravity, &m, &rig, &g, &opts);
        for c in Channel::ALL {
            let (a, b) = (&faithful.values[c.index()], &seen.values[c.index()]);
            if effect.cannot_move().contains(&c) {
                assert_eq!(bits(a), bits(b), "{} moved {}", effect.key(), c.key());
            }
        }
        // And it does move what it can: Z by the marker, X by the clock.
        let moved = |c: Channel| {
            faithful.values[c.index()]
                .iter()
                .zip(&seen.values[c.index()])
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .map(|(a, b)| (b - a).abs())
                .fold(0.0, f64::max)
        };
        match effect {
            Effect::MarkerZ => {
                let dz: Vec<f64> = faithful.values[Channel::Z.index()]
                    .iter()
                    .zip(&seen.values[Channel::Z.index()])
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .map(|(a, b)| b - a)
                    .collect();
                // The board tilts by under 2 degrees: cos > 0.9994.
                assert!(dz.iter().all(|d| (d - 0.005).abs() < 5e-6), "{dz:?}");
            }
            _ => assert!(moved(Channel::X) > 1e-3, "{}", moved(Channel::X)),
        }
    }
}
