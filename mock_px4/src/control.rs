//! PX4's multicopter position controller, as `mc_pos_control` runs it in OFFBOARD and the auto
//! modes (`src/modules/mc_pos_control/PositionControl/PositionControl.cpp` and
//! `ControlMath.cpp`, PX4 v1.14 and later):
//!
//! 1. Position P loop: `vel_sp = vel_ff + MPC_{XY,Z}_P (pos_sp - pos)` (an axis with no position
//!    setpoint, NaN, has no P term; one with neither has a zero velocity setpoint, as PX4's
//!    `addIfNotNan` leaves it). The horizontal part is capped at `MPC_XY_VEL_MAX` giving the
//!    position error priority over the feed-forward (`ControlMath::constrainXY`); the vertical at
//!    `MPC_Z_VEL_MAX_UP` (climb) / `MPC_Z_VEL_MAX_DN` (sink).
//! 2. Velocity PID: `acc = P (vel_sp - vel) + I + D(-vel_dot)`, the `MPC_*_VEL_{P,I,D}_ACC` gains,
//!    added to the acceleration feed-forward of the setpoint as it came (unfiltered, unlimited:
//!    PX4 adds it before the tilt limit).
//! 3. Acceleration to thrust: body z from `(-ax, -ay, g)` (horizontal and vertical decoupled,
//!    `MPC_ACC_DECOUPLE`), its tilt capped at `MPC_TILTMAX_AIR`, the collective thrust scaled by
//!    the hover thrust; vertical thrust saturated first keeping `MPC_THR_XY_MARG` for horizontal
//!    control, then the horizontal part within `MPC_THR_MAX`.
//! 4. Anti-windup: the vertical integrator stops when the thrust saturates, the horizontal one
//!    tracks the produced acceleration (`arw_gain = 2 / P`); the vertical integral is held within
//!    ±g.
//!
//! At hover thrust the tilt limit caps horizontal acceleration at `g tan(MPC_TILTMAX_AIR)`.

use crate::params::Params;

pub const G: f64 = 9.80665;

pub type V3 = [f64; 3];

/// The setpoint the controller tracks, NED; NaN components are not controlled (PX4's convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlSetpoint {
    pub pos: V3,
    pub vel: V3,
    pub acc: V3,
}

impl ControlSetpoint {
    pub const NONE: ControlSetpoint = ControlSetpoint { pos: [f64::NAN; 3], vel: [f64::NAN; 3], acc: [f64::NAN; 3] };

    pub fn hold(p: V3) -> Self {
        ControlSetpoint { pos: p, vel: [0.0; 3], ..Self::NONE }
    }

    pub fn velocity(v: V3) -> Self {
        ControlSetpoint { vel: v, ..Self::NONE }
    }
}

/// The gains and limits, read from the parameters on each update (so a PARAM_SET acts at once).
#[derive(Clone, Copy, Debug)]
pub struct Gains {
    pub pos_p: V3,
    pub vel_p: V3,
    pub vel_i: V3,
    pub vel_d: V3,
    pub vel_max_xy: f64,
    pub vel_max_up: f64,
    pub vel_max_dn: f64,
    pub tilt_max: f64,
    pub hover_thrust: f64,
    pub thr_min: f64,
    pub thr_max: f64,
    pub thr_xy_margin: f64,
}

impl Gains {
    pub fn from_params(p: &Params) -> Self {
        let xy = |n: &str| p.get(n);
        Gains {
            pos_p: [xy("MPC_XY_P"), xy("MPC_XY_P"), p.get("MPC_Z_P")],
            vel_p: [xy("MPC_XY_VEL_P_ACC"), xy("MPC_XY_VEL_P_ACC"), p.get("MPC_Z_VEL_P_ACC")],
            vel_i: [xy("MPC_XY_VEL_I_ACC"), xy("MPC_XY_VEL_I_ACC"), p.get("MPC_Z_VEL_I_ACC")],
            vel_d: [xy("MPC_XY_VEL_D_ACC"), xy("MPC_XY_VEL_D_ACC"), p.get("MPC_Z_VEL_D_ACC")],
            vel_max_xy: p.get("MPC_XY_VEL_MAX"),
            vel_max_up: p.get("MPC_Z_VEL_MAX_UP"),
            vel_max_dn: p.get("MPC_Z_VEL_MAX_DN"),
            tilt_max: p.get("MPC_TILTMAX_AIR").to_radians(),
            hover_thrust: p.get("MPC_THR_HOVER").clamp(0.1, 0.8),
            thr_min: p.get("MPC_THR_MIN"),
            thr_max: p.get("MPC_THR_MAX"),
            thr_xy_margin: p.get("MPC_THR_XY_MARG"),
        }
    }
}

