//! The optional sections of a *truth scenario* (`carve synth`, `docs/recordings.md`):
//! a sensor model and the trial-to-trial scatter. An ordinary scenario without them is
//! unchanged; `carve run` ignores them.

use serde::{Deserialize, Serialize};

/// The measuring rig of a truth scenario: a stereo camera tracking a marker sphere on
/// the board and a six-axis motion sensor (IMU) on the board. Every noise is Gaussian,
/// given as its standard deviation; every bias is drawn once per trial from a Gaussian
/// of the given standard deviation and held for the trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensor {
    /// Camera frame rate, Hz. Default 100. Range (0, 10000].
    #[serde(default = "default_camera_rate")]
    pub camera_rate_hz: f64,
    /// Camera position noise per slope-frame axis, m (standard deviation). Default 3e-4.
    /// Range [0, 0.1].
    #[serde(default = "default_camera_noise")]
    pub camera_noise_m: f64,
    /// Centre of the marker sphere in the board frame, m. Default (0, 0, 0.04): 40 mm
    /// above the centre of the base.
    #[serde(default = "default_marker_offset")]
    pub marker_offset_m: [f64; 3],
    /// IMU output rate, Hz. Default 200. Range (0, 10000].
    #[serde(default = "default_imu_rate")]
    pub imu_rate_hz: f64,
    /// Noise of the IMU's orientation output about each sensor axis, degrees (standard
    /// deviation). Default 0.02. Range [0, 10].
    #[serde(default = "default_angle_noise")]
    pub imu_angle_noise_deg: f64,
    /// Per-trial orientation bias about each sensor axis, degrees (standard deviation of
    /// the drawn bias). Default 0.01. Range [0, 10].
    #[serde(default = "default_angle_bias")]
    pub imu_angle_bias_deg: f64,
    /// Gyro noise per axis, rad/s (standard deviation). Default 0.005. Range [0, 10].
    #[serde(default = "default_gyro_noise")]
    pub gyro_noise_rad_s: f64,
    /// Per-trial gyro bias per axis, rad/s (standard deviation). Default 0.002. Range
    /// [0, 10].
    #[serde(default = "default_gyro_bias")]
    pub gyro_bias_rad_s: f64,
    /// Accelerometer noise per axis, m/s² (standard deviation). Default 0.05. Range
    /// [0, 100].
    #[serde(default = "default_accel_noise")]
    pub accel_noise_m_s2: f64,
    /// Per-trial accelerometer bias per axis, m/s² (standard deviation). Default 0.02.
    /// Range [0, 100].
    #[serde(default = "default_accel_bias")]
    pub accel_bias_m_s2: f64,
    /// Offset of the camera's clock from the board's (motion sensor's), s: the camera's
    /// clock runs ahead by this much, so the frame stamped t shows the marker where the
    /// board was at t − offset (clamped to the run's start and end). The motion sensor
    /// is unaffected. Default 0 (left out when written). Range [−0.1, 0.1].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub camera_time_offset_s: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for Sensor {
    fn default() -> Self {
        Self {
            camera_rate_hz: default_camera_rate(),
            camera_noise_m: default_camera_noise(),
            marker_offset_m: default_marker_offset(),
            imu_rate_hz: default_imu_rate(),
            imu_angle_noise_deg: default_angle_noise(),
            imu_angle_bias_deg: default_angle_bias(),
            gyro_noise_rad_s: default_gyro_noise(),
            gyro_bias_rad_s: default_gyro_bias(),
            accel_noise_m_s2: default_accel_noise(),
            accel_bias_m_s2: default_accel_bias(),
            camera_time_offset_s: 0.0,
        }
    }
}

