//! The multicopter limits of the agent model (docs/formulation.md, "Multicopter limits"): the cuts
//! of the horizontal norms, the clipped and braking controls, and the reachable boxes under them.

use world::limits::{LimitSource, LimitsInForce};
use world::model::dynamics::{norm_cut_loss, norm_cuts, AgentModel, AgentState, MotionLimits, GRAVITY, NORM_CUTS};
use world::model::geometry::Vec3;
use world::scenario::Scenario;

/// The paper's agent (Sec. VII-A) with the PX4 test limits: 9 m/s horizontal, 2.5 m/s climb,
/// 1.2 m/s sink, 35 deg tilt (`g tan 35 = 6.867 m/s^2`, so `m a = 23.00 N`).
fn px4_model() -> AgentModel {
    AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0).with_limits(MotionLimits {
        horizontal_speed: Some(9.0),
        climb_speed: Some(2.5),
        sink_speed: Some(1.2),
        horizontal_accel: Some(GRAVITY * 35f64.to_radians().tan()),
    })
}

/// A small deterministic generator (no crate needed): uniform in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn hnorm(v: &Vec3) -> f64 {
    v[0].hypot(v[1])
}

fn within_cuts(cuts: &[(f64, f64, f64)], x: f64, y: f64, tol: f64) -> bool {
    cuts.iter().all(|&(a, b, r)| a * x + b * y <= r + tol)
}

#[test]
fn every_point_within_the_cuts_is_within_the_norm_and_the_loss_is_one_minus_cos_pi_over_16() {
    let r = 9.0;
    let cuts = norm_cuts(r);
    assert_eq!(cuts.len(), NORM_CUTS);
    assert_eq!(NORM_CUTS, 16);
    // By hand: cos(11.25 deg) = 0.980785, so 1.9215 % of the limit is given away at worst.
    assert!((norm_cut_loss() - 0.019215).abs() < 1e-6, "{}", norm_cut_loss());
    // A fine grid over [-10, 10]^2: every point the cuts admit has norm <= 9.
    let mut admitted = 0;
    for i in -400..=400 {
        for j in -400..=400 {
            let (x, y) = (i as f64 * 0.025, j as f64 * 0.025);
            if within_cuts(&cuts, x, y, 0.0) {
                admitted += 1;
                assert!(x.hypot(y) <= r + 1e-12, "({x}, {y}) admitted with norm {}", x.hypot(y));
            }
        }
    }
    // ... and they admit nearly the whole disc (area 254.5 m^2/s^2; the polygon's is
    // 16 r^2 sin(pi/8) cos(pi/8) = 0.9745 of it): 0.9745 * pi * 81 / 0.025^2 = 396,800 points.
    assert!((admitted as f64 - 396_800.0).abs() < 2_000.0, "{admitted}");
    // Vertices on the axes and the diagonals: full speed along them.
    for d in 0..8 {
        let th = d as f64 * std::f64::consts::FRAC_PI_4;
        assert!(within_cuts(&cuts, r * th.cos(), r * th.sin(), 1e-9), "vertex at {d} x 45 deg");
        assert!(!within_cuts(&cuts, 1.001 * r * th.cos(), 1.001 * r * th.sin(), 0.0));
    }
    // The worst direction, a facet's normal (11.25 deg): r cos(pi/16) = 8.8271 and no more.
    let th = std::f64::consts::PI / 16.0;
    let worst = r * th.cos();
    assert!((worst - 8.82707).abs() < 1e-4);
    assert!(within_cuts(&cuts, worst * th.cos(), worst * th.sin(), 1e-9));
    assert!(!within_cuts(&cuts, 1.0001 * worst * th.cos(), 1.0001 * worst * th.sin(), 0.0));
}

