//! The paper's agent under a multicopter position controller.
//!
//! Plant (per axis, the paper's model at a fine internal step `h`): `p += h v`,
//! `v = (1 - eta h / dT) v + h / m u`; the continuous-time drag `eta m / dT` and the mass are the
//! paper's, so `h = dT` reproduces `x_t = Phi x_{t-1} + Gamma u_{t-1}` exactly. `|u_i| <= u_max`
//! per axis and `|v| <= v_max`.
//!
//! Controller (PX4-like cascaded position/velocity loop flattened to one PD law with
//! feed-forward): `a = a_ff + kp (p_sp - p) + kd (v_sp - v)`, `u = m a + drag v`, clipped.

/// The agent's parameters.
#[derive(Clone, Copy, Debug)]
pub struct Agent {
    pub mass: f64,
    /// Drag `eta` per `dt`.
    pub eta: f64,
    pub dt: f64,
    pub u_max: f64,
    pub v_max: f64,
}

impl Agent {
    /// Continuous-time drag coefficient [N / (m/s)].
    pub fn drag(&self) -> f64 {
        self.eta * self.mass / self.dt
    }
}

/// Position [m], velocity [m/s] (any one right-handed frame: the mock uses local NED).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Body {
    pub p: [f64; 3],
    pub v: [f64; 3],
}

/// What the controller tracks; `None` components are not controlled.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Target {
    pub p: Option<[f64; 3]>,
    pub v: Option<[f64; 3]>,
    pub a: Option<[f64; 3]>,
}

pub const KP: f64 = 1.44;
pub const KD: f64 = 2.16;

impl Body {
    /// One step of `h` seconds under force `u`.
    pub fn step(&mut self, agent: &Agent, u: [f64; 3], h: f64) {
        let decay = 1.0 - agent.eta * h / agent.dt;
        for i in 0..3 {
            self.p[i] += h * self.v[i];
            self.v[i] = decay * self.v[i] + h / agent.mass * u[i].clamp(-agent.u_max, agent.u_max);
        }
        let s = speed(self.v);
        if s > agent.v_max {
            for c in &mut self.v {
                *c *= agent.v_max / s;
            }
        }
    }

    /// The controller's force for `target`.
    pub fn control(&self, agent: &Agent, target: &Target) -> [f64; 3] {
        let mut u = [0.0; 3];
        let v_sp = target.v.map(|v| clip_norm(v, agent.v_max));
        for i in 0..3 {
            let mut a = target.a.map_or(0.0, |a| a[i]);
            if let Some(p) = target.p {
                a += KP * (p[i] - self.p[i]);
            }
            a += KD * (v_sp.map_or(0.0, |v| v[i]) - self.v[i]);
            u[i] = (agent.mass * a + agent.drag() * self.v[i]).clamp(-agent.u_max, agent.u_max);
        }
        u
    }
}

pub fn speed(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn clip_norm(v: [f64; 3], max: f64) -> [f64; 3] {
    let s = speed(v);
    if s > max {
        [v[0] * max / s, v[1] * max / s, v[2] * max / s]
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const AGENT: Agent = Agent { mass: 3.35, eta: 0.2, dt: 1.0, u_max: 20.0, v_max: 15.0 };

    #[test]
    fn one_step_of_dt_is_the_papers_model() {
        let mut b = Body { p: [1.0, 2.0, 3.0], v: [4.0, -5.0, 0.5] };
        let u = [10.0, -3.0, 20.0];
        let (p0, v0) = (b.p, b.v);
        b.step(&AGENT, u, 1.0);
        for i in 0..3 {
            assert!((b.p[i] - (p0[i] + v0[i])).abs() < 1e-12);
            assert!((b.v[i] - (0.8 * v0[i] + u[i] / 3.35)).abs() < 1e-12);
        }
    }

    #[test]
    fn the_fine_step_converges_to_the_same_continuous_drag() {
        // Coasting for 1 s at 10 ms steps loses about the same speed as one step of dT.
        let mut b = Body { p: [0.0; 3], v: [10.0, 0.0, 0.0] };
        for _ in 0..100 {
            b.step(&AGENT, [0.0; 3], 0.01);
        }
        assert!((b.v[0] - 10.0 * (-0.2f64).exp()).abs() < 0.02, "{}", b.v[0]);
    }

    #[test]
    fn holds_a_point_and_respects_the_limits() {
        let mut b = Body { p: [0.0; 3], v: [0.0; 3] };
        let t = Target { p: Some([100.0, 0.0, 0.0]), v: Some([0.0; 3]), a: None };
        let mut vmax: f64 = 0.0;
        for _ in 0..6000 {
            let u = b.control(&AGENT, &t);
            assert!(u.iter().all(|c| c.abs() <= 20.0));
            b.step(&AGENT, u, 0.01);
            vmax = vmax.max(speed(b.v));
        }
        assert!(vmax <= 15.0 + 1e-9);
        assert!((b.p[0] - 100.0).abs() < 0.05, "{:?}", b.p);
        assert!(speed(b.v) < 0.05);
    }

    #[test]
    fn tracks_a_moving_setpoint_with_feed_forward() {
        let mut b = Body { p: [0.0; 3], v: [2.0, 0.0, 0.0] };
        let mut err: f64 = 0.0;
        for k in 0..1000 {
            let t = k as f64 * 0.01;
            let target = Target { p: Some([2.0 * t, 0.0, 0.0]), v: Some([2.0, 0.0, 0.0]), a: Some([0.0; 3]) };
            let u = b.control(&AGENT, &target);
            b.step(&AGENT, u, 0.01);
            err = err.max((b.p[0] - 2.0 * (t + 0.01)).abs());
        }
        assert!(err < 0.05, "{err}");
    }
}
