//! The rover's filter over a whole log: the events of every sensor merged by time ([`Event`],
//! ordered at equal times by [`EventKind`]), run through a [`RoverFilter`] ([`run`]), with the
//! state recorded after each distinct time and one [`Diagnostic`] per update ([`RunOutput`]).

use super::filter::{RoverFilter, SAME_INSTANT_S};
use super::report::{Diagnostic, Sensor};
use super::state::idx;
use super::FusionError;
use nalgebra::{DMatrix, DVector};

/// One event of a batch run.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A motion command (see [`RoverFilter::command`]).
    Command {
        t: f64,
        speed: f64,
        yaw_rate: f64,
    },
    Imu {
        t: f64,
        gyro: [f64; 3],
        accel: [f64; 3],
    },
    Inclinometer {
        t: f64,
        roll: f64,
        pitch: f64,
    },
    Odometry {
        t: f64,
        velocity: [f64; 3],
        yaw_rate: f64,
    },
    /// A camera image without a usable motion (the first one, or after VME failed).
    Image {
        t: f64,
    },
    Vme {
        t0: f64,
        t1: f64,
        translation: [f64; 3],
        rotation: [f64; 3],
        cov: Box<DMatrix<f64>>,
    },
    Position {
        t: f64,
        position: [f64; 3],
        cov: Box<DMatrix<f64>>,
    },
}

/// The order of sensors at equal times.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum EventKind {
    Command,
    Imu,
    Inclinometer,
    Odometry,
    Position,
    Vme,
    Image,
}

impl Event {
    pub fn time(&self) -> f64 {
        match self {
            Event::Imu { t, .. }
            | Event::Command { t, .. }
            | Event::Inclinometer { t, .. }
            | Event::Odometry { t, .. }
            | Event::Image { t }
            | Event::Position { t, .. } => *t,
            Event::Vme { t1, .. } => *t1,
        }
    }
    pub fn kind(&self) -> EventKind {
        match self {
            Event::Imu { .. } => EventKind::Imu,
            Event::Command { .. } => EventKind::Command,
            Event::Inclinometer { .. } => EventKind::Inclinometer,
            Event::Odometry { .. } => EventKind::Odometry,
            Event::Image { .. } => EventKind::Image,
            Event::Vme { .. } => EventKind::Vme,
            Event::Position { .. } => EventKind::Position,
        }
    }
}

/// What a batch run returns: the mean and the covariance's diagonal and pose block after the last
/// event of every distinct time, and one diagnostic per update.
#[derive(Debug, Clone)]
pub struct RunOutput {
    pub t: Vec<f64>,
    pub x: Vec<DVector<f64>>,
    /// Variances of the whole state, per output time.
    pub var: Vec<DVector<f64>>,
    /// The 6x6 covariance of (position, attitude), per output time.
    pub pose_cov: Vec<DMatrix<f64>>,
    pub diagnostics: Vec<Diagnostic>,
    /// VME motions refused because their `t0` was not the clone's time (e.g. an image dropped).
    pub vme_unmatched: usize,
    /// Measurements before the filter's start time, left out (see [`RunOptions::skip_before_t0`]).
    pub skipped_before_t0: usize,
    /// The still intervals `(start, end)` the detector found.
    pub still: Vec<(f64, f64)>,
}

/// How a batch run treats its events.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Record the state after every `output_every`-th distinct time (and the last).
    pub output_every: usize,
    /// Leave out (and count) measurements before the filter's start time instead of refusing the
    /// run: a real log's sensors start at different times, and a filter started at the first IMU
    /// sample sees a fix from before it.
    pub skip_before_t0: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            output_every: 1,
            skip_before_t0: true,
        }
    }
}

