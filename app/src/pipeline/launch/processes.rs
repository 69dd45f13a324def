//! The processes of one `planner launch`, per vehicle, as typed command lines.
//!
//! | `--vehicle` | processes |
//! |---|---|
//! | `stub` | planner node, controller stub, estimator stub (plant and map) |
//! | `mock-px4` | planner node, map stand-in (`estimator_stub --map-only`), PX4 bridge, mock autopilot |
//! | `mavlink` | planner node, map stand-in, PX4 bridge to `--mavlink` |

use std::path::{Path, PathBuf};

use runtime::cli::{BridgeArgs, ControllerArgs, EstimatorArgs, LinkArgs, MockPx4Args, ProcessFlags};
use runtime::process::ProcessSpec;

use super::Options;
use crate::cli::{NodeArgs, Vehicle};
use world::scenario::Scenario;

/// Where each process writes its report (its flight log beside it).
pub(crate) struct RunFiles {
    pub planner: PathBuf,
    pub checkpoint: PathBuf,
    pub controller: PathBuf,
    pub estimator: PathBuf,
    pub mapper: PathBuf,
    pub bridge: PathBuf,
    pub mock: PathBuf,
}

impl RunFiles {
    pub(crate) fn in_dir(dir: &Path) -> Self {
        RunFiles {
            planner: dir.join("planner_report.json"),
            checkpoint: dir.join("planner_checkpoint.json"),
            controller: dir.join("controller_report.json"),
            estimator: dir.join("estimator_report.json"),
            mapper: dir.join("mapper_report.json"),
            bridge: dir.join("bridge_report.json"),
            mock: dir.join("mock_px4_report.json"),
        }
    }

    pub fn all(&self) -> [&PathBuf; 7] {
        [&self.planner, &self.checkpoint, &self.controller, &self.estimator, &self.mapper, &self.bridge, &self.mock]
    }
}

/// PX4's local origin in scenario coordinates: `--origin` (required with `--vehicle mavlink`:
/// `Options` refuses a launch without it), or for the mock the scenario's start on the ground, so
/// that the mock (loitering at the start, as after a takeoff) starts at NED (0, 0, -z).
pub(crate) fn px4_origin(opt: &Options, scn: &Scenario) -> Option<[f64; 3]> {
    match (opt.vehicle, opt.origin) {
        (_, Some(o)) => Some(o),
        (Vehicle::MockPx4, None) => Some([scn.agent.start[0], scn.agent.start[1], 0.0]),
        _ => None,
    }
}

/// ENU scenario coordinates to PX4's local NED (the bridge's conversion, inverted).
fn enu_to_ned(p: [f64; 3], origin: [f64; 3]) -> [f64; 3] {
    [p[1] - origin[1], p[0] - origin[0], -(p[2] - origin[2])]
}

/// A free UDP port on the loopback for the bridge-mock link.
fn free_udp_port() -> Result<u16, String> {
    let s = std::net::UdpSocket::bind("127.0.0.1:0").map_err(|e| format!("no free UDP port: {e}"))?;
    s.local_addr().map(|a| a.port()).map_err(|e| e.to_string())
}