/// What one update produced (kept for the report and the tests).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlOutput {
    /// Normalised thrust vector, NED (hover: `[0, 0, -hover_thrust]`).
    pub thrust: V3,
    /// The velocity setpoint after the limits [m/s].
    pub vel_sp: V3,
    /// The acceleration setpoint (feed-forward + PID) [m/s^2].
    pub acc_sp: V3,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct PositionControl {
    pub vel_int: V3,
}

impl PositionControl {
    pub fn reset(&mut self) {
        self.vel_int = [0.0; 3];
    }

    /// One update of `dt` seconds from the state (`pos`, `vel`, the velocity derivative `vel_dot`).
    pub fn update(&mut self, k: &Gains, sp: &ControlSetpoint, pos: V3, vel: V3, vel_dot: V3, dt: f64) -> ControlOutput {
        // Position control.
        let mut vel_sp = sp.vel;
        let mut vel_sp_position = [0.0; 3];
        for i in 0..3 {
            let p = (sp.pos[i] - pos[i]) * k.pos_p[i];
            add_if_not_nan(&mut vel_sp[i], p);
            vel_sp_position[i] = if p.is_finite() { p } else { 0.0 };
        }
        // An axis with neither a position nor a velocity setpoint stays NaN (not controlled): PX4's
        // constrainXY propagates the NaN, the velocity PID then adds nothing to the acceleration.
        if vel_sp[0].is_finite() && vel_sp[1].is_finite() {
            let ff = [vel_sp[0] - vel_sp_position[0], vel_sp[1] - vel_sp_position[1]];
            let xy = constrain_xy([vel_sp_position[0], vel_sp_position[1]], ff, k.vel_max_xy);
            vel_sp[0] = xy[0];
            vel_sp[1] = xy[1];
        }
        vel_sp[2] = vel_sp[2].clamp(-k.vel_max_up, k.vel_max_dn);

        // Velocity control.
        self.vel_int[2] = self.vel_int[2].clamp(-G, G);
        let mut vel_error = [0.0; 3];
        let mut acc_sp = sp.acc;
        for i in 0..3 {
            vel_error[i] = vel_sp[i] - vel[i];
            let pid = vel_error[i] * k.vel_p[i] + self.vel_int[i] - vel_dot[i] * k.vel_d[i];
            add_if_not_nan(&mut acc_sp[i], pid);
            // PX4 refuses a setpoint that leaves an axis without any control; the mock flies it level.
            if !acc_sp[i].is_finite() {
                acc_sp[i] = 0.0;
            }
        }
        let mut thr = acceleration_control(k, acc_sp);

        // Vertical anti-windup.
        if (thr[2] >= -k.thr_min && vel_error[2] >= 0.0) || (thr[2] <= -k.thr_max && vel_error[2] <= 0.0) {
            vel_error[2] = 0.0;
        }
        // Vertical priority, keeping a horizontal margin.
        let thr_xy_norm = thr[0].hypot(thr[1]);
        let thr_max_sq = k.thr_max * k.thr_max;
        let allocated_xy = thr_xy_norm.min(k.thr_xy_margin);
        let thr_z_max_sq = thr_max_sq - allocated_xy * allocated_xy;
        thr[2] = thr[2].max(-thr_z_max_sq.max(0.0).sqrt());
        let thr_max_xy_sq = thr_max_sq - thr[2] * thr[2];
        let thr_max_xy = if thr_max_xy_sq > 0.0 { thr_max_xy_sq.sqrt() } else { 0.0 };
        if thr_xy_norm > thr_max_xy {
            thr[0] *= thr_max_xy / thr_xy_norm;
            thr[1] *= thr_max_xy / thr_xy_norm;
        }
        // Horizontal tracking anti-windup (Rundqwist).
        let produced = [thr[0] * G / k.hover_thrust, thr[1] * G / k.hover_thrust];
        let arw_gain = 2.0 / k.vel_p[0];
        let asp = [acc_sp[0], acc_sp[1]];
        let limited =
            if asp[0] * asp[0] + asp[1] * asp[1] > produced[0] * produced[0] + produced[1] * produced[1] { produced } else { asp };
        vel_error[0] -= arw_gain * (asp[0] - limited[0]);
        vel_error[1] -= arw_gain * (asp[1] - limited[1]);
        for i in 0..3 {
            let e = if vel_error[i].is_finite() { vel_error[i] } else { 0.0 };
            self.vel_int[i] += e * k.vel_i[i] * dt;
        }
        ControlOutput { thrust: thr, vel_sp, acc_sp }
    }
}