#[test]
fn the_paper_model_has_no_cuts_and_implied_cuts_are_left_out() {
    let paper = AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0);
    assert!(paper.speed_cuts().is_empty() && paper.force_cuts().is_empty());
    assert_eq!(paper.velocity_bounds(2), (-15.0, 15.0));
    assert_eq!(paper.control_bounds(0), (-20.0, 20.0));
    // A horizontal limit of 9 < 15: every cut matters (the box is cut to 9 on each axis).
    let m = px4_model();
    assert_eq!(m.speed_cuts().len(), 16);
    assert_eq!(m.velocity_bounds(0), (-9.0, 9.0));
    assert_eq!(m.velocity_bounds(2), (-1.2, 2.5));
    // m g tan 35 = 3.35 * 9.80665 * 0.700208 = 23.003 N > u_max = 20 N: the per-axis bound stays
    // 20, yet every cut matters: even at 11.25 deg, 20 (|cos| + |sin|) = 20 * 1.17588 = 23.52 N
    // > 23.003 cos(pi/16) = 22.561 N.
    let f = m.horizontal_force().expect("a tilt limit");
    assert!((f - 23.003).abs() < 1e-3, "{f}");
    assert_eq!(m.control_bounds(0), (-20.0, 20.0));
    assert_eq!(m.force_cuts().len(), 16);
    // A horizontal limit of 20 with v_max 15: the cuts near the axes (11.25 deg: 15 x 1.1759 =
    // 17.64 <= 20 cos(pi/16) = 19.62) are implied by the box, those near the diagonals (33.75 deg:
    // 15 x 1.3870 = 20.8 > 19.62) are not: 8 of 16.
    let wide = AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0).with_limits(MotionLimits { horizontal_speed: Some(20.0), ..Default::default() });
    assert_eq!(wide.speed_cuts().len(), 8);
    // At sqrt(2) v_max or more the box implies the norm: no cut.
    let wider =
        AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0).with_limits(MotionLimits { horizontal_speed: Some(21.3), ..Default::default() });
    assert!(wider.speed_cuts().is_empty());
}

/// Every clipped control meets every limit (the MILPs' feasible set), from many states within the
/// limits and for many wanted controls; a control that already meets them is kept as it is.
#[test]
fn clipped_controls_meet_every_limit_and_keep_a_feasible_control() {
    let m = px4_model();
    let (f_cuts, v_cuts) = (m.force_cuts(), m.speed_cuts());
    let mut rng = Lcg(7);
    let mut clipped = 0;
    for _ in 0..20_000 {
        // A state within the limits: horizontal norm <= 9 (within the cuts), v_z in [-1.2, 2.5].
        let mut v = [9.0 * rng.next(), 9.0 * rng.next(), 1.85 * rng.next() + 0.65];
        if !within_cuts(&v_cuts, v[0], v[1], 0.0) {
            v[0] *= 0.6;
            v[1] *= 0.6;
        }
        let x = AgentState { position: [0.0; 3], velocity: v };
        let want = [40.0 * rng.next(), 40.0 * rng.next(), 40.0 * rng.next()];
        let u = m.clip_control(&x, &want);
        let next = m.step(&x, &u);
        assert!(u.iter().all(|c| c.abs() <= 20.0 + 1e-9), "{u:?}");
        assert!(within_cuts(&f_cuts, u[0], u[1], 1e-9) && hnorm(&u) <= m.horizontal_force().unwrap() + 1e-9, "force {u:?}");
        assert!(within_cuts(&v_cuts, next.velocity[0], next.velocity[1], 1e-9), "from {v:?} with {u:?}: {:?}", next.velocity);
        assert!(hnorm(&next.velocity) <= 9.0 + 1e-9);
        assert!(next.velocity[2] <= 2.5 + 1e-9 && next.velocity[2] >= -1.2 - 1e-9, "{:?}", next.velocity);
        // Feasible wanted controls come back unchanged.
        let again = m.clip_control(&x, &u);
        assert!((0..3).all(|k| (again[k] - u[k]).abs() < 1e-9), "{u:?} -> {again:?}");
        clipped += (0..3).any(|k| (u[k] - want[k]).abs() > 1e-9) as usize;
    }
    assert!(clipped > 10_000, "most wanted controls were outside the limits: {clipped}");
    // By hand: at v = (8, 0, 0) full forward force (20 N) would give 0.8*8 + 5.97 = 12.37 m/s;
    // the axis bound allows 9: u = (9 - 6.4) * 3.35 = 8.71 N.
    let u = m.clip_control(&AgentState { position: [0.0; 3], velocity: [8.0, 0.0, 0.0] }, &[20.0, 0.0, 0.0]);
    assert!((u[0] - 8.71).abs() < 1e-9 && u[1] == 0.0, "{u:?}");
    // Climbing: at v_z = 2, u_z <= (2.5 - 1.6) * 3.35 = 3.015 N; sinking at -1: u_z >= (-1.2 + 0.8) * 3.35.
    let u = m.clip_control(&AgentState { position: [0.0; 3], velocity: [0.0, 0.0, 2.0] }, &[0.0, 0.0, 20.0]);
    assert!((u[2] - 3.015).abs() < 1e-9, "{u:?}");
    let u = m.clip_control(&AgentState { position: [0.0; 3], velocity: [0.0, 0.0, -1.0] }, &[0.0, 0.0, -20.0]);
    assert!((u[2] + 1.34).abs() < 1e-9, "{u:?}");
}