/// Runs the filter over `events` (sorted here by time, stable), from `filter`'s state, recording
/// the state after every `options.output_every`-th distinct time (and the last).
pub fn run(
    mut filter: RoverFilter,
    mut events: Vec<Event>,
    options: &RunOptions,
) -> Result<RunOutput, FusionError> {
    let output_every = options.output_every.max(1);
    let t0 = filter.time();
    let before = events
        .iter()
        .filter(|e| e.time() < t0 - SAME_INSTANT_S)
        .count();
    if before > 0 {
        if !options.skip_before_t0 {
            let t = events
                .iter()
                .map(|e| e.time())
                .fold(f64::INFINITY, f64::min);
            return Err(FusionError::OutOfOrder { t, current: t0 });
        }
        events.retain(|e| e.time() >= t0 - SAME_INSTANT_S);
    }
    let mut distinct = 0usize;
    events.sort_by(|a, b| a.time().total_cmp(&b.time()).then(a.kind().cmp(&b.kind())));
    // Reserved up front: grown by doubling, the outputs of a long log were copied into fresh
    // memory again and again (10^6 IMU samples: a fifth of the run in the kernel's page clearing).
    // Reserving touches no page; only what is written is faulted in.
    let outputs = events.len() / options.output_every.max(1) + 2;
    let mut out = RunOutput {
        t: Vec::with_capacity(outputs),
        x: Vec::with_capacity(outputs),
        var: Vec::with_capacity(outputs),
        pose_cov: Vec::with_capacity(outputs),
        diagnostics: Vec::with_capacity(2 * events.len()),
        vme_unmatched: 0,
        skipped_before_t0: before,
        still: Vec::new(),
    };
    let mut pose_index = [0usize; 6];
    for i in 0..3 {
        pose_index[i] = idx::P + i;
        pose_index[3 + i] = idx::ATT + i;
    }
    for (k, e) in events.iter().enumerate() {
        let t = e.time();
        if t < filter.time() - SAME_INSTANT_S {
            return Err(FusionError::OutOfOrder {
                t,
                current: filter.time(),
            });
        }
        let result = match e {
            Event::Command { t, speed, yaw_rate } => {
                filter.command(*t, *speed, *yaw_rate)?;
                None
            }
            Event::Imu { t, gyro, accel } => {
                let rep = filter.update_imu(*t, *gyro, *accel)?;
                let parts = [(Sensor::Gyro, rep.gyro), (Sensor::Accel, rep.accel)];
                for (sensor, r) in parts.into_iter().filter_map(|(s, r)| r.map(|r| (s, r))) {
                    out.diagnostics.push(Diagnostic::of(*t, sensor, &r));
                }
                for (sensor, report) in rep.constraints {
                    out.diagnostics.push(Diagnostic::of(*t, sensor, &report));
                }
                None
            }
            Event::Inclinometer { t, roll, pitch } => Some((
                Sensor::Inclinometer,
                filter.update_inclinometer(*t, *roll, *pitch)?,
            )),
            Event::Odometry {
                t,
                velocity,
                yaw_rate,
            } => Some((
                Sensor::Odometry,
                filter.update_odometry(*t, *velocity, *yaw_rate)?,
            )),
            Event::Image { t } => {
                filter.mark_image(*t)?;
                None
            }
            Event::Vme {
                t0,
                t1,
                translation,
                rotation,
                cov,
            } => match filter.update_vme(*t0, *t1, *translation, *rotation, cov) {
                Ok(r) => Some((Sensor::Vme, r)),
                Err(FusionError::NoClone { .. }) => {
                    out.vme_unmatched += 1;
                    filter.mark_image(*t1)?;
                    None
                }
                Err(err) => return Err(err),
            },
            Event::Position { t, position, cov } => Some((
                Sensor::Position,
                filter.update_position(*t, *position, cov)?,
            )),
        };
        if let Some((sensor, report)) = result {
            out.diagnostics.push(Diagnostic::of(t, sensor, &report));
        }
        let last_at_t = events.get(k + 1).is_none_or(|n| n.time() != t);
        if last_at_t {
            distinct += 1;
        }
        if last_at_t && (distinct % output_every == 1 % output_every || k + 1 == events.len()) {
            let p = filter.filter();
            out.t.push(t);
            out.x.push(filter.x().clone());
            out.var
                .push(DVector::from_fn(idx::N, |i, _| p.covariance_at(i, i)));
            out.pose_cov.push(DMatrix::from_fn(6, 6, |r, c| {
                p.covariance_at(pose_index[r], pose_index[c])
            }));
        }
    }
    out.still = filter.still_intervals();
    Ok(out)
}
