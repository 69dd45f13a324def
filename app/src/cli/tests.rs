//! The command lines: flags into options, and typed arguments back into the argv they came from.

use super::*;

fn every_plan_flag() -> PlanFlags {
    PlanFlags {
        formulation: Some(Formulation::Paper),
        cuboids: Some(CuboidMode::Guaranteed),
        credit: Some(Credit::Footprint),
        no_sweep: true,
        no_lead_in: true,
        paper: true,
        sensing_range: Some(80.0),
        no_prune: true,
        no_warm_start: true,
        no_pursuit_start: true,
        no_incumbent_prune: true,
        incumbent_passes: Some(3),
        highs_profile: Some(SolverProfile::HighsDefaults),
        sample_avoidance: true,
        highs: vec!["mip_rel_gap=0.01".into(), "threads=1".into()],
        max_steps: Some(40),
        credit_sigmas: Some(2.0),
        estimate_process_sigma: Some(0.05),
        filter_prediction: Some(Prediction::MeanVelocity),
        lead_in_steps: Some(1.5),
        visit_order: Some(VisitOrder::Tour),
        tick_budget_ms: Some(35.0),
        qp_polish: true,
        replan_from_reference: Some(2.5),
    }
}

#[test]
fn the_node_command_line_round_trips_with_every_flag_set() {
    let mut a = NodeArgs::new("s.toml".into(), "p_", 250.0);
    let Command::Node(back) = parse(&a.to_argv()).unwrap().command else { panic!("not node") };
    assert_eq!(back, a);
    a.process.deadline_fraction = 0.7;
    a.process.report = Some("r.json".into());
    a.checkpoint = Some("c.json".into());
    a.solver_cpus = "1".into();
    a.solve_delay_ms = 900;
    a.process.rt_priority = 0;
    a.wake = WakeArgs { wake: runtime::cli::WakeKind::SpinThenBlock, spin_us: 120 };
    a.answer_immediately = true;
    a.loop_mission = true;
    a.inject_solver_failure = true;
    a.inject_solver_panic = true;
    a.await_vehicle_limits = true;
    a.vehicle_limit_fraction = 0.9;
    a.plan = every_plan_flag();
    let Command::Node(back) = parse(&a.to_argv()).unwrap().command else { panic!("not node") };
    assert_eq!(back, a, "{:?}", a.to_argv());
}

#[test]
fn the_launch_command_line_round_trips_with_every_flag_set() {
    let Command::Launch(defaults) = parse(&["launch".into(), "x.toml".into()]).unwrap().command else { panic!() };
    let a = LaunchArgs {
        scenario: "s.toml".into(),
        vehicle: Vehicle::MockPx4,
        tick_ms: Some(1000.0),
        deadline_fraction: 0.6,
        out: Some("o".into()),
        summary_json: Some("s.json".into()),
        load: 0.5,
        prefix: "q_".into(),
        layout: Some("float".into()),
        seed: Some(3),
        process_noise: Some(0.2),
        measurement_noise: Some(0.5),
        timeout_s: Some(60.0),
        solve_delay_ms: Some(1500),
        inject_solver_failure: true,
        inject_solver_panic: true,
        rt_priority: 0,
        quiet: true,
        restart: Restart::Never,
        link: Some("zenoh:config/zenoh/vehicle.json5".into()),
        link_vehicle: "uav2".into(),
        link_connect: Some("tcp/127.0.0.1:7001".into()),
        mavlink: "udpin:127.0.0.1:14999".into(),
        origin: Some([-60.0, 230.0, 0.0]),
        arm: true,
        start_tolerance_m: 4.5,
        takeover_from: vec!["AUTO.LOITER".into(), "AUTO.MISSION".into()],
        assume_limits: Some([10.0, 3.0, 1.5, 35.0]),
        mock_param: vec!["MPC_XY_VEL_MAX=9".into(), "MPC_Z_VEL_MAX_UP=2.5".into()],
        mock_wind: [3.0, -1.0, 0.0],
        mock_start_mode: "posctl".into(),
        mock_disarmed: true,
        mock_start_offset: [40.0, -3.0, 0.0],
        mock_loss: 0.1,
        mock_delay_ms: 5.0,
        mock_jitter_ms: 50.0,
        pilot_posctl_after_s: Some(10.0),
        planner_loss_s: 2.0,
        plan: every_plan_flag(),
    };
    assert_ne!(defaults, a);
    let Command::Launch(back) = parse(&a.to_argv()).unwrap().command else { panic!("not launch") };
    assert_eq!(back, a, "{:?}", a.to_argv());
}

#[test]
fn plan_flags_build_the_options_and_refuse_bad_values() {
    let o = PlanFlags::default().options().unwrap();
    assert_eq!(o, PlannerOptions::default());
    let paper = PlanFlags { paper: true, max_steps: Some(10), ..Default::default() }.options().unwrap();
    assert_eq!(paper, PlannerOptions { max_steps: Some(10), ..PlannerOptions::paper() });
    let no_prune = PlanFlags { no_prune: true, cuboids: Some(CuboidMode::Paper), ..Default::default() }.options().unwrap();
    assert!(!no_prune.prune && no_prune.warm_start && no_prune.cuboids == Some(CuboidMode::Paper));
    assert!(PlanFlags { incumbent_passes: Some(0), ..Default::default() }.options().is_err());
    assert!(PlanFlags { credit_sigmas: Some(-1.0), ..Default::default() }.options().is_err());
    let k2 = PlanFlags { credit_sigmas: Some(2.0), ..Default::default() }.options().unwrap();
    assert_eq!(k2.estimate.credit_sigmas, 2.0);
    assert!(PlanFlags { highs: vec!["no_such_option=1".into()], ..Default::default() }.options().is_err());
    assert!(parse(&["simulate".into(), "s.toml".into(), "--formulation".into(), "tight".into()]).is_err());
    assert!(parse(&["simulate".into(), "s.toml".into(), "--highs".into(), "novalue".into()]).is_err());
}
