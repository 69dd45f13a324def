//! Frame conversions between PX4's local NED frame and the scenario's ENU frame.
//!
//! `--origin X,Y,Z` gives the scenario (ENU) coordinates of PX4's local origin:
//! `x_enu = y_ned + ox`, `y_enu = x_ned + oy`, `z_enu = -z_ned + oz`. Vectors (velocity,
//! acceleration) swap and flip the same way without the origin. Yaw: NED yaw is clockwise from
//! north, ENU yaw counter-clockwise from east, so `yaw_enu = pi/2 - yaw_ned`.

use std::f64::consts::{FRAC_PI_2, PI};

/// Scenario coordinates of PX4's local origin [m, ENU].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Origin(pub [f64; 3]);

impl Origin {
    /// A local NED position [m] in scenario ENU [m].
    pub fn ned_to_enu(&self, p: [f64; 3]) -> [f64; 3] {
        [p[1] + self.0[0], p[0] + self.0[1], -p[2] + self.0[2]]
    }

    /// A scenario ENU position [m] in local NED [m].
    pub fn enu_to_ned(&self, p: [f64; 3]) -> [f64; 3] {
        [p[1] - self.0[1], p[0] - self.0[0], -(p[2] - self.0[2])]
    }
}

/// A vector (velocity, acceleration) from NED to ENU.
pub fn vec_ned_to_enu(v: [f64; 3]) -> [f64; 3] {
    [v[1], v[0], -v[2]]
}

/// A vector (velocity, acceleration) from ENU to NED.
pub fn vec_enu_to_ned(v: [f64; 3]) -> [f64; 3] {
    [v[1], v[0], -v[2]]
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI
    } else if a <= -PI {
        a += 2.0 * PI
    }
    a
}

/// NED yaw (clockwise from north) to ENU yaw (counter-clockwise from east), both [rad].
pub fn yaw_ned_to_enu(yaw: f64) -> f64 {
    wrap_pi(FRAC_PI_2 - yaw)
}

/// ENU yaw to NED yaw [rad] (the map is its own inverse).
pub fn yaw_enu_to_ned(yaw: f64) -> f64 {
    wrap_pi(FRAC_PI_2 - yaw)
}

/// Rotates `v` by the unit quaternion `q = [w, x, y, z]` (MAVLink order): with PX4's ODOMETRY
/// `q` (body FRD to local NED) this turns a body-frame velocity into a local NED one.
pub fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    // v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z).
    let u = [x, y, z];
    let c1 = cross(u, v);
    let c2 = cross(u, c1);
    [v[0] + 2.0 * (w * c1[0] + c2[0]), v[1] + 2.0 * (w * c1[1] + c2[1]), v[2] + 2.0 * (w * c1[2] + c2[2])]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Yaw [rad] of `q = [w, x, y, z]` (body to NED): the heading, clockwise from north.
pub fn yaw_of(q: [f64; 4]) -> f64 {
    let [w, x, y, z] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// The quaternion `[w, x, y, z]` of a level attitude with NED yaw `yaw` [rad].
pub fn quat_from_yaw(yaw: f64) -> [f64; 4] {
    [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9)
    }

    #[test]
    fn positions_round_trip_with_an_origin() {
        let o = Origin([60.0, 230.0, 10.0]);
        // 5 m north, 2 m east, 3 m up of PX4's origin.
        let ned = [5.0, 2.0, -3.0];
        let enu = o.ned_to_enu(ned);
        assert!(close(enu, [62.0, 235.0, 13.0]), "{enu:?}");
        assert!(close(o.enu_to_ned(enu), ned));
        assert!(close(vec_ned_to_enu([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0]));
        assert!(close(vec_enu_to_ned(vec_ned_to_enu([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0]));
    }

    #[test]
    fn yaw_conventions() {
        // Facing north: NED yaw 0, ENU yaw pi/2; facing east: NED pi/2, ENU 0.
        assert!((yaw_ned_to_enu(0.0) - FRAC_PI_2).abs() < 1e-12);
        assert!(yaw_ned_to_enu(FRAC_PI_2).abs() < 1e-12);
        for y in [-3.0, -1.0, 0.0, 0.5, 2.0, 3.1] {
            assert!((yaw_enu_to_ned(yaw_ned_to_enu(y)) - y).abs() < 1e-12);
            assert!((yaw_of(quat_from_yaw(y)) - y).abs() < 1e-12);
        }
    }

    #[test]
    fn body_velocity_rotates_into_ned() {
        // Heading east (NED yaw pi/2), flying forward at 3 m/s: NED velocity is 3 m/s east.
        let q = quat_from_yaw(FRAC_PI_2);
        assert!(close(rotate(q, [3.0, 0.0, 0.0]), [0.0, 3.0, 0.0]));
        assert!(close(rotate(q, [0.0, 0.0, -1.0]), [0.0, 0.0, -1.0]));
    }
}
