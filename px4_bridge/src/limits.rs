//! The vehicle's motion limits (PX4's multicopter position-control parameters) and what the
//! bridge does with them: the setpoints' feed-forward is kept inside them, holds brake within them,
//! and they are published once on `sar/vehicle_limits` for the planner.
//!
//! Why the feed-forward must stay inside: PX4's position controller
//! (`PositionControl::_positionControl` / `_velocityControl`) adds the velocity setpoint to its
//! position P term and only then clips the horizontal norm at `MPC_XY_VEL_MAX` and the vertical at
//! `MPC_Z_VEL_MAX_UP` / `_DN`; the acceleration setpoint is added to the velocity loop's output
//! unfiltered, and the resulting thrust is clipped at `MPC_TILTMAX_AIR`. A plan faster or harder
//! than the vehicle is then flown clipped, off the plan's path, without anyone saying so.

use interfaces::{limit_bits, LimitsSource, VehicleLimitsSample, LAYOUT_VERSION};

use crate::interp::Kinematic;

/// Standard gravity [m/s^2] (PX4's `CONSTANTS_ONE_G`).
pub const G: f64 = 9.80665;

/// The parameters read, in the order they are asked for.
pub const PARAMS: [&str; 5] = ["MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP", "MPC_Z_VEL_MAX_DN", "MPC_TILTMAX_AIR", "MPC_ACC_HOR_MAX"];

/// PX4's default `MPC_ACC_DOWN_MAX` [m/s^2], the vertical braking bound of the holds (not read:
/// PX4's vertical acceleration limits are not part of the limits sample).
pub const VERTICAL_BRAKE_MPS2: f64 = 3.0;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleLimits {
    pub source: LimitsSource,
    /// `MPC_XY_VEL_MAX` [m/s].
    pub xy_speed: f64,
    /// `MPC_Z_VEL_MAX_UP` [m/s].
    pub climb: f64,
    /// `MPC_Z_VEL_MAX_DN` [m/s], positive.
    pub sink: f64,
    /// `MPC_TILTMAX_AIR` [deg].
    pub tilt_deg: f64,
    /// `MPC_ACC_HOR_MAX` [m/s^2] (unknown with `--assume-limits`).
    pub acc_hor: Option<f64>,
}

impl VehicleLimits {
    /// From the values of [`PARAMS`] (in that order); `Err` names what is missing or implausible.
    pub fn from_params(values: [Option<f64>; 5]) -> Result<Self, String> {
        let missing: Vec<&str> = PARAMS.iter().zip(values).filter(|(_, v)| v.is_none()).map(|(n, _)| *n).collect();
        if !missing.is_empty() {
            return Err(format!("no answer for {}", missing.join(", ")));
        }
        let [xy, up, dn, tilt, acc] = values.map(|v| v.unwrap_or(0.0));
        let l = VehicleLimits { source: LimitsSource::Vehicle, xy_speed: xy, climb: up, sink: dn, tilt_deg: tilt, acc_hor: Some(acc) };
        l.check()?;
        Ok(l)
    }

    /// `--assume-limits XY,UP,DN,TILT_DEG`.
    pub fn assumed(v: [f64; 4]) -> Result<Self, String> {
        let l = VehicleLimits { source: LimitsSource::Assumed, xy_speed: v[0], climb: v[1], sink: v[2], tilt_deg: v[3], acc_hor: None };
        l.check()?;
        Ok(l)
    }

    fn check(&self) -> Result<(), String> {
        let s = self.sample(0);
        interfaces::validate::validate_limits(
            &VehicleLimitsSample { monotonic_ns: interfaces::monotonic_ns(), ..s },
            interfaces::monotonic_ns(),
        )
        .map_err(|r| format!("implausible limits ({}): {self:?}", r.as_str()))
    }

    /// The largest horizontal acceleration the vehicle can produce at its tilt limit [m/s^2].
    pub fn tilt_accel(&self) -> f64 {
        G * self.tilt_deg.to_radians().tan()
    }

    /// The horizontal deceleration of the bridge's holds [m/s^2]: the smaller of `g tan(tilt)`
    /// (what the airframe can do) and `MPC_ACC_HOR_MAX` (what PX4's own auto modes brake with, so
    /// the bridge's hold is no harder than the AUTO.LOITER it hands over to).
    pub fn brake_decel(&self) -> f64 {
        self.acc_hor.map_or(self.tilt_accel(), |a| a.min(self.tilt_accel()))
    }

    /// Cuts the feed-forward of `k` (ENU) to the limits; true if anything was cut. Position
    /// is left alone (PX4 follows it with its own P term and limits).
    pub fn clamp_feed_forward(&self, k: &mut Kinematic) -> bool {
        let mut cut = false;
        cut |= clamp_norm2(&mut k.velocity, self.xy_speed);
        let vz = k.velocity[2].clamp(-self.sink, self.climb);
        cut |= vz != k.velocity[2];
        k.velocity[2] = vz;
        cut |= clamp_norm2(&mut k.acceleration, self.tilt_accel());
        cut
    }

