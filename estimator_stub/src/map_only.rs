//! `estimator_stub --map-only`: the mapping stand-in without the plant. It reveals the scenario's
//! ground truth from the states that another process publishes (a real vehicle's, through the PX4
//! bridge), so that the planner can fly any vehicle on a map that grows as it goes.

use std::time::Duration;

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use interfaces::{services, StateSample};
use runtime::cli::EstimatorArgs;
use runtime::inbox::{Inbox, InboxSettings};
use runtime::run_report::{write_json, EstimatorReport};
use world::scenario::Scenario;

use crate::mapping::MapOutput;

pub fn run(a: &EstimatorArgs) -> Result<(), String> {
    a.validate()?;
    let scn = Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    let node = services::create_node("mapper", &a.process.prefix).map_err(|e| e.to_string())?;
    let map_tx = services::map(&node).map_err(|e| e.to_string())?.sender().map_err(|e| e.to_string())?;
    let state_in = Inbox::<StateSample>::open(&node, "mapper", InboxSettings::unsequenced()).map_err(|e| e.to_string())?;
    let waitset = services::waitset().map_err(|e| e.to_string())?;
    let _guard = state_in.attach(&waitset).map_err(|e| e.to_string())?;
    let mut map = MapOutput::new("mapper", &scn, a.sensing_range, map_tx);
    let mut report = EstimatorReport::default();
    // Until the vehicle's first state, the scenario's start is where it is.
    map.reveal(&scn.agent.start, &mut report)?;
    eprintln!("[mapper] running (prefix {}, sensing range {} m): mapping from the published states", a.process.prefix, a.sensing_range);
    let result = follow(&state_in, &waitset, &mut map, &mut report);
    state_in.add_rejections_to(&mut report.rejected);
    if let Some(path) = &a.process.report {
        write_json(path, &report).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    result
}

/// Maps from the newest valid state of each wake-up, until SIGTERM or an error.
fn follow(
    state_in: &Inbox<StateSample>,
    waitset: &WaitSet<ipc::Service>,
    map: &mut MapOutput,
    report: &mut EstimatorReport,
) -> Result<(), String> {
    loop {
        match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_millis(500)) {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => return Ok(()),
            Ok(_) => {}
            Err(e) => return Err(format!("waitset: {e:?}")),
        }
        let mut newest = None;
        state_in
            .receive(|d| {
                if d.sample.valid == 1 {
                    newest = Some(d.sample.position);
                }
            })
            .map_err(|e| e.to_string())?;
        if let Some(p) = newest {
            map.reveal(&p, report)?;
        }
        map.update_connections();
    }
}