/// PX4's `_accelerationControl` with horizontal and vertical decoupled (the default).
fn acceleration_control(k: &Gains, acc: V3) -> V3 {
    let mut body_z = normalized([-acc[0], -acc[1], G]);
    limit_tilt(&mut body_z, k.tilt_max);
    let thrust_ned_z = acc[2] * (k.hover_thrust / G) - k.hover_thrust;
    let cos = body_z[2].max(1e-6);
    let collective = (thrust_ned_z / cos).min(-k.thr_min);
    // PX4's body_z points up (-thrust direction): thrust = body_z * collective (collective < 0).
    [body_z[0] * collective, body_z[1] * collective, body_z[2] * collective]
}

/// `ControlMath::limitTilt` about the world's z axis.
fn limit_tilt(body_unit: &mut V3, max_angle: f64) {
    let dot = body_unit[2];
    let angle = dot.clamp(-1.0, 1.0).acos().min(max_angle);
    let mut rej = [body_unit[0], body_unit[1], 0.0];
    if rej[0] * rej[0] + rej[1] * rej[1] < f64::EPSILON {
        rej[0] = 1.0;
    }
    let r = normalized(rej);
    *body_unit = [angle.sin() * r[0], angle.sin() * r[1], angle.cos()];
}

/// `ControlMath::constrainXY`: `v0 + v1` within `max`, `v0` (the position error) first.
pub fn constrain_xy(v0: [f64; 2], v1: [f64; 2], max: f64) -> [f64; 2] {
    let n = |v: [f64; 2]| v[0].hypot(v[1]);
    let unit = |v: [f64; 2]| {
        let l = n(v);
        if l > 0.0 {
            [v[0] / l, v[1] / l]
        } else {
            [0.0, 0.0]
        }
    };
    let sum = [v0[0] + v1[0], v0[1] + v1[1]];
    if n(sum) <= max {
        sum
    } else if n(v0) >= max || n([v1[0] - v0[0], v1[1] - v0[1]]) < 0.001 {
        // The position error alone exceeds the limit, or the two point the same way.
        let u = unit(v0);
        [u[0] * max, u[1] * max]
    } else if n(v0) < 0.001 {
        let u = unit(v1);
        [u[0] * max, u[1] * max]
    } else {
        let u1 = unit(v1);
        let m = u1[0] * v0[0] + u1[1] * v0[1];
        let c = v0[0] * v0[0] + v0[1] * v0[1] - max * max;
        let s = -m + (m * m - c).sqrt();
        [v0[0] + u1[0] * s, v0[1] + u1[1] * s]
    }
}

fn add_if_not_nan(sp: &mut f64, add: f64) {
    if sp.is_finite() && add.is_finite() {
        *sp += add;
    } else if !sp.is_finite() {
        *sp = add;
    }
}

