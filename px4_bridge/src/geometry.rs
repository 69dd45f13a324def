//! The scenario's geometry the bridge holds the vehicle to (scenario ENU): the bounds, the z floor,
//! the start, and the map's keep-out boxes. Before the takeover the vehicle must be inside the
//! bounds, above the floor, near the start and outside every keep-out box grown by the margin; in
//! flight every setpoint is clamped into the bounds and above the floor.

use interfaces::WireBox;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// [min, max] [m, ENU].
    pub bounds_min: [f64; 3],
    pub bounds_max: [f64; 3],
    /// Lowest setpoint altitude [m, ENU z].
    pub z_floor: f64,
    pub start: [f64; 3],
    /// Largest distance from `start` at the takeover [m].
    pub start_tolerance_m: f64,
    /// Keep-out boxes are grown by this much [m].
    pub safety_margin_m: f64,
}

/// Why a position is not a place to take over from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Violation {
    OutOfBounds,
    BelowFloor,
    InKeepOut,
    OffStart,
}

impl Geometry {
    /// `bounds` as XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX; the floor defaults to ZMIN + 1 m (clear of the
    /// ground the scenario's box usually starts at).
    pub fn new(bounds: [f64; 6], z_floor: Option<f64>, start: [f64; 3], start_tolerance_m: f64, safety_margin_m: f64) -> Self {
        Geometry {
            bounds_min: [bounds[0], bounds[1], bounds[2]],
            bounds_max: [bounds[3], bounds[4], bounds[5]],
            z_floor: z_floor.unwrap_or(bounds[2] + 1.0),
            start,
            start_tolerance_m,
            safety_margin_m,
        }
    }

    /// The takeover check of `p` against the geometry and `keep_out`: `Err` with the sentence.
    pub fn check_takeover(&self, p: [f64; 3], keep_out: &[WireBox]) -> Result<(), (Violation, String)> {
        let at = |p: [f64; 3]| format!("({:.1}, {:.1}, {:.1})", p[0], p[1], p[2]);
        if (0..3).any(|i| p[i] < self.bounds_min[i] || p[i] > self.bounds_max[i]) {
            let msg = format!("the vehicle at {} is outside the bounds {} - {}", at(p), at(self.bounds_min), at(self.bounds_max));
            return Err((Violation::OutOfBounds, msg));
        }
        if p[2] < self.z_floor {
            return Err((Violation::BelowFloor, format!("the vehicle at {} is below the z floor {:.1} m", at(p), self.z_floor)));
        }
        let m = self.safety_margin_m;
        if let Some(b) = keep_out.iter().find(|b| (0..3).all(|i| p[i] >= b.min[i] - m && p[i] <= b.max[i] + m)) {
            let msg = format!("the vehicle at {} is inside the keep-out box {} - {} grown by {m} m", at(p), at(b.min), at(b.max));
            return Err((Violation::InKeepOut, msg));
        }
        let d = (0..3).map(|i| (p[i] - self.start[i]).powi(2)).sum::<f64>().sqrt();
        if d > self.start_tolerance_m {
            let msg = format!(
                "the vehicle at {} is {d:.1} m from the start {} (tolerance {} m): is --origin the EKF origin?",
                at(p),
                at(self.start),
                self.start_tolerance_m
            );
            return Err((Violation::OffStart, msg));
        }
        Ok(())
    }

    /// `p` moved into the bounds and above the floor; true if it moved.
    pub fn clamp(&self, p: &mut [f64; 3]) -> bool {
        let before = *p;
        for i in 0..3 {
            p[i] = p[i].clamp(self.bounds_min[i], self.bounds_max[i]);
        }
        p[2] = p[2].max(self.z_floor.min(self.bounds_max[2]));
        *p != before
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g() -> Geometry {
        Geometry::new([0.0, 0.0, 0.0, 300.0, 400.0, 80.0], None, [60.0, 230.0, 10.0], 3.0, 1.0)
    }

    #[test]
    fn the_takeover_check_names_each_violation() {
        let cube = WireBox { min: [225.0, 180.0, 0.0], max: [285.0, 240.0, 60.0] };
        assert_eq!(g().z_floor, 1.0);
        assert!(g().check_takeover([61.0, 231.0, 11.0], &[cube]).is_ok());
        assert_eq!(g().check_takeover([-1.0, 230.0, 10.0], &[]).unwrap_err().0, Violation::OutOfBounds);
        let low = Geometry { start: [60.0, 230.0, 0.5], ..g() };
        assert_eq!(low.check_takeover([60.0, 230.0, 0.5], &[]).unwrap_err().0, Violation::BelowFloor);
        let (v, msg) = g().check_takeover([64.0, 230.0, 10.0], &[]).unwrap_err();
        assert_eq!(v, Violation::OffStart);
        assert!(msg.contains("4.0 m from the start"), "{msg}");
        // Inside the box grown by the margin (0.5 m from its face), even at the start.
        let at_cube = Geometry { start: [224.5, 200.0, 10.0], ..g() };
        assert_eq!(at_cube.check_takeover([224.5, 200.0, 10.0], &[cube]).unwrap_err().0, Violation::InKeepOut);
        assert!(Geometry { safety_margin_m: 0.0, ..at_cube }.check_takeover([224.5, 200.0, 10.0], &[cube]).is_ok());
    }

    #[test]
    fn setpoints_are_clamped_into_the_bounds_and_above_the_floor() {
        let mut p = [-5.0, 500.0, 0.2];
        assert!(g().clamp(&mut p));
        assert_eq!(p, [0.0, 400.0, 1.0]);
        let mut q = [10.0, 10.0, 10.0];
        assert!(!g().clamp(&mut q));
    }
}