#[test]
fn braking_slows_within_the_limits_and_over_them_brakes_along_the_motion() {
    let m = px4_model();
    let mut rng = Lcg(11);
    for _ in 0..5_000 {
        let v = [9.0 * rng.next(), 9.0 * rng.next(), 1.85 * rng.next() + 0.65];
        let x = AgentState { position: [0.0; 3], velocity: v };
        let u = m.braking_control(&x);
        let next = m.step(&x, &u);
        assert!(hnorm(&u) <= m.horizontal_force().unwrap() + 1e-9 && u.iter().all(|c| c.abs() <= 20.0 + 1e-9), "{u:?}");
        assert!(hnorm(&next.velocity) <= hnorm(&v) + 1e-12, "{v:?} -> {:?}", next.velocity);
        assert!(next.velocity[2].abs() <= v[2].abs() + 1e-12);
    }
    // By hand: at (5, 5, 0) zeroing needs -0.8 * 5 * 3.35 = -13.4 N per axis, |u_xy| = 18.95 N
    // <= 20 and <= 23.0 (its cut at 45 deg is a vertex): the velocity is zeroed.
    let x = AgentState { position: [0.0; 3], velocity: [5.0, 5.0, 0.0] };
    let next = m.step(&x, &m.braking_control(&x));
    assert!(hnorm(&next.velocity) < 1e-9, "{:?}", next.velocity);
    // At (8, 4, 0) zeroing needs (-21.44, -10.72) N: -20 on x (the per-axis limit); then the
    // cut at 213.75 deg: 0.83147 * 20 + 0.55557 * 10.72 = 22.585 > 22.561, so scaled by 0.99894.
    let x = AgentState { position: [0.0; 3], velocity: [8.0, 4.0, 0.0] };
    let u = m.braking_control(&x);
    let s = 22.561 / (0.83147 * 20.0 + 0.55557 * 10.72);
    assert!((u[0] + 20.0 * s).abs() < 2e-3 && (u[1] + 10.72 * s).abs() < 2e-3, "{u:?}, s = {s}");
    // Over the horizontal limit (a gust: 14 m/s along x, phi v = 11.2 > 9): the hardest braking
    // along the motion, 20 N (the per-axis force limit).
    let u = m.braking_control(&AgentState { position: [0.0; 3], velocity: [14.0, 0.0, 0.0] });
    assert!((u[0] + 20.0).abs() < 1e-9 && u[1].abs() < 1e-12, "{u:?}");
}

/// The boxes are an outer bound of every rollout under the limits, and from rest they are what
/// full force gives on each axis by hand.
#[test]
fn reachable_boxes_bound_every_limited_rollout_and_match_by_hand() {
    let m = px4_model();
    let x0 = AgentState { position: [100.0, 100.0, 20.0], velocity: [5.0, -6.0, 1.0] };
    let steps = 8;
    let boxes = m.reachable_boxes(&x0, steps);
    let mut rng = Lcg(3);
    for _ in 0..3_000 {
        let mut x = x0;
        for b in &boxes {
            let u = m.clip_control(&x, &[25.0 * rng.next(), 25.0 * rng.next(), 25.0 * rng.next()]);
            x = m.step(&x, &u);
            assert!(b.contains(&x.position, 1e-9), "{:?} outside {b:?}", x.position);
        }
    }
    // From rest at z = 20: v1_z <= min(2.5, 5.97) = 2.5, so p3_z <= 20 + 2.5 + 2.5 = 25 and
    // p3_z >= 20 - 2.4; on x, v1 = 5.97, v2 = min(9, 0.8 * 5.97 + 5.97 = 10.75) = 9, so p3_x <= 14.97.
    let b = m.reachable_boxes(&AgentState { position: [0.0, 0.0, 20.0], velocity: [0.0; 3] }, 3);
    let a = 20.0 / 3.35;
    assert!((b[2].max[2] - 25.0).abs() < 1e-9 && (b[2].min[2] - 17.6).abs() < 1e-9, "{:?}", b[2]);
    assert!((b[2].max[0] - (a + 9.0)).abs() < 1e-9 && (b[2].min[1] + a + 9.0).abs() < 1e-9, "{:?}", b[2]);
}