    /// The sample published on `sar/vehicle_limits`.
    pub fn sample(&self, monotonic_ns: u64) -> VehicleLimitsSample {
        let mut s = VehicleLimitsSample {
            layout_version: LAYOUT_VERSION,
            source: self.source as u32,
            monotonic_ns,
            known_mask: limit_bits::HORIZONTAL_SPEED | limit_bits::CLIMB_SPEED | limit_bits::SINK_SPEED | limit_bits::TILT,
            reserved: 0,
            horizontal_speed_max_mps: self.xy_speed,
            climb_speed_max_mps: self.climb,
            sink_speed_max_mps: self.sink,
            tilt_max_deg: self.tilt_deg,
            horizontal_accel_max_mps2: 0.0,
        };
        if let Some(a) = self.acc_hor {
            s.known_mask |= limit_bits::HORIZONTAL_ACCEL;
            s.horizontal_accel_max_mps2 = a;
        }
        s
    }

    pub fn report(&self, published: bool) -> runtime::run_report::bridge::LimitsReport {
        runtime::run_report::bridge::LimitsReport {
            source: self.source,
            horizontal_speed_max_mps: self.xy_speed,
            climb_speed_max_mps: self.climb,
            sink_speed_max_mps: self.sink,
            tilt_max_deg: self.tilt_deg,
            horizontal_accel_max_mps2: self.acc_hor,
            braking_decel_mps2: self.brake_decel(),
            published,
        }
    }
}

/// Scales the horizontal (x, y) part of `v` down to norm `max`; true if it was longer.
fn clamp_norm2(v: &mut [f64; 3], max: f64) -> bool {
    let n = v[0].hypot(v[1]);
    if n > max && n > 0.0 {
        v[0] *= max / n;
        v[1] *= max / n;
        true
    } else {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn px4_defaults() -> VehicleLimits {
        // PX4's defaults: 12 m/s, 3 m/s up, 1.5 m/s down (MPC_Z_VEL_MAX_DN 1.5 since 1.14), 45 deg, 5 m/s^2.
        VehicleLimits::from_params([Some(12.0), Some(3.0), Some(1.5), Some(45.0), Some(5.0)]).unwrap()
    }

    #[test]
    fn the_feed_forward_is_cut_to_the_limits_and_keeps_its_direction() {
        let l = px4_defaults();
        let mut k = Kinematic { position: [1.0, 2.0, 3.0], velocity: [15.0, 15.0, 4.0], acceleration: [20.0, 0.0, -1.0] };
        assert!(l.clamp_feed_forward(&mut k));
        assert!((k.velocity[0].hypot(k.velocity[1]) - 12.0).abs() < 1e-9);
        assert!((k.velocity[0] - k.velocity[1]).abs() < 1e-12, "the direction is kept");
        assert_eq!(k.velocity[2], 3.0, "climb cut to MPC_Z_VEL_MAX_UP");
        assert!((k.acceleration[0] - G).abs() < 1e-9, "g tan(45 deg) = g");
        assert_eq!(k.acceleration[2], -1.0, "vertical acceleration untouched");
        assert_eq!(k.position, [1.0, 2.0, 3.0]);
        let mut sink = Kinematic { velocity: [0.0, 0.0, -5.0], ..Default::default() };
        assert!(l.clamp_feed_forward(&mut sink));
        assert_eq!(sink.velocity[2], -1.5);
        let mut fine = Kinematic { velocity: [5.0, -5.0, 1.0], acceleration: [2.0, 2.0, 0.0], ..Default::default() };
        let before = fine;
        assert!(!l.clamp_feed_forward(&mut fine));
        assert_eq!(fine, before);
    }

    #[test]
    fn missing_or_implausible_parameters_are_no_limits() {
        let e = VehicleLimits::from_params([Some(12.0), None, Some(1.5), Some(45.0), None]).unwrap_err();
        assert!(e.contains("MPC_Z_VEL_MAX_UP") && e.contains("MPC_ACC_HOR_MAX"), "{e}");
        assert!(VehicleLimits::from_params([Some(12.0), Some(3.0), Some(1.5), Some(95.0), Some(5.0)]).is_err(), "tilt 95 deg");
        assert!(VehicleLimits::from_params([Some(-1.0), Some(3.0), Some(1.5), Some(45.0), Some(5.0)]).is_err());
        let a = VehicleLimits::assumed([10.0, 2.0, 1.0, 30.0]).unwrap();
        let s = a.sample(interfaces::monotonic_ns());
        assert_eq!(s.known_mask & limit_bits::HORIZONTAL_ACCEL, 0);
        assert_eq!(s.source, LimitsSource::Assumed as u32);
        interfaces::validate::validate_limits(&s, interfaces::monotonic_ns()).unwrap();
        let v = px4_defaults().sample(interfaces::monotonic_ns());
        assert_eq!(v.known_mask, limit_bits::ALL);
        // Braking: the smaller of g tan(tilt) and MPC_ACC_HOR_MAX.
        assert_eq!(px4_defaults().brake_decel(), 5.0);
        assert!((a.brake_decel() - G * 30f64.to_radians().tan()).abs() < 1e-9);
    }
}