pub(crate) fn specs(opt: &Options, scn: &Scenario, files: &RunFiles, solver_cpus: String) -> Result<Vec<ProcessSpec>, String> {
    let exe = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let bin_dir = exe.parent().ok_or("no binary directory")?.to_path_buf();
    let scenario = opt.scenario_path.clone();
    // The off-board link runs off the IPC core, beside the solver, at normal priority.
    let link = opt.link.as_ref().map(|config| LinkArgs {
        vehicle: opt.link_vehicle.clone(),
        zenoh_config: config.clone(),
        connect: opt.link_connect.clone(),
        cpus: Some(solver_cpus.clone()).filter(|c| !c.is_empty()),
        report: Some(files.planner.with_file_name("link_report.json")),
        ..LinkArgs::new(&opt.prefix)
    });
    // Every process gets the run's flags; only the report differs.
    let run = ProcessFlags {
        deadline_fraction: opt.deadline_fraction,
        rt_priority: opt.rt_priority,
        ..ProcessFlags::new(&opt.prefix, opt.tick_ms)
    };
    let reporting = |report: &std::path::Path| ProcessFlags { report: Some(report.to_path_buf()), ..run.clone() };
    let node = NodeArgs {
        process: reporting(&files.planner),
        checkpoint: Some(files.checkpoint.clone()),
        solver_cpus,
        solve_delay_ms: opt.solve_delay_ms,
        inject_solver_failure: opt.inject_solver_failure,
        inject_solver_panic: opt.inject_solver_panic,
        plan: opt.plan_flags.clone(),
        // A PX4 vehicle's own limits come from the bridge before the takeover: nothing is planned
        // before they are in.
        await_vehicle_limits: opt.vehicle != Vehicle::Stub,
        ..NodeArgs::new(scenario.clone(), &opt.prefix, opt.tick_ms)
    };
    // A restarted planner resumes from its checkpoint; a restarted stub goes on after its
    // predecessor (`--resume`: the estimator's plant from its last recorded state).
    let mut specs = vec![ProcessSpec {
        name: "planner".into(),
        program: exe.clone(),
        argv: node.to_argv(),
        restartable: true,
        own_process_group: false,
    }];
    let sensing_range = opt.planner.sensing_range.unwrap_or(100.0);
    match opt.vehicle {
        Vehicle::Stub => {
            let controller = ControllerArgs {
                process: reporting(&files.controller),
                resume: true,
                ..ControllerArgs::new(scenario.clone(), &opt.prefix, opt.tick_ms)
            };
            let mut estimator = EstimatorArgs {
                load: opt.load,
                sensing_range,
                process: reporting(&files.estimator),
                resume: true,
                // The planner, the controller and the launcher's recorder: no state is lost. (The
                // off-board link subscribes only after the first command: a link that cannot
                // start must not hold the vehicle.)
                wait_subscribers: 3,
                ..EstimatorArgs::new(scenario.clone(), &opt.prefix, opt.tick_ms)
            };
            if let Some(s) = opt.seed {
                estimator.seed = s;
            }
            estimator.process_noise = opt.process_noise.unwrap_or(0.0);
            estimator.measurement_noise = opt.measurement_noise.unwrap_or(0.0);
            specs.push(ProcessSpec::new("controller", bin_dir.join("controller_stub"), &controller));
            specs.push(ProcessSpec::new("estimator", bin_dir.join("estimator_stub"), &estimator));
        }
        Vehicle::MockPx4 | Vehicle::Mavlink => {
            let mapper = EstimatorArgs {
                map_only: true,
                sensing_range,
                process: ProcessFlags { rt_priority: 0, ..reporting(&files.mapper) },
                ..EstimatorArgs::new(scenario.clone(), &opt.prefix, opt.tick_ms)
            };
            specs.push(ProcessSpec::new("mapper", bin_dir.join("estimator_stub"), &mapper));
            let origin = px4_origin(opt, scn).ok_or("--vehicle mavlink needs --origin (the EKF origin)")?;
            let port = if opt.vehicle == Vehicle::MockPx4 { Some(free_udp_port()?) } else { None };
            let b = &scn.bounds;
            let mut bridge = BridgeArgs {
                mavlink: port.map_or(opt.mavlink.clone(), |p| format!("udpin:127.0.0.1:{p}")),
                process: reporting(&files.bridge),
                origin: Some(origin),
                start: Some(scn.agent.start),
                start_tolerance_m: opt.start_tolerance_m,
                bounds: Some([b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]]),
                safety_margin: scn.agent.safety_margin,
                assume_limits: opt.assume_limits,
                handback_timeout_s: super::BRIDGE_HANDBACK_TIMEOUT_S,
                planner_loss_s: opt.planner_loss_s,
                arm: opt.arm,
                ..BridgeArgs::default()
            };
            if !opt.takeover_from.is_empty() {
                bridge.takeover_from = opt.takeover_from.clone();
            }
            // Not restarted: after the bridge dies the autopilot's failsafe holds the vehicle, and
            // taking OFFBOARD back is the operator's call.
            specs.push(ProcessSpec { restartable: false, ..ProcessSpec::new("bridge", bin_dir.join("px4_bridge"), &bridge) });
            if let Some(port) = port {
                let a = &scn.agent;
                let mock = MockPx4Args {
                    remote: format!("127.0.0.1:{port}"),
                    bind: "127.0.0.1:0".into(),
                    start: enu_to_ned([0, 1, 2].map(|k| a.start[k] + opt.mock_start_offset[k]), origin),
                    mass: a.mass,
                    drag: a.drag,
                    dt: a.dt,
                    u_max: a.u_max,
                    v_max: a.v_max,
                    start_mode: opt.mock_start_mode.clone(),
                    disarmed: opt.mock_disarmed,
                    param: opt.mock_params.clone(),
                    wind: opt.mock_wind,
                    // An orphaned mock (its launcher killed) ends by itself.
                    duration_s: Some(opt.timeout.map_or(3600.0, |t| t.as_secs_f64() + 60.0)),
                    loss: opt.mock_loss,
                    delay_ms: opt.mock_delay_ms,
                    jitter_ms: opt.mock_jitter_ms,
                    pilot_posctl_after_offboard_s: opt.pilot_posctl_after_s,
                    report: Some(files.mock.clone()),
                    ..MockPx4Args::default()
                };
                // The vehicle's stand-in is outside the launcher's authority: the operator's Ctrl-C is
                // not the vehicle's, so it runs in its own process group and is stopped last.
                specs.push(ProcessSpec {
                    restartable: false,
                    own_process_group: true,
                    ..ProcessSpec::new("mock_px4", bin_dir.join("mock_px4"), &mock)
                });
            }
        }
    }
    if let Some(link) = &link {
        specs.push(ProcessSpec::new("link", bin_dir.join("sar_link"), link));
    }
    Ok(specs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enu_to_ned_inverts_the_bridges_conversion() {
        // The bridge: x_enu = y_ned + ox, y_enu = x_ned + oy, z_enu = -z_ned + oz.
        let origin = [60.0, 230.0, 0.0];
        let ned = enu_to_ned([70.0, 200.0, 30.0], origin);
        assert_eq!(ned, [-30.0, 10.0, -30.0]);
        assert_eq!([ned[1] + origin[0], ned[0] + origin[1], -ned[2] + origin[2]], [70.0, 200.0, 30.0]);
    }
}
