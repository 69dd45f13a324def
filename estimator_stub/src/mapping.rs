//! The mapping stand-in's output, shared by the estimator and `--map-only`: the scenario's ground
//! truth revealed around the vehicle, one published map version per change.

use interfaces::services::Sender;
use interfaces::{monotonic_ns, MapSample};
use runtime::run_report::EstimatorReport;
use world::reveal::MapReveal;
use world::scenario::Scenario;

pub struct MapOutput {
    /// Names the log lines.
    process: &'static str,
    reveal: MapReveal,
    tx: Sender<MapSample>,
    /// The scenario's totals, for the log lines.
    objects: usize,
    obstacles: usize,
}

impl MapOutput {
    pub fn new(process: &'static str, scn: &Scenario, sensing_range: f64, tx: Sender<MapSample>) -> Self {
        // A mission with an assessment maps as it flies; one without knows its map (Figs. 5-6).
        let reveal = MapReveal::new(scn, scn.assessment.is_some().then_some(sensing_range));
        MapOutput { process, reveal, tx, objects: scn.objects.len(), obstacles: scn.obstacles.len() }
    }

    /// Publishes a new map version when the vehicle at `position` sees something new (the first
    /// call always does), and counts it in `report`.
    pub fn reveal(&mut self, position: &[f64; 3], report: &mut EstimatorReport) -> Result<(), String> {
        let Some(mut m) = self.reveal.update(position) else { return Ok(()) };
        m.monotonic_ns = monotonic_ns();
        self.tx.send(&m).map_err(|e| e.to_string())?;
        let (objects, obstacles) = self.reveal.revealed();
        report.maps_published += 1;
        report.map_version = m.version;
        report.objects_revealed = objects;
        report.obstacles_revealed = obstacles;
        eprintln!(
            "[{}] map v{}: {objects} of {} objects, {obstacles} of {} obstacles",
            self.process, m.version, self.objects, self.obstacles
        );
        Ok(())
    }

    /// A (re)started planner gets the current map (published only on change) at once.
    pub fn update_connections(&self) {
        self.tx.update_connections();
    }
}
