//! The map as the planner receives it: wire [`MapSample`]s to and from the scenario's boxes.

use interfaces::{MapSample, WireBox, WireObject, MAX_OBJECTS, MAX_OBSTACLES};

use crate::model::geometry::Aabb;
use crate::scenario::{Face, ObjectOfInterest, Scenario};

pub fn wire_box(b: &Aabb) -> WireBox {
    WireBox { min: b.min, max: b.max }
}

pub fn aabb(b: &WireBox) -> Aabb {
    Aabb::new(b.min, b.max)
}

pub fn face_mask(faces: &[Face]) -> u32 {
    faces.iter().map(|f| 1u32 << Face::ALL.iter().position(|g| g == f).unwrap_or(0)).fold(0, |a, b| a | b)
}

pub fn faces_of(mask: u32) -> Vec<Face> {
    Face::ALL.iter().enumerate().filter(|(i, _)| mask & (1 << i) != 0).map(|(_, f)| *f).collect()
}

/// A map sample of the given objects and obstacles (the scenario guarantees the capacities).
pub fn map_sample(objects: &[&ObjectOfInterest], obstacles: &[&Aabb], version: u32) -> MapSample {
    let mut m = MapSample { version, ..Default::default() };
    for (slot, o) in m.objects.iter_mut().zip(objects.iter().take(MAX_OBJECTS)) {
        *slot = WireObject { bounds: wire_box(&o.bounds), search_distance: o.distance, face_mask: face_mask(&o.faces), searched_mask: 0 };
    }
    for (slot, b) in m.obstacles.iter_mut().zip(obstacles.iter().take(MAX_OBSTACLES)) {
        *slot = wire_box(b);
    }
    m.object_count = objects.len().min(MAX_OBJECTS) as u32;
    m.obstacle_count = obstacles.len().min(MAX_OBSTACLES) as u32;
    m
}

/// The scenario the planner plans (P2) on: agent, camera, search settings and bounds from the
/// scenario file, objects and obstacles from the map it was given (a validated sample).
pub fn scenario_on_map(base: &Scenario, map: &MapSample) -> Scenario {
    let mut s = base.clone();
    s.objects = map.objects[..map.object_count as usize]
        .iter()
        .map(|o| ObjectOfInterest { bounds: aabb(&o.bounds), distance: o.search_distance, faces: faces_of(o.face_mask) })
        .collect();
    s.obstacles = map.obstacles[..map.obstacle_count as usize].iter().map(aabb).collect();
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_round_trip_keeps_objects_faces_and_obstacles() {
        let obj = ObjectOfInterest {
            bounds: Aabb::new([1.0, 2.0, 0.0], [3.0, 4.0, 5.0]),
            distance: 27.0,
            faces: vec![Face::MinusX, Face::PlusY, Face::PlusZ],
        };
        let obs = Aabb::new([10.0; 3], [11.0; 3]);
        let m = map_sample(&[&obj], &[&obs], 3);
        assert_eq!(m.objects[0].face_mask, 0b101001);
        assert_eq!(interfaces::validate::validate_map(&MapSample { monotonic_ns: 1, ..m }, 2), Ok(()));
        let text = "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [50.0, 50.0, 10.0]\n[camera]\nfov_deg = 60.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 0.001]\nmax_steps = 10\n";
        let base = Scenario::parse(text, std::path::Path::new("t.toml")).expect("parses");
        let s = scenario_on_map(&base, &m);
        assert_eq!(s.objects, vec![obj]);
        assert_eq!(s.obstacles, vec![obs]);
    }
}
