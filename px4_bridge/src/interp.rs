//! Setpoints interpolated along a command's plan.
//!
//! A command answers the state `(p_0, v_0)` of time `t_0`; its entry `k` is where the vehicle
//! should be `(k + 1) dT` later. At `tau` seconds after `t_0` the setpoint lies on the segment
//! `j = floor(tau / dT)`: position and velocity linearly interpolated between the knots `j` and
//! `j + 1`, acceleration feed-forward `(v_{j+1} - v_j) / dT` (the paper's model: the force is
//! constant over a step). Past the horizon: the last planned position, at rest.

/// A setpoint [m, m/s, m/s^2] in one frame (the caller's).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Kinematic {
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    pub acceleration: [f64; 3],
}

impl Kinematic {
    /// At rest at `position`.
    pub fn hold(position: [f64; 3]) -> Self {
        Self { position, velocity: [0.0; 3], acceleration: [0.0; 3] }
    }
}

/// The setpoint `tau` seconds after the answered state `(p0, v0)` along the plan
/// (`positions[k]`, `velocities[k]` at `(k + 1) dt`).
pub fn along_plan(p0: [f64; 3], v0: [f64; 3], positions: &[[f64; 3]], velocities: &[[f64; 3]], dt: f64, tau: f64) -> Kinematic {
    let n = positions.len().min(velocities.len());
    if n == 0 || dt <= 0.0 {
        return Kinematic::hold(p0);
    }
    let tau = tau.max(0.0);
    let s = tau / dt;
    let j = s.floor() as usize;
    if j >= n {
        return Kinematic::hold(positions[n - 1]);
    }
    let (pa, va) = if j == 0 { (p0, v0) } else { (positions[j - 1], velocities[j - 1]) };
    let (pb, vb) = (positions[j], velocities[j]);
    let a = s - j as f64;
    let mut k = Kinematic::default();
    for i in 0..3 {
        k.position[i] = pa[i] + a * (pb[i] - pa[i]);
        k.velocity[i] = va[i] + a * (vb[i] - va[i]);
        k.acceleration[i] = (vb[i] - va[i]) / dt;
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knots_are_hit_and_segments_interpolated() {
        let p = [[1.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        let v = [[2.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let s = along_plan([0.0; 3], [0.0; 3], &p, &v, 1.0, 0.0);
        assert_eq!(s.position, [0.0; 3]);
        assert_eq!(s.acceleration, [2.0, 0.0, 0.0]);
        let s = along_plan([0.0; 3], [0.0; 3], &p, &v, 1.0, 0.5);
        assert_eq!(s.position, [0.5, 0.0, 0.0]);
        assert_eq!(s.velocity, [1.0, 0.0, 0.0]);
        let s = along_plan([0.0; 3], [0.0; 3], &p, &v, 1.0, 1.5);
        assert_eq!(s.position, [2.0, 0.0, 0.0]);
        assert_eq!(s.velocity, [2.0, 0.0, 0.0]);
        assert_eq!(s.acceleration, [0.0; 3]);
        // Before the state (clock skew): the state itself; past the horizon: rest at the end.
        assert_eq!(along_plan([0.0; 3], [0.0; 3], &p, &v, 1.0, -0.2).position, [0.0; 3]);
        assert_eq!(along_plan([0.0; 3], [0.0; 3], &p, &v, 1.0, 7.0), Kinematic::hold([3.0, 0.0, 0.0]));
        assert_eq!(along_plan([4.0; 3], [1.0; 3], &[], &[], 1.0, 0.3), Kinematic::hold([4.0; 3]));
    }

    #[test]
    fn the_dt_scales_time() {
        let p = [[10.0, 0.0, 0.0]];
        let v = [[0.0; 3]];
        let s = along_plan([0.0; 3], [0.0; 3], &p, &v, 0.1, 0.05);
        assert!((s.position[0] - 5.0).abs() < 1e-9);
    }
}
