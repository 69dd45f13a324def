//! The estimate the mock sends and flies by, as PX4's EKF2 gives it to the position controller and
//! to MAVLink (ODOMETRY, LOCAL_POSITION_NED): the truth plus a slowly drifting bias.
//!
//! - The bias is a seeded Ornstein-Uhlenbeck walk per axis (correlation time 60 s, standard
//!   deviation 0.15 m horizontally, 0.25 m vertically, clamped at 0.5 m), so the vehicle a bridge
//!   flies is where the estimate says plus a bias it cannot see, as with GNSS.
//! - The covariances sent are that bias's variances (a real EKF reports the error it expects).
//! - An EKF reset (`--ekf-reset-at-s`) moves the local frame: the estimate jumps by about a metre,
//!   ODOMETRY's `reset_counter` goes up by one, the vehicle has not moved. PX4 keeps controlling
//!   the estimate, so a setpoint that is not shifted by the jump moves the vehicle by it.
//! - `--odometry-frame local-frd` (no heading reference): the local frame's x axis is the heading at
//!   the start, so every position and velocity is rotated by `-start_yaw`.

use runtime::run_report::mock_px4::OdometryFrame;

use crate::control::V3;
use crate::link::Rng;

const TAU_S: f64 = 60.0;
pub const SIGMA_XY_M: f64 = 0.15;
pub const SIGMA_Z_M: f64 = 0.25;
const BIAS_MAX_M: f64 = 0.5;
/// Velocity error standard deviation [m/s] (the bias' rate is far below it).
pub const SIGMA_V_M_S: f64 = 0.05;

pub struct Estimator {
    rng: Rng,
    pub bias: V3,
    /// The local frame's shift from the EKF resets, in the local frame [m].
    pub shift: V3,
    pub resets: u8,
    pub frame: OdometryFrame,
    /// The local frame's x axis, clockwise from north [rad] (0 for local NED).
    yaw0: f64,
}

impl Estimator {
    pub fn new(seed: u64, frame: OdometryFrame, start_yaw: f64) -> Self {
        let yaw0 = if frame == OdometryFrame::LocalFrd { start_yaw } else { 0.0 };
        let mut e = Estimator { rng: Rng::new(seed ^ 0x5eed_e5f1), bias: [0.0; 3], shift: [0.0; 3], resets: 0, frame, yaw0 };
        // Start where the walk would be after a while, not at the truth.
        for i in 0..3 {
            e.bias[i] = (e.gauss() * sigma(i)).clamp(-BIAS_MAX_M, BIAS_MAX_M);
        }
        e
    }

    fn gauss(&mut self) -> f64 {
        let u1 = self.rng.uniform().max(1e-12);
        let u2 = self.rng.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// The walk over `h` seconds.
    pub fn step(&mut self, h: f64) {
        let decay = (-h / TAU_S).exp();
        for i in 0..3 {
            let s = sigma(i) * (1.0 - decay * decay).sqrt();
            self.bias[i] = (self.bias[i] * decay + s * self.gauss()).clamp(-BIAS_MAX_M, BIAS_MAX_M);
        }
    }

    /// An EKF reset: the local frame jumps by about a metre (seeded direction).
    pub fn reset(&mut self) -> V3 {
        let a = self.rng.uniform() * 2.0 * std::f64::consts::PI;
        let jump = [0.9 * a.cos(), 0.9 * a.sin(), 0.3 * (self.rng.uniform() - 0.5)];
        for i in 0..3 {
            self.shift[i] += jump[i];
        }
        self.resets = self.resets.wrapping_add(1);
        jump
    }

    /// NED -> the local frame (a rotation about down by the frame's yaw).
    pub fn to_local(&self, v: V3) -> V3 {
        let (s, c) = self.yaw0.sin_cos();
        [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
    }

    /// The local frame -> NED.
    pub fn to_ned(&self, v: V3) -> V3 {
        let (s, c) = self.yaw0.sin_cos();
        [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
    }

    /// The estimated position (local frame) of the true NED position `p`.
    pub fn position(&self, p: V3) -> V3 {
        let l = self.to_local(p);
        [l[0] + self.bias[0] + self.shift[0], l[1] + self.bias[1] + self.shift[1], l[2] + self.bias[2] + self.shift[2]]
    }

    /// A local-frame position back in true NED (where a local setpoint really is).
    #[cfg(test)]
    pub fn position_to_ned(&self, l: V3) -> V3 {
        self.to_ned([l[0] - self.bias[0] - self.shift[0], l[1] - self.bias[1] - self.shift[1], l[2] - self.bias[2] - self.shift[2]])
    }

    /// Heading in the local frame.
    pub fn yaw(&self, yaw_ned: f64) -> f64 {
        yaw_ned - self.yaw0
    }

    /// The variances sent: position x, y, z [m^2], velocity [m^2/s^2].
    pub fn variances(&self) -> (V3, f64) {
        ([SIGMA_XY_M.powi(2), SIGMA_XY_M.powi(2), SIGMA_Z_M.powi(2)], SIGMA_V_M_S.powi(2))
    }

    /// |estimate - truth| without the frame's shift (the estimator's error) [m].
    pub fn error(&self) -> f64 {
        crate::control::norm(self.bias)
    }
}

fn sigma(axis: usize) -> f64 {
    if axis == 2 {
        SIGMA_Z_M
    } else {
        SIGMA_XY_M
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bias_drifts_within_its_bound_and_its_sigma() {
        let mut e = Estimator::new(3, OdometryFrame::LocalNed, 0.0);
        let (mut sq, mut n, mut max) = (0.0, 0, 0.0f64);
        let mut changed = false;
        let b0 = e.bias;
        for _ in 0..(3600.0 / 0.01) as usize {
            e.step(0.01);
            sq += e.bias[0] * e.bias[0];
            n += 1;
            max = max.max(e.bias.iter().fold(0.0f64, |m, b| m.max(b.abs())));
            changed |= (e.bias[0] - b0[0]).abs() > 0.05;
        }
        let sd = (sq / n as f64).sqrt();
        assert!(changed && max <= BIAS_MAX_M);
        assert!(sd > 0.5 * SIGMA_XY_M && sd < 1.6 * SIGMA_XY_M, "{sd}");
    }

    #[test]
    fn a_reset_shifts_the_frame_by_about_a_metre_and_frd_rotates() {
        let mut e = Estimator::new(3, OdometryFrame::LocalNed, 0.0);
        let before = e.position([10.0, 0.0, -5.0]);
        let jump = e.reset();
        let after = e.position([10.0, 0.0, -5.0]);
        let d = crate::control::norm([after[0] - before[0], after[1] - before[1], after[2] - before[2]]);
        assert!((0.8..1.2).contains(&d) && e.resets == 1, "{d} {jump:?}");
        let p = e.position_to_ned(after);
        assert!((p[0] - 10.0).abs() < 1e-9 && (p[2] + 5.0).abs() < 1e-9);
        let f = Estimator::new(3, OdometryFrame::LocalFrd, std::f64::consts::FRAC_PI_2);
        // Heading east at the start: east is the local x axis.
        let l = f.to_local([0.0, 10.0, 0.0]);
        assert!((l[0] - 10.0).abs() < 1e-9 && l[1].abs() < 1e-9, "{l:?}");
    }
}
