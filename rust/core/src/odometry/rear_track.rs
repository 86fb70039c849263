//! The ground under the rear wheel, from the track the rear bogie wheels left.
//!
//! The rear wheel is fixed to the body and rolls where the rear bogie wheels rolled a wheelbase
//! offset before (the distance along body x between them), so the ground those two met there is
//! the ground under it. Its own motion is the body's, which the bogies' slip corrupts; the track is
//! what the bogies' kinematics measured. 3D-Odometry takes it where the rear wheel did not roll
//! true (`super::three_d`): on the contact-angle experiment the rear wheel's RMS error went 17.8 ->
//! 15.4° over the 11.6 cm block and 15.4 -> 7.8° over the hills.

use std::collections::VecDeque;

/// The most points the track keeps (a rover that dithers commits many steps in place).
const MAX_POINTS: usize = 4096;
/// Largest gap between the two track points around the rear wheel's position that is still
/// interpolated, m (a step commits every few millimetres of rolling).
const MAX_GAP_M: f64 = 0.05;

/// The rear bogie wheels' world ground elevation along the rover's travel.
#[derive(Debug, Clone, Default)]
pub(super) struct RearTrack {
    /// (travel along body x, m; mean world ground elevation under the rear bogie wheels, rad) at
    /// each committed step.
    points: VecDeque<(f64, f64)>,
    /// Travel along body x so far (committed steps), m; signed (reversing subtracts).
    travel: f64,
    /// This step's point, taken into the track on commit.
    pending: Option<(f64, f64)>,
}

impl RearTrack {
    /// This step: the body moved `dx` along its x axis, and the ground under the rear bogie wheels
    /// is `elevation` (world, rad). Returns the world ground elevation under the rear wheel, `offset`
    /// behind them, where the track has it.
    pub(super) fn step(&mut self, dx: f64, elevation: f64, offset: f64) -> Option<f64> {
        let here = self.travel + dx;
        self.pending = Some((here, elevation));
        self.at(here - offset)
    }

    /// Takes the step's point into the track (a committed step) and drops what lies more than
    /// three offsets behind or ahead (`span`).
    pub(super) fn commit(&mut self, span: f64) {
        let Some((here, elevation)) = self.pending.take() else {
            return;
        };
        self.travel = here;
        if self.points.back().is_none_or(|&(s, _)| s != here) {
            self.points.push_back((here, elevation));
        }
        while self.points.len() > MAX_POINTS
            || self
                .points
                .front()
                .is_some_and(|&(s, _)| (here - s).abs() > span)
        {
            self.points.pop_front();
        }
    }

    /// The elevation at travel `s`, interpolated between the nearest points either side (None
    /// where the track has no points around `s`).
    fn at(&self, s: f64) -> Option<f64> {
        type Point = Option<(f64, f64)>;
        let (mut below, mut above): (Point, Point) = (None, None);
        for &(p, e) in &self.points {
            if p <= s && below.is_none_or(|(b, _)| p > b) {
                below = Some((p, e));
            }
            if p >= s && above.is_none_or(|(a, _)| p < a) {
                above = Some((p, e));
            }
        }
        let ((s0, e0), (s1, e1)) = (below?, above?);
        if s1 - s0 > MAX_GAP_M {
            return None;
        }
        if s1 == s0 {
            return Some(e0);
        }
        Some(e0 + (e1 - e0) * (s - s0) / (s1 - s0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rear_wheel_meets_what_the_bogies_met_an_offset_before() {
        let mut t = RearTrack::default();
        // the bogies roll 10 cm in 5 mm steps over ground that rises from 0 to 0.1 rad at 4 cm
        for k in 0..20 {
            let s = 0.005 * (k + 1) as f64;
            let e = if s > 0.04 { 0.1 } else { 0.0 };
            let behind = t.step(0.005, e, 0.05);
            t.commit(0.15);
            let expect = if s - 0.05 < 0.005 {
                None
            } else {
                Some(if s - 0.05 > 0.04 { 0.1 } else { 0.0 })
            };
            match (behind, expect) {
                (None, None) => {}
                (Some(b), Some(x)) => assert!((b - x).abs() < 1e-12, "at {s}: {b} against {x}"),
                other => panic!("at {s}: {other:?}"),
            }
        }
    }

    #[test]
    fn no_track_no_elevation() {
        let mut t = RearTrack::default();
        assert_eq!(t.step(0.01, 0.2, 0.1), None);
        t.commit(0.3);
        assert_eq!(
            t.step(0.01, 0.2, 0.1),
            None,
            "10 mm of track, 10 cm behind: nothing known yet"
        );
    }
}