/// Trial-to-trial scatter of a truth scenario: each trial draws its start and its
/// ballast angle from Gaussians of these standard deviations about the scenario's
/// values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scatter {
    /// Initial position of the board centre along X and along Y, m (standard deviation,
    /// each axis). Default 0.002. Range [0, 0.1].
    #[serde(default = "default_position_scatter")]
    pub position_m: f64,
    /// Initial heading, degrees (standard deviation). Default 0.2. Range [0, 10].
    #[serde(default = "default_heading_scatter")]
    pub heading_deg: f64,
    /// Ballast angle, degrees (standard deviation): the weight on the board tilted
    /// sideways, modelled as the board's centre of gravity rotated about the board's X
    /// axis through the centre of the base (Table 1's offset moves across by about
    /// h sin δ for a centre of gravity h above the base). Default 1. Range [0, 45].
    #[serde(default = "default_ballast_scatter")]
    pub ballast_angle_deg: f64,
    /// Whether each trial pours a bed of its own (a DEM snow with a poured bed only:
    /// layout `Poured` or `Strip`). Trial k (1, 2, …) then rides the bed poured from the
    /// layout's seed + k − 1, so trial 1 rides the scenario's own bed; each bed is
    /// settled once and cached. A real test slides every trial on snow prepared afresh,
    /// and a DEM board's lateral offset holds the push of the packing under its path,
    /// which differs from pour to pour (`docs/bed-study.md`): on one bed that push is
    /// the same in every trial and reads as the snow's physics. Default false: every
    /// trial rides the scenario's bed, as sets made before this field did.
    #[serde(default, skip_serializing_if = "is_false")]
    pub bed_per_trial: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

impl Default for Scatter {
    fn default() -> Self {
        Self {
            position_m: default_position_scatter(),
            heading_deg: default_heading_scatter(),
            ballast_angle_deg: default_ballast_scatter(),
            bed_per_trial: false,
        }
    }
}

fn default_camera_rate() -> f64 {
    100.0
}
fn default_camera_noise() -> f64 {
    3e-4
}
fn default_marker_offset() -> [f64; 3] {
    [0.0, 0.0, 0.04]
}
fn default_imu_rate() -> f64 {
    200.0
}
fn default_angle_noise() -> f64 {
    0.02
}
fn default_angle_bias() -> f64 {
    0.01
}
fn default_gyro_noise() -> f64 {
    0.005
}
fn default_gyro_bias() -> f64 {
    0.002
}
fn default_accel_noise() -> f64 {
    0.05
}
fn default_accel_bias() -> f64 {
    0.02
}
fn default_position_scatter() -> f64 {
    0.002
}
fn default_heading_scatter() -> f64 {
    0.2
}
fn default_ballast_scatter() -> f64 {
    1.0
}

use carve_io::Violation;

/// carve-io's interval check without a unit (`valid range: [lo, hi]`).
fn range(field: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<(), Violation> {
    carve_io::check_interval(field, v, lo, hi, lo_open, "")
}

impl Sensor {
    /// Checks every field's range; on failure names the field, its value and the valid
    /// range.
    pub fn validate(&self) -> Result<(), Violation> {
        range("sensor.camera_rate_hz", self.camera_rate_hz, 0.0, 1e4, true)?;
        range(
            "sensor.camera_noise_m",
            self.camera_noise_m,
            0.0,
            0.1,
            false,
        )?;
        for c in self.marker_offset_m {
            range("sensor.marker_offset_m", c, -1.0, 1.0, false)?;
        }
        range("sensor.imu_rate_hz", self.imu_rate_hz, 0.0, 1e4, true)?;
        range(
            "sensor.imu_angle_noise_deg",
            self.imu_angle_noise_deg,
            0.0,
            10.0,
            false,
        )?;
        range(
            "sensor.imu_angle_bias_deg",
            self.imu_angle_bias_deg,
            0.0,
            10.0,
            false,
        )?;
        range(
            "sensor.gyro_noise_rad_s",
            self.gyro_noise_rad_s,
            0.0,
            10.0,
            false,
        )?;
        range(
            "sensor.gyro_bias_rad_s",
            self.gyro_bias_rad_s,
            0.0,
            10.0,
            false,
        )?;
        range(
            "sensor.accel_noise_m_s2",
            self.accel_noise_m_s2,
            0.0,
            100.0,
            false,
        )?;
        range(
            "sensor.accel_bias_m_s2",
            self.accel_bias_m_s2,
            0.0,
            100.0,
            false,
        )?;
        range(
            "sensor.camera_time_offset_s",
            self.camera_time_offset_s,
            -0.1,
            0.1,
            false,
        )?;
        Ok(())
    }
}

impl Scatter {
    /// Checks every field's range; on failure names the field, its value and the valid
    /// range.
    pub fn validate(&self) -> Result<(), Violation> {
        range("scatter.position_m", self.position_m, 0.0, 0.1, false)?;
        range("scatter.heading_deg", self.heading_deg, 0.0, 10.0, false)?;
        range(
            "scatter.ballast_angle_deg",
            self.ballast_angle_deg,
            0.0,
            45.0,
            false,
        )?;
        Ok(())
    }
}
