//! `estimator_stub --map-only`: the mapping stand-in without the plant. It reveals the scenario's
//! ground truth from the states that another process publishes (a real vehicle's, through the PX4
//! bridge), so that the planner can fly any vehicle on a map that grows as it goes.

use std::time::Duration;

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use interfaces::{monotonic_ns, services, StateSample};
use runtime::cli::EstimatorArgs;
use runtime::inbox::{Inbox, InboxSettings};
use runtime::run_report::{write_json, EstimatorReport};
use world::scenario::Scenario;

pub fn run(a: &EstimatorArgs) -> Result<(), String> {
    a.validate()?;
    let scn = Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    let node = services::create_node("mapper", &a.process.prefix).map_err(|e| e.to_string())?;
    let map_tx = services::map(&node).map_err(|e| e.to_string())?.sender().map_err(|e| e.to_string())?;
    let state_in = Inbox::<StateSample>::open(&node, "mapper", InboxSettings::unsequenced()).map_err(|e| e.to_string())?;
    let waitset = services::waitset().map_err(|e| e.to_string())?;
    let _guard = state_in.attach(&waitset).map_err(|e| e.to_string())?;
    // A mission with an assessment maps as it flies; one without knows its map (Figs. 5-6).
    let mut mapping = world::reveal::MapReveal::new(&scn, scn.assessment.is_some().then_some(a.sensing_range));
    let mut report = EstimatorReport::default();
    let publish = |m: Option<interfaces::MapSample>, report: &mut EstimatorReport, mapping: &world::reveal::MapReveal| {
        let Some(mut m) = m else { return Ok::<(), String>(()) };
        m.monotonic_ns = monotonic_ns();
        map_tx.send(&m).map_err(|e| e.to_string())?;
        let (objects, obstacles) = mapping.revealed();
        (report.maps_published, report.map_version, report.objects_revealed, report.obstacles_revealed) =
            (report.maps_published + 1, m.version, objects, obstacles);
        eprintln!(
            "[mapper] map v{}: {objects} of {} objects, {obstacles} of {} obstacles",
            m.version,
            scn.objects.len(),
            scn.obstacles.len()
        );
        Ok(())
    };
    // Until the vehicle's first state, the scenario's start is where it is.
    let first = mapping.update(&scn.agent.start);
    publish(first, &mut report, &mapping)?;
    eprintln!("[mapper] running (prefix {}, sensing range {} m): mapping from the published states", a.process.prefix, a.sensing_range);
    let mut result = Ok(());
    loop {
        match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_millis(500)) {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => break,
            Ok(_) => {}
            Err(e) => {
                result = Err(format!("waitset: {e:?}"));
                break;
            }
        }
        let mut newest = None;
        let drained = state_in.receive(|d| {
            if d.sample.valid == 1 {
                newest = Some(d.sample.position);
            }
        });
        if let Err(e) = drained {
            result = Err(e.to_string());
            break;
        }
        if let Some(p) = newest {
            let m = mapping.update(&p);
            if let Err(e) = publish(m, &mut report, &mapping) {
                result = Err(e);
                break;
            }
        }
        // A (re)started planner gets the current map (published only on change) at once.
        map_tx.update_connections();
    }
    state_in.add_rejections_to(&mut report.rejected);
    if let Some(path) = &a.process.report {
        write_json(path, &report).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    result
}
