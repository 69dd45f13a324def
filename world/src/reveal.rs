//! The mapping stand-in: reveals the scenario's ground truth (objects of interest and obstacles)
//! as the vehicle comes within sensing range of each box, one map version per change. The
//! estimator stub publishes its maps; `planner simulate --sensing-range M` feeds them to the
//! mission in-process, so both loops plan on the same information.

use interfaces::MapSample;

use crate::model::geometry::Vec3;
use crate::scenario::Scenario;

pub struct MapReveal {
    scenario: Scenario,
    /// `None`: everything is revealed with the first map.
    range: Option<f64>,
    objects_seen: Vec<bool>,
    obstacles_seen: Vec<bool>,
    version: u32,
}

impl MapReveal {
    pub fn new(scenario: &Scenario, range: Option<f64>) -> Self {
        let all = range.is_none();
        Self {
            scenario: scenario.clone(),
            range,
            objects_seen: vec![all; scenario.objects.len()],
            obstacles_seen: vec![all; scenario.obstacles.len()],
            version: 0,
        }
    }

    /// The new map version if the vehicle at `position` sees a box it had not (the first call
    /// always gives a map). `monotonic_ns` is left 0 for the publisher to stamp.
    pub fn update(&mut self, position: &Vec3) -> Option<MapSample> {
        let mut changed = self.version == 0;
        if let Some(range) = self.range {
            for (seen, o) in self.objects_seen.iter_mut().zip(&self.scenario.objects) {
                if !*seen && o.bounds.distance_to_point(position) <= range {
                    *seen = true;
                    changed = true;
                }
            }
            for (seen, b) in self.obstacles_seen.iter_mut().zip(&self.scenario.obstacles) {
                if !*seen && b.distance_to_point(position) <= range {
                    *seen = true;
                    changed = true;
                }
            }
        }
        if !changed {
            return None;
        }
        self.version += 1;
        let objects: Vec<_> = self.scenario.objects.iter().zip(&self.objects_seen).filter(|(_, s)| **s).map(|(o, _)| o).collect();
        let obstacles: Vec<_> = self.scenario.obstacles.iter().zip(&self.obstacles_seen).filter(|(_, s)| **s).map(|(o, _)| o).collect();
        Some(crate::map::map_sample(&objects, &obstacles, self.version))
    }

    pub fn version(&self) -> u32 {
        self.version
    }

    /// (objects, obstacles) revealed so far.
    pub fn revealed(&self) -> (usize, usize) {
        (self.objects_seen.iter().filter(|s| **s).count(), self.obstacles_seen.iter().filter(|s| **s).count())
    }
}
