//! What the rover's filter reports, by sensor: the sensors it knows ([`Sensor`], whose codes
//! index the diagnostics tables), their Mahalanobis gates ([`Gates`]), one update's record
//! ([`Diagnostic`]) and what one IMU sample did ([`ImuReport`]).

use super::UpdateReport;

/// The sensors the filter knows (the generic update aside).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Sensor {
    Gyro,
    Accel,
    Inclinometer,
    Odometry,
    Vme,
    Position,
    ZeroVelocity,
    ZeroRate,
    Nonholonomic,
}

impl Sensor {
    /// Every sensor, in the order of [`Sensor::code`].
    pub const ALL: [Sensor; 9] = [
        Sensor::Gyro,
        Sensor::Accel,
        Sensor::Inclinometer,
        Sensor::Odometry,
        Sensor::Vme,
        Sensor::Position,
        Sensor::ZeroVelocity,
        Sensor::ZeroRate,
        Sensor::Nonholonomic,
    ];

    /// A small integer per sensor (its index in [`Sensor::ALL`]), for tables.
    pub fn code(&self) -> usize {
        Sensor::ALL.iter().position(|s| s == self).unwrap_or(0)
    }

    pub fn name(&self) -> &'static str {
        match self {
            Sensor::Gyro => "gyro",
            Sensor::Accel => "accel",
            Sensor::Inclinometer => "inclinometer",
            Sensor::Odometry => "odometry",
            Sensor::Vme => "vme",
            Sensor::Position => "position",
            Sensor::ZeroVelocity => "zero_velocity",
            Sensor::ZeroRate => "zero_rate",
            Sensor::Nonholonomic => "nonholonomic",
        }
    }
}

/// Per-sensor Mahalanobis gates (NIS thresholds; `None`: accept everything).
#[derive(Debug, Clone, PartialEq)]
pub struct Gates {
    pub gyro: Option<f64>,
    pub accel: Option<f64>,
    pub inclinometer: Option<f64>,
    pub odometry: Option<f64>,
    pub vme: Option<f64>,
    pub position: Option<f64>,
    pub zero_velocity: Option<f64>,
    pub nonholonomic: Option<f64>,
}

impl Default for Gates {
    /// VME at the 99.9% point of chi-square with 6 degrees of freedom and the zero-velocity update
    /// at that point with 3 (a still detection while the rover drives must not stop it); none
    /// elsewhere (gating the accelerometers drops the real decelerations of a wheel hitting an
    /// edge, and the velocity then overshoots).
    fn default() -> Self {
        Gates {
            gyro: None,
            accel: None,
            inclinometer: None,
            odometry: None,
            vme: Some(22.458),
            position: None,
            zero_velocity: Some(16.266),
            nonholonomic: None,
        }
    }
}

/// One update, as the diagnostics table records it: 24 bytes and no heap (a long batch records
/// one per update; with the whole [`UpdateReport`] and its innovation vector, 10^6 IMU samples
/// spent a fifth of their run having the kernel clear fresh pages).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diagnostic {
    pub t: f64,
    /// The normalised innovation squared.
    pub nis: f64,
    /// The measurement's dimension.
    pub dim: u16,
    pub sensor: Sensor,
    /// Whether the update was used (false: rejected by its gate).
    pub accepted: bool,
}

impl Diagnostic {
    /// The record of `report`, an update of `sensor` at `t`.
    pub fn of(t: f64, sensor: Sensor, report: &UpdateReport) -> Self {
        Diagnostic {
            t,
            nis: report.nis,
            dim: report.innovation.len() as u16,
            sensor,
            accepted: report.accepted,
        }
    }
}

/// What one IMU sample did: the gyro and accelerometer updates (`None` where that half of the IMU
/// is the prediction's input), the detector's decision, and the motion constraints applied.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuReport {
    pub gyro: Option<UpdateReport>,
    pub accel: Option<UpdateReport>,
    pub still: bool,
    pub constraints: Vec<(Sensor, UpdateReport)>,
}
