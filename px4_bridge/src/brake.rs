//! The bridge's hold: a braking trajectory from the vehicle's velocity at the hold's start, at a
//! constant deceleration within the vehicle's limits, to rest. Position, velocity and acceleration
//! setpoints all follow it, so PX4's position controller tracks a ramp it can fly, not a step to
//! the current position: a step makes PX4 pull the vehicle back to where the hold began, at
//! whatever tilt its P terms ask for, and a fast vehicle overshoots and swings back.

use crate::interp::Kinematic;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Brake {
    pub p0: [f64; 3],
    pub v0: [f64; 3],
    /// When the ramp began [ns, CLOCK_MONOTONIC].
    pub t0_ns: u64,
    /// Horizontal deceleration [m/s^2] (along the horizontal velocity).
    pub a_h: f64,
    /// Vertical deceleration [m/s^2].
    pub a_v: f64,
}

impl Brake {
    pub fn new(p0: [f64; 3], v0: [f64; 3], t0_ns: u64, a_h: f64, a_v: f64) -> Self {
        Brake { p0, v0, t0_ns, a_h: a_h.max(0.1), a_v: a_v.max(0.1) }
    }

    /// The setpoint at `now_ns` (ENU).
    pub fn at(&self, now_ns: u64) -> Kinematic {
        let t = now_ns.saturating_sub(self.t0_ns) as f64 * 1e-9;
        let mut k = Kinematic::hold(self.p0);
        // Horizontal: along the velocity's direction.
        let s0 = self.v0[0].hypot(self.v0[1]);
        if s0 > 0.0 {
            let u = [self.v0[0] / s0, self.v0[1] / s0];
            let (d, s, a) = ramp(s0, self.a_h, t);
            for i in 0..2 {
                k.position[i] += u[i] * d;
                k.velocity[i] = u[i] * s;
                k.acceleration[i] = -u[i] * a;
            }
        }
        let vz = self.v0[2];
        if vz != 0.0 {
            let (d, s, a) = ramp(vz.abs(), self.a_v, t);
            k.position[2] += vz.signum() * d;
            k.velocity[2] = vz.signum() * s;
            k.acceleration[2] = -vz.signum() * a;
        }
        k
    }

    /// Where the ramp comes to rest.
    pub fn rest(&self) -> [f64; 3] {
        self.at(self.t0_ns + ((self.stop_time_s() + 1.0) * 1e9) as u64).position
    }

    /// How long the ramp takes [s].
    pub fn stop_time_s(&self) -> f64 {
        (self.v0[0].hypot(self.v0[1]) / self.a_h).max(self.v0[2].abs() / self.a_v)
    }
}

/// Distance, speed and deceleration `t` s into braking from `s0` at `a`.
fn ramp(s0: f64, a: f64, t: f64) -> (f64, f64, f64) {
    let t_stop = s0 / a;
    if t >= t_stop {
        (s0 * s0 / (2.0 * a), 0.0, 0.0)
    } else {
        (s0 * t - 0.5 * a * t * t, s0 - a * t, a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn the_ramp_stays_within_the_deceleration_and_comes_to_rest() {
        // 10 m/s north-east, sinking 1 m/s, braking at 5 m/s^2 horizontally and 3 vertically.
        let v0 = [10.0 / 2f64.sqrt(), 10.0 / 2f64.sqrt(), -1.0];
        let b = Brake::new([100.0, 100.0, 20.0], v0, 5 * S, 5.0, 3.0);
        let mut prev = b.at(5 * S);
        assert_eq!(prev.position, [100.0, 100.0, 20.0], "it starts where the vehicle is, no step");
        assert!((prev.velocity[0] - v0[0]).abs() < 1e-12, "and at its velocity");
        let dt = 0.01;
        for k in 1..400 {
            let now = 5 * S + (k as f64 * dt * 1e9) as u64;
            let s = b.at(now);
            let ah = s.acceleration[0].hypot(s.acceleration[1]);
            assert!(ah <= 5.0 + 1e-9 && s.acceleration[2].abs() <= 3.0 + 1e-9);
            // The velocity's change over a step is within the deceleration (finite differences).
            let dv = ((s.velocity[0] - prev.velocity[0]).powi(2) + (s.velocity[1] - prev.velocity[1]).powi(2)).sqrt() / dt;
            assert!(dv <= 5.0 + 1e-6, "{dv} at {k}");
            // The position is the velocity's integral (exact for the trapezoid rule, but within
            // a deceleration times dt^2 across the step where the ramp ends).
            for i in 0..3 {
                let mid = 0.5 * (s.velocity[i] + prev.velocity[i]);
                assert!((s.position[i] - prev.position[i] - mid * dt).abs() < 5.0 * dt * dt, "axis {i} at {k}");
            }
            prev = s;
        }
        assert_eq!(prev.velocity, [0.0; 3], "at rest after 2 s");
        // 10 m/s at 5 m/s^2: 10 m to rest, along the velocity.
        let rest = b.rest();
        let d = (rest[0] - 100.0).hypot(rest[1] - 100.0);
        assert!((d - 10.0).abs() < 1e-9, "{d}");
        assert!((rest[2] - (20.0 - 1.0 / 6.0)).abs() < 1e-9);
        assert!((b.stop_time_s() - 2.0).abs() < 1e-12);
        // At rest already: a hold where it is.
        assert_eq!(Brake::new([1.0, 2.0, 3.0], [0.0; 3], 0, 5.0, 3.0).at(7 * S), Kinematic::hold([1.0, 2.0, 3.0]));
    }
}
