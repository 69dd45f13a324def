//! Setpoints interpolated along a command's plan.
//!
//! A command answers the state `(p_0, v_0)` of time `t_0`; its entry `k` is where the vehicle
//! should be `(k + 1) dT` later. The planner's model is the paper's discrete one
//! (agent_dynamics: `p_{k+1} = p_k + dT v_k`, `v_{k+1} = phi v_k + gamma u_k`): its positions are
//! where the camera is to be, its velocities a forward difference of them. PX4 flies a continuous
//! setpoint, position plus velocity and acceleration feed-forward, and punishes a setpoint whose
//! three parts disagree: linear positions with linearly ramped velocities put the position
//! `|v_{k+1} - v_k| dT / 2` away from the integral of the velocity at a segment's end (2.5 m at a
//! 5 m/s change per step), and PX4's position loop pulls against its own feed-forward.
//!
//! So the setpoint is one cubic Hermite curve through the planned positions at their times, its
//! velocity and acceleration that curve's derivatives: position, velocity and acceleration agree
//! at every instant, and the curve passes every planned position on time. The tangent at a knot
//! is the central difference of its neighbours (the mean of the two steps' velocities); at the
//! answered state it is the state's measured velocity, at the last knot the last step's velocity.
//! Past the horizon: the last planned position, at rest.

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
/// (`positions[k]` at `(k + 1) dt`; `velocities[k]`, the model's, only sets the last tangent).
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
    // Knot i is at time i dt: knot 0 the answered state, knot i + 1 the plan's entry i.
    let knot = |i: usize| if i == 0 { p0 } else { positions[i - 1] };
    let tangent = |i: usize| -> [f64; 3] {
        if i == 0 {
            v0
        } else if i == n {
            // The last step's velocity, as the curve arrives: (p_n - p_{n-1}) / dt.
            let (a, b) = (knot(n - 1), knot(n));
            [0, 1, 2].map(|k| (b[k] - a[k]) / dt)
        } else {
            let (a, b) = (knot(i - 1), knot(i + 1));
            [0, 1, 2].map(|k| (b[k] - a[k]) / (2.0 * dt))
        }
    };
    let (pa, pb, ma, mb) = (knot(j), knot(j + 1), tangent(j), tangent(j + 1));
    let u = s - j as f64;
    let (u2, u3) = (u * u, u * u * u);
    // Hermite basis, its first and second derivatives (in u; d/dt = d/du / dt).
    let h = [2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2];
    let dh = [6.0 * u2 - 6.0 * u, 3.0 * u2 - 4.0 * u + 1.0, -6.0 * u2 + 6.0 * u, 3.0 * u2 - 2.0 * u];
    let ddh = [12.0 * u - 6.0, 6.0 * u - 4.0, -12.0 * u + 6.0, 6.0 * u - 2.0];
    let mut k = Kinematic::default();
    for i in 0..3 {
        let c = [pa[i], dt * ma[i], pb[i], dt * mb[i]];
        let dot = |w: &[f64; 4]| w.iter().zip(&c).map(|(w, c)| w * c).sum::<f64>();
        k.position[i] = dot(&h);
        k.velocity[i] = dot(&dh) / dt;
        k.acceleration[i] = dot(&ddh) / (dt * dt);
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
    }

    #[test]
    fn the_planned_positions_are_passed_on_time_and_the_ends_are_held() {
        let p = [[1.0, 0.0, 0.0], [3.0, 0.0, 0.0], [6.0, 1.0, 0.0]];
        let v = [[2.0, 0.0, 0.0], [3.0, 1.0, 0.0], [3.0, 1.0, 0.0]];
        for (k, want) in p.iter().enumerate().take(2) {
            let s = along_plan([0.0; 3], [0.5, 0.0, 0.0], &p, &v, 1.0, (k + 1) as f64);
            assert!(close(s.position, *want, 1e-12), "knot {k}: {:?}", s.position);
        }
        let s = along_plan([0.0; 3], [0.5, 0.0, 0.0], &p, &v, 1.0, 0.0);
        assert_eq!(s.position, [0.0; 3]);
        assert_eq!(s.velocity, [0.5, 0.0, 0.0], "the state's own velocity at the start: no jump at the takeover");
        // At a knot inside the plan the velocity is the mean of the two steps'.
        let s = along_plan([0.0; 3], [0.5, 0.0, 0.0], &p, &v, 1.0, 1.0);
        assert!(close(s.velocity, [1.5, 0.0, 0.0], 1e-12), "{:?}", s.velocity);
        // Before the state (clock skew): the state itself; past the horizon: rest at the end.
        assert_eq!(along_plan([0.0; 3], [0.0; 3], &p, &v, 1.0, -0.2).position, [0.0; 3]);
        assert_eq!(along_plan([0.0; 3], [0.0; 3], &p, &v, 1.0, 7.0), Kinematic::hold([6.0, 1.0, 0.0]));
        assert_eq!(along_plan([4.0; 3], [1.0; 3], &[], &[], 1.0, 0.3), Kinematic::hold([4.0; 3]));
    }

    /// The three parts agree: the velocity is the position's derivative and the acceleration the
    /// velocity's, at every instant (checked by finite differences), which the old linear
    /// interpolation did not do (its position lagged the integral of its velocity by
    /// `|dv| dt / 2` at a segment's end).
    #[test]
    fn position_velocity_and_acceleration_are_one_curve() {
        let p = [[4.0, 1.0, 10.0], [9.0, 3.0, 10.5], [12.0, 6.0, 11.0], [13.0, 10.0, 11.0]];
        let v = [[5.0, 2.0, 0.5], [3.0, 3.0, 0.5], [1.0, 4.0, 0.0], [0.0, 4.0, 0.0]];
        let at = |t: f64| along_plan([0.0, 0.0, 10.0], [3.0, 0.0, 0.0], &p, &v, 1.0, t);
        let e = 1e-6;
        for step in 1..39 {
            let t = step as f64 * 0.1 + 0.003;
            let (a, b) = (at(t - e), at(t + e));
            let dp = [0, 1, 2].map(|i| (b.position[i] - a.position[i]) / (2.0 * e));
            let dv = [0, 1, 2].map(|i| (b.velocity[i] - a.velocity[i]) / (2.0 * e));
            assert!(close(dp, at(t).velocity, 1e-5), "t {t}: d/dt position {dp:?} vs velocity {:?}", at(t).velocity);
            assert!(close(dv, at(t).acceleration, 1e-4), "t {t}: d/dt velocity {dv:?} vs acceleration {:?}", at(t).acceleration);
        }
    }

    #[test]
    fn the_dt_scales_time() {
        // From rest, the same plan over a tenth of the time: the same curve, ten times as fast.
        let p = [[10.0, 0.0, 0.0]];
        let v = [[0.0; 3]];
        let fast = along_plan([0.0; 3], [0.0; 3], &p, &v, 0.1, 0.05);
        let slow = along_plan([0.0; 3], [0.0; 3], &p, &v, 1.0, 0.5);
        assert!(close(fast.position, slow.position, 1e-9), "{:?} vs {:?}", fast.position, slow.position);
        assert!((fast.velocity[0] - 10.0 * slow.velocity[0]).abs() < 1e-9);
        assert!((along_plan([0.0; 3], [0.0; 3], &p, &v, 0.1, 0.1).position[0] - 10.0).abs() < 1e-9);
    }
}