const PX4_AGENT: &str =
    "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [50.0, 50.0, 10.0]\n\
horizontal_speed_max = 9.0\nclimb_speed_max = 2.5\nsink_speed_max = 1.2\ntilt_max_deg = 35.0\n\
[camera]\nfov_deg = 60.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 0.001]\nmax_steps = 10\n";

#[test]
fn the_scenario_keys_build_the_limited_model_and_report_their_source() {
    let scn = Scenario::parse(PX4_AGENT, std::path::Path::new("t.toml")).expect("scenario");
    assert_eq!(scn.agent_model(), px4_model());
    let l = LimitsInForce::of_scenario(&scn.agent);
    assert_eq!(l.horizontal_speed_mps.source, LimitSource::Scenario);
    assert!((l.horizontal_accel_mps2.value - 6.8666).abs() < 1e-3, "{:?}", l.horizontal_accel_mps2);
    // Written back into an `[agent]`, the limits give the same model.
    assert_eq!(scn.with_limits(&l).agent_model(), px4_model());
    // Without the keys: the paper's model exactly, every limit the paper's per-axis box.
    let plain = PX4_AGENT.replace("horizontal_speed_max = 9.0\nclimb_speed_max = 2.5\nsink_speed_max = 1.2\ntilt_max_deg = 35.0\n", "");
    let scn = Scenario::parse(&plain, std::path::Path::new("t.toml")).expect("scenario");
    assert_eq!(scn.agent_model(), AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0));
    let l = LimitsInForce::of_scenario(&scn.agent);
    assert_eq!(l.climb_speed_mps.source, LimitSource::PaperPerAxis);
    assert_eq!(l.climb_speed_mps.value, 15.0);
    assert!(l.motion_limits().is_none());
    assert_eq!(scn.with_limits(&l).agent_model(), scn.agent_model());
}

#[test]
fn a_vehicle_sample_tightens_per_limit_at_its_fraction() {
    use interfaces::{limit_bits, LimitsSource, VehicleLimitsSample};
    let scn = Scenario::parse(PX4_AGENT, std::path::Path::new("t.toml")).expect("scenario");
    let base = LimitsInForce::of_scenario(&scn.agent);
    // The vehicle: 10 m/s horizontal (x 0.85 = 8.5 < 9: taken), 3 m/s climb (2.55 > 2.5: the
    // scenario's stays), sink unknown, 30 deg tilt (g tan 30 x 0.85 = 4.81 < 6.87: taken).
    let s = VehicleLimitsSample {
        source: LimitsSource::Vehicle as u32,
        known_mask: limit_bits::HORIZONTAL_SPEED | limit_bits::CLIMB_SPEED | limit_bits::TILT,
        horizontal_speed_max_mps: 10.0,
        climb_speed_max_mps: 3.0,
        tilt_max_deg: 30.0,
        ..Default::default()
    };
    let l = base.tightened_by(&s, 0.85);
    assert_eq!((l.horizontal_speed_mps.value, l.horizontal_speed_mps.source), (8.5, LimitSource::Vehicle));
    assert_eq!((l.climb_speed_mps.value, l.climb_speed_mps.source), (2.5, LimitSource::Scenario));
    assert_eq!((l.sink_speed_mps.value, l.sink_speed_mps.source), (1.2, LimitSource::Scenario));
    let tilt30 = GRAVITY * 30f64.to_radians().tan() * 0.85;
    assert!((l.horizontal_accel_mps2.value - tilt30).abs() < 1e-12 && l.horizontal_accel_mps2.source == LimitSource::Vehicle);
    assert_eq!(l.vehicle_limit_fraction, Some(0.85));
    // An assumed sample is named so; a vehicle limit replaces the paper's per-axis box even when
    // larger than v_max (it is a norm the box does not state).
    let plain = LimitsInForce::of_scenario(
        &Scenario::parse(&PX4_AGENT.replace("sink_speed_max = 1.2\n", ""), std::path::Path::new("t.toml")).unwrap().agent,
    );
    let s = VehicleLimitsSample {
        source: LimitsSource::Assumed as u32,
        known_mask: limit_bits::SINK_SPEED,
        sink_speed_max_mps: 20.0,
        ..Default::default()
    };
    let l = plain.tightened_by(&s, 0.9);
    assert_eq!((l.sink_speed_mps.value, l.sink_speed_mps.source), (18.0, LimitSource::Assumed));
}