pub fn norm(v: V3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

pub fn normalized(v: V3) -> V3 {
    let l = norm(v);
    if l > 0.0 {
        [v[0] / l, v[1] / l, v[2] / l]
    } else {
        [0.0, 0.0, 1.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Airframe, Vehicle};

    fn gains(set: &[(&str, f64)]) -> (Params, Gains) {
        let mut p = Params::default();
        for (n, v) in set {
            assert!(p.set(n, *v));
        }
        let g = Gains::from_params(&p);
        (p, g)
    }

    /// Flies the controller on the plant for `secs`, calling `f` after each 4 ms step.
    fn fly(k: &Gains, v: &mut Vehicle, wind: V3, secs: f64, mut sp: impl FnMut(f64) -> ControlSetpoint, mut f: impl FnMut(f64, &Vehicle)) {
        let mut c = PositionControl::default();
        let h = 0.004;
        for n in 0..(secs / h) as usize {
            let t = n as f64 * h;
            let out = c.update(k, &sp(t), v.p, v.v, v.a, h);
            v.step(out.thrust, wind, h);
            f(t + h, v);
        }
    }

    fn airframe() -> Airframe {
        Airframe { mass: 3.35, drag: 0.67, tau: 0.15, tau_z: 0.05 }
    }

    #[test]
    fn a_far_setpoint_is_chased_at_the_velocity_limits() {
        let (_, k) = gains(&[("MPC_XY_VEL_MAX", 9.0), ("MPC_Z_VEL_MAX_UP", 2.5), ("MPC_Z_VEL_MAX_DN", 1.2)]);
        let mut v = Vehicle::hovering(airframe(), [0.0, 0.0, -50.0]);
        let (mut vxy, mut up) = (0.0f64, 0.0f64);
        fly(
            &k,
            &mut v,
            [0.0; 3],
            30.0,
            |_| ControlSetpoint::hold([300.0, 100.0, -100.0]),
            |_, v| {
                vxy = vxy.max(v.v[0].hypot(v.v[1]));
                up = up.max(-v.v[2]);
            },
        );
        // The velocity setpoint is capped exactly; the flown velocity overshoots it by a few per cent, as
        // PX4's PI velocity loop does.
        assert!(vxy > 8.5 && vxy < 9.0 * 1.05, "horizontal {vxy}");
        assert!(up > 2.3 && up < 2.5 * 1.08, "climb {up}");
        let mut v = Vehicle::hovering(airframe(), [0.0, 0.0, -100.0]);
        let mut dn = 0.0f64;
        fly(&k, &mut v, [0.0; 3], 20.0, |_| ControlSetpoint::hold([0.0, 0.0, -10.0]), |_, v| dn = dn.max(v.v[2]));
        assert!(dn > 1.1 && dn < 1.2 * 1.08, "sink {dn}");
        eprintln!("flown: {vxy:.3} {up:.3} {dn:.3} m/s");
    }

    #[test]
    fn the_tilt_limit_caps_the_acceleration() {
        // A huge feed-forward acceleration: at 30 degrees the most is g tan(30) at hover thrust.
        let (_, k) = gains(&[("MPC_TILTMAX_AIR", 30.0)]);
        let mut v = Vehicle::hovering(airframe(), [0.0, 0.0, -50.0]);
        let mut a_max = 0.0f64;
        fly(
            &k,
            &mut v,
            [0.0; 3],
            1.5,
            |_| ControlSetpoint { acc: [30.0, 0.0, 0.0], vel: [f64::NAN, f64::NAN, 0.0], pos: [f64::NAN, f64::NAN, -50.0] },
            // What the thrust gives (the drag of the speed gained is not the limit's).
            |_, v| a_max = a_max.max(v.thrust[0].hypot(v.thrust[1]) * G / crate::plant::HOVER_THRUST),
        );
        let limit = G * 30f64.to_radians().tan();
        assert!(a_max > 0.95 * limit && a_max < 1.03 * limit, "{a_max} vs {limit}");
    }

    #[test]
    fn a_moving_setpoint_with_feed_forward_is_tracked() {
        let (_, k) = gains(&[]);
        // Start on the trajectory, at its speed: a circle of 20 m radius at 4 m/s.
        let (r, w) = (20.0, 0.2);
        let traj = |t: f64| ControlSetpoint {
            pos: [r * (w * t).cos(), r * (w * t).sin(), -20.0],
            vel: [-r * w * (w * t).sin(), r * w * (w * t).cos(), 0.0],
            acc: [-r * w * w * (w * t).cos(), -r * w * w * (w * t).sin(), 0.0],
        };
        let mut v = Vehicle::hovering(airframe(), [r, 0.0, -20.0]);
        v.v = [0.0, r * w, 0.0];
        let mut err = 0.0f64;
        fly(&k, &mut v, [0.0; 3], 30.0, traj, |t, v| {
            if t > 5.0 {
                let s = traj(t);
                err = err.max(norm([v.p[0] - s.pos[0], v.p[1] - s.pos[1], v.p[2] - s.pos[2]]));
            }
        });
        assert!(err < 0.5, "tracking error {err} m");
        // Without the feed-forward the same trajectory lags by metres.
        let mut v = Vehicle::hovering(airframe(), [r, 0.0, -20.0]);
        v.v = [0.0, r * w, 0.0];
        let mut lag = 0.0f64;
        fly(
            &k,
            &mut v,
            [0.0; 3],
            30.0,
            |t| ControlSetpoint { vel: [f64::NAN; 3], acc: [f64::NAN; 3], ..traj(t) },
            |t, v| {
                if t > 5.0 {
                    let s = traj(t);
                    lag = lag.max(norm([v.p[0] - s.pos[0], v.p[1] - s.pos[1], v.p[2] - s.pos[2]]));
                }
            },
        );
        assert!(lag > 2.0 * err.max(0.5), "without feed-forward {lag} m");
    }

    #[test]
    fn the_integrator_holds_position_in_wind() {
        let (_, k) = gains(&[]);
        let mut v = Vehicle::hovering(airframe(), [0.0, 0.0, -20.0]);
        let mut worst_late = 0.0f64;
        let mut c = PositionControl::default();
        let h = 0.004;
        for n in 0..(60.0 / h) as usize {
            let out = c.update(&k, &ControlSetpoint::hold([0.0, 0.0, -20.0]), v.p, v.v, v.a, h);
            v.step(out.thrust, [3.0, 0.0, 0.0], h);
            if n as f64 * h > 40.0 {
                worst_late = worst_late.max(norm([v.p[0], v.p[1], v.p[2] + 20.0]));
            }
        }
        assert!(worst_late < 0.05, "{worst_late} m off after 40 s in 3 m/s wind");
        // The wind's drag is what the integral fights: 3 m/s x drag / mass.
        let expected = -3.0 * 0.67 / 3.35;
        assert!((c.vel_int[0] - expected).abs() < 0.1 * expected.abs(), "integral {:?} vs {expected}", c.vel_int);
        // Without it (I = 0) the wind pushes the vehicle off by a P-only error.
        let (_, k0) = gains(&[("MPC_XY_VEL_I_ACC", 0.0)]);
        let mut v = Vehicle::hovering(airframe(), [0.0, 0.0, -20.0]);
        let mut c = PositionControl::default();
        for _ in 0..(40.0 / h) as usize {
            let out = c.update(&k0, &ControlSetpoint::hold([0.0, 0.0, -20.0]), v.p, v.v, v.a, h);
            v.step(out.thrust, [3.0, 0.0, 0.0], h);
        }
        assert!(v.p[0] > 0.2, "P only: {:?}", v.p);
    }

    #[test]
    fn constrain_xy_gives_the_position_error_priority() {
        assert_eq!(constrain_xy([3.0, 0.0], [0.0, 0.0], 5.0), [3.0, 0.0]);
        assert_eq!(constrain_xy([10.0, 0.0], [0.0, 10.0], 5.0), [5.0, 0.0]);
        let v = constrain_xy([3.0, 0.0], [0.0, 10.0], 5.0);
        assert!((v[0] - 3.0).abs() < 1e-9 && (v[1] - 4.0).abs() < 1e-9, "{v:?}");
    }
}
