//! The vehicle the controller flies: a point mass under a thrust vector, gravity and drag on the
//! air-relative velocity, on a flat ground at NED z = 0.
//!
//! - Thrust: the controller's normalised thrust vector, reached through first-order lags, `tau`
//!   for its horizontal part (the attitude loop: a multicopter tilts to point its thrust, it
//!   cannot jump) and `tau_z` for the collective (the motors); `thrust / HOVER_THRUST * g` is the acceleration it gives (the airframe hovers at
//!   `HOVER_THRUST`, whatever `MPC_THR_HOVER` the controller assumes).
//! - Drag: `-drag (v - wind)`, linear (the `--drag`/`--dt` of the paper's model, so a vehicle
//!   coasting in still air slows as the planner expects); the wind enters only here, so holding a
//!   point in wind takes a steady tilt, which PX4's velocity integrator must find.
//! - Ground: the vehicle cannot go below z = 0; standing on it, it stays put (friction) until the
//!   thrust lifts it.

use crate::control::{G, V3};

/// The airframe's true hover thrust (normalised).
pub const HOVER_THRUST: f64 = 0.5;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Airframe {
    /// [kg]
    pub mass: f64,
    /// Linear drag [N / (m/s)].
    pub drag: f64,
    /// Lag of the thrust vector's tilt (the attitude loop) [s].
    pub tau: f64,
    /// Lag of the collective thrust (the motors) [s].
    pub tau_z: f64,
}

/// The true state, NED.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vehicle {
    pub frame: Airframe,
    pub p: V3,
    pub v: V3,
    /// The acceleration of the last step [m/s^2].
    pub a: V3,
    /// The thrust vector now (normalised, NED).
    pub thrust: V3,
}

impl Vehicle {
    /// In the air at `p`, at rest, at hover thrust.
    pub fn hovering(frame: Airframe, p: V3) -> Self {
        Vehicle { frame, p, v: [0.0; 3], a: [0.0; 3], thrust: [0.0, 0.0, -HOVER_THRUST] }
    }

    /// Standing on the ground below `p`, motors off.
    pub fn on_ground(frame: Airframe, p: V3) -> Self {
        Vehicle { frame, p: [p[0], p[1], 0.0], v: [0.0; 3], a: [0.0; 3], thrust: [0.0; 3] }
    }

    pub fn on_the_ground(&self) -> bool {
        self.p[2] >= -1e-6 && self.v[2] >= -1e-6
    }

    /// One step of `h` seconds towards the thrust setpoint `thrust_sp` in `wind` (NED, m/s).
    pub fn step(&mut self, thrust_sp: V3, wind: V3, h: f64) {
        let k = [(h / self.frame.tau).min(1.0), (h / self.frame.tau).min(1.0), (h / self.frame.tau_z).min(1.0)];
        let mut a = [0.0; 3];
        for i in 0..3 {
            self.thrust[i] += (thrust_sp[i] - self.thrust[i]) * k[i];
            a[i] = self.thrust[i] * G / HOVER_THRUST - self.frame.drag / self.frame.mass * (self.v[i] - wind[i]);
        }
        a[2] += G;
        if self.on_the_ground() && a[2] >= 0.0 {
            // Pressed onto the ground: friction holds it.
            self.p[2] = 0.0;
            self.v = [0.0; 3];
            self.a = [0.0; 3];
            return;
        }
        for i in 0..3 {
            self.v[i] += a[i] * h;
            self.p[i] += self.v[i] * h;
        }
        if self.p[2] > 0.0 {
            // Touchdown: the ground stops it.
            self.p[2] = 0.0;
            self.v = [0.0; 3];
        }
        self.a = a;
    }
}

pub fn speed(v: V3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    const FRAME: Airframe = Airframe { mass: 3.35, drag: 0.67, tau: 0.15, tau_z: 0.05 };

    #[test]
    fn hover_thrust_holds_and_no_thrust_falls_to_the_ground() {
        let mut v = Vehicle::hovering(FRAME, [0.0, 0.0, -10.0]);
        for _ in 0..1000 {
            v.step([0.0, 0.0, -HOVER_THRUST], [0.0; 3], 0.004);
        }
        assert!((v.p[2] + 10.0).abs() < 1e-9 && speed(v.v) < 1e-9);
        for _ in 0..2000 {
            v.step([0.0; 3], [0.0; 3], 0.004);
        }
        assert_eq!(v.p[2], 0.0);
        assert!(v.on_the_ground() && speed(v.v) == 0.0);
    }

    #[test]
    fn coasting_loses_speed_to_drag_and_wind_carries_a_level_vehicle() {
        let mut v = Vehicle::hovering(FRAME, [0.0, 0.0, -10.0]);
        v.v = [10.0, 0.0, 0.0];
        for _ in 0..250 {
            v.step([0.0, 0.0, -HOVER_THRUST], [0.0; 3], 0.004);
        }
        // The paper's model: 0.2 of the speed per second.
        assert!((v.v[0] - 10.0 * (-0.2f64).exp()).abs() < 0.02, "{}", v.v[0]);
        let mut v = Vehicle::hovering(FRAME, [0.0, 0.0, -10.0]);
        for _ in 0..(60.0 / 0.004) as usize {
            v.step([0.0, 0.0, -HOVER_THRUST], [3.0, 0.0, 0.0], 0.004);
        }
        assert!((v.v[0] - 3.0).abs() < 0.01, "drifts at the wind's speed: {:?}", v.v);
    }

    #[test]
    fn the_thrust_lags_its_setpoint() {
        let mut v = Vehicle::hovering(FRAME, [0.0, 0.0, -10.0]);
        v.step([0.5, 0.0, -HOVER_THRUST], [0.0; 3], 0.004);
        assert!(v.thrust[0] < 0.5 * 0.05, "{:?}", v.thrust);
        for _ in 0..(0.15 / 0.004) as usize {
            v.step([0.5, 0.0, -HOVER_THRUST], [0.0; 3], 0.004);
        }
        assert!((v.thrust[0] / 0.5 - (1.0 - (-1.0f64).exp())).abs() < 0.05, "one time constant: {:?}", v.thrust);
    }
}
