//! The camera–sensor time offset of a truth scenario's sensor (`docs/effects.md`): the
//! frame stamped t shows the board at t − offset; the motion sensor is unaffected.

mod common;

use carve_harness::read_set;

/// A one-trial set from the short R600 truth scenario with the camera noise off and the
/// given `sensor` additions; returns the set read back.
fn set(tag: &str, extra: &str) -> carve_harness::RecordingSet {
    let dir = common::temp(&format!("offset-{tag}"));
    let truth = common::short_copy(
        &common::root().join("scenarios/truth/r600-spring-truth.ron"),
        &dir,
    );
    let text = std::fs::read_to_string(&truth).unwrap();
    assert!(text.contains("camera_noise_m: 3e-4,"));
    let text = text.replace(
        "camera_noise_m: 3e-4,",
        &format!("camera_noise_m: 0.0,{extra}"),
    );
    std::fs::write(&truth, text).unwrap();
    let out = dir.join("set");
    std::fs::create_dir_all(&out).unwrap();
    carve_harness::synthesise(&truth, 1, 42, &out).unwrap();
    read_set(&out).unwrap()
}

#[test]
fn camera_offset_shifts_frames_not_the_sensor() {
    let base = set("zero", "");
    let late = set("plus", " camera_time_offset_s: 0.02,");
    let (b, l) = (&base.trials[0], &late.trials[0]);
    assert_eq!(b.camera.len(), l.camera.len());
    // 100 Hz: 0.02 s is two frames. Frames are written with 8 significant digits.
    let close = |a: glam::DVec3, c: glam::DVec3| {
        (a - c).abs().max_element() <= 1e-7 * a.abs().max_element().max(1e-3)
    };
    let shift = 2;
    let mut moved = 0.0_f64;
    for (k, f) in l.camera.iter().enumerate() {
        assert_eq!(f.t, b.camera[k].t, "frame stamps are the camera's own");
        // Before the offset has elapsed the camera sees the start (clamped).
        let want = b.camera[k.saturating_sub(shift)].marker;
        assert!(close(f.marker, want), "frame {k}: {} vs {}", f.marker, want);
        moved = moved.max((f.marker - b.camera[k].marker).length());
    }
    // The offset is visible: the board moves about a centimetre per 0.02 s by the end.
    assert!(moved > 5e-3, "{moved}");
    // The motion sensor's samples are unchanged, bit for bit as written.
    assert_eq!(b.imu.len(), l.imu.len());
    for (x, y) in b.imu.iter().zip(&l.imu) {
        assert_eq!(
            (x.t, x.orientation, x.gyro, x.accel),
            (y.t, y.orientation, y.gyro, y.accel)
        );
    }
    // The offset is recorded with the sensor in the metadata; a zero offset is left out.
    let sensor = &late.meta.synthetic.as_ref().unwrap().sensor;
    assert_eq!(sensor["camera_time_offset_s"], 0.02);
    let sensor = &base.meta.synthetic.as_ref().unwrap().sensor;
    assert!(sensor.get("camera_time_offset_s").is_none());
}

#[test]
fn camera_offset_out_of_range_is_refused() {
    let dir = common::temp("offset-bad");
    let truth = common::short_copy(
        &common::root().join("scenarios/truth/r600-spring-truth.ron"),
        &dir,
    );
    let text = std::fs::read_to_string(&truth).unwrap().replace(
        "camera_noise_m: 3e-4,",
        "camera_noise_m: 3e-4, camera_time_offset_s: 0.2,",
    );
    let e = carve_scenario::parse(&text, &truth)
        .unwrap_err()
        .to_string();
    let line = text
        .lines()
        .position(|l| l.contains("camera_time_offset_s"))
        .unwrap()
        + 1;
    assert!(
        e.contains(&format!(
            ":{line}: field `sensor.camera_time_offset_s` = 0.2"
        )),
        "{e}"
    );
}
