//! What the viewer shows of each vehicle, under `world/<vehicle>/...` (3D) and
//! `status/<vehicle>`, `metrics/<vehicle>/...` (text and plots): the position and trail, the
//! plan, the map's boxes, the search cuboids per face coloured by how much of the face is
//! searched, the faces themselves in the same colours, the camera footprint, and the phase and
//! counters. The timeline `mission_time` is the vehicle's mission time.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use interfaces::{CommandSample, CoverageSample, FallbackCause, MapSample, Phase, PlannerStatus, StateSample, FACE_NAMES};
use link::ingest::{Accepted, Payload};
use link::keys::VehicleId;
use rerun::RecordingStream;
use runtime::run_report::Histogram;

use crate::footprint::footprint;

/// The trail is redrawn at most this often (it grows with the mission).
const TRAIL_PERIOD: Duration = Duration::from_millis(500);
/// The status text is rewritten at most this often (>= 1 Hz is the requirement).
const STATUS_PERIOD: Duration = Duration::from_millis(500);

const PALETTE: [[u8; 3]; 6] = [[30, 144, 255], [255, 99, 71], [50, 205, 50], [238, 130, 238], [255, 215, 0], [0, 206, 209]];

/// One vehicle's latest data and counters.
pub struct VehicleView {
    pub id: VehicleId,
    colour: [u8; 3],
    pub state: Option<StateSample>,
    pub plan: Option<CommandSample>,
    pub map: Option<MapSample>,
    pub coverage: Option<CoverageSample>,
    trail: Vec<[f32; 3]>,
    last_trail: Option<Instant>,
    last_status: Option<Instant>,
    /// State published on the vehicle to accepted here [us].
    pub state_latency: Histogram,
    pub states: u64,
    pub plans: u64,
    pub drops: u64,
}

fn fraction_colour(f: f64) -> [u8; 4] {
    let f = f.clamp(0.0, 1.0);
    [(230.0 * (1.0 - f)) as u8, (60.0 + 160.0 * f) as u8, 40, 200]
}

fn box_of(min: [f64; 3], max: [f64; 3]) -> ([f32; 3], [f32; 3]) {
    let c = [0, 1, 2].map(|k| ((min[k] + max[k]) / 2.0) as f32);
    let h = [0, 1, 2].map(|k| ((max[k] - min[k]) / 2.0) as f32);
    (c, h)
}

fn f32x3(p: [f64; 3]) -> [f32; 3] {
    p.map(|v| v as f32)
}

impl VehicleView {
    pub fn new(id: VehicleId, index: usize) -> Self {
        VehicleView {
            id,
            colour: PALETTE[index % PALETTE.len()],
            state: None,
            plan: None,
            map: None,
            coverage: None,
            trail: Vec::new(),
            last_trail: None,
            last_status: None,
            state_latency: Histogram::new(),
            states: 0,
            plans: 0,
            drops: 0,
        }
    }

    fn path(&self, leaf: &str) -> String {
        format!("world/{}/{leaf}", self.id)
    }

    /// Draws what `a` changes.
    pub fn apply(&mut self, rec: &RecordingStream, a: &Accepted) -> Result<(), rerun::RecordingStreamError> {
        // A map or a plan that comes before the first state is put at the mission's start: data off
        // the timeline would not show on it.
        rec.set_duration_secs("mission_time", self.state.map_or(0.0, |s| s.sim_time_s));
        match a.payload {
            Payload::State(s) => {
                self.states += 1;
                self.state_latency.record(a.latency_ns() as f64 * 1e-3);
                rec.set_duration_secs("mission_time", s.sim_time_s);
                let p = f32x3(s.position);
                rec.log(
                    self.path("vehicle"),
                    &rerun::Points3D::new([p]).with_radii([2.5]).with_colors([self.colour]).with_labels([self.id.as_str()]),
                )?;
                self.trail.push(p);
                if self.last_trail.is_none_or(|t| t.elapsed() >= TRAIL_PERIOD) {
                    self.last_trail = Some(Instant::now());
                    rec.log(
                        self.path("trail"),
                        &rerun::LineStrips3D::new([self.trail.clone()]).with_colors([self.colour]).with_radii([0.4]),
                    )?;
                }
                rec.log(format!("metrics/{}/latency_ms", self.id), &rerun::Scalars::single(a.latency_ns() as f64 * 1e-6))?;
                self.state = Some(s);
                self.draw_footprint(rec)?;
            }
            Payload::Plan(c) => {
                self.plans += 1;
                let mut strip: Vec<[f32; 3]> = self.state.iter().map(|s| f32x3(s.position)).collect();
                strip.extend(c.planned_positions[..(c.horizon as usize).min(c.planned_positions.len())].iter().map(|p| f32x3(*p)));
                rec.log(self.path("plan"), &rerun::LineStrips3D::new([strip]).with_colors([[255, 255, 255]]).with_radii([0.3]))?;
                rec.log(format!("metrics/{}/cuboids_visited", self.id), &rerun::Scalars::single(c.cuboids_visited as f64))?;
                self.plan = Some(c);
            }
            Payload::Map(m) => {
                if self.map.is_some_and(|old| old.version == m.version) {
                    return Ok(());
                }
                // Half a metre out: the edges stay visible around the faces' coverage slabs.
                let grown = |o: &interfaces::WireObject| box_of(o.bounds.min.map(|v| v - 0.5), o.bounds.max.map(|v| v + 0.5));
                let (centres, halves): (Vec<_>, Vec<_>) = m.objects[..m.object_count as usize].iter().map(grown).unzip();
                let labels: Vec<String> = (0..m.object_count).map(|i| format!("object {i}")).collect();
                rec.log(
                    self.path("map/objects"),
                    &rerun::Boxes3D::from_centers_and_half_sizes(centres, halves)
                        .with_colors([[255, 165, 0, 255]])
                        .with_radii([0.35])
                        .with_fill_mode(rerun::FillMode::MajorWireframe)
                        .with_labels(labels),
                )?;
                let (centres, halves): (Vec<_>, Vec<_>) =
                    m.obstacles[..m.obstacle_count as usize].iter().map(|b| box_of(b.min, b.max)).unzip();
                rec.log(
                    self.path("map/obstacles"),
                    &rerun::Boxes3D::from_centers_and_half_sizes(centres, halves)
                        .with_colors([[140, 140, 140, 255]])
                        .with_fill_mode(rerun::FillMode::Solid),
                )?;
                self.map = Some(m);
                self.draw_coverage(rec)?;
            }
            Payload::Coverage(c) => {
                self.coverage = Some(c);
                self.draw_coverage(rec)?;
            }
        }
        if self.last_status.is_none_or(|t| t.elapsed() >= STATUS_PERIOD) {
            self.last_status = Some(Instant::now());
            rec.log(format!("status/{}", self.id), &rerun::TextDocument::from_markdown(self.status_text()))?;
        }
        Ok(())
    }

    /// The search cuboids of each face (their box) and the face itself, coloured from red (none
    /// searched) to green (all).
    fn draw_coverage(&self, rec: &RecordingStream) -> Result<(), rerun::RecordingStreamError> {
        let (Some(c), Some(m)) = (&self.coverage, &self.map) else { return Ok(()) };
        let (mut boxes, mut colours, mut labels, mut faces) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for object in 0..(c.object_count.min(m.object_count) as usize) {
            let b = &m.objects[object].bounds;
            for face in 0..6 {
                let f = &c.faces[object][face];
                if f.total == 0 {
                    continue;
                }
                let colour = fraction_colour(f.visited as f64 / f.total as f64);
                boxes.push(box_of(f.cuboids.min, f.cuboids.max));
                colours.push(colour);
                labels.push(format!("{object} {} {}/{}", FACE_NAMES[face], f.visited, f.total));
                // The face itself as a slab 0.3 m thick on its outside.
                let axis = face / 2;
                let (mut min, mut max) = (b.min, b.max);
                let (plane, outward) = if face % 2 == 0 { (b.min[axis], -0.3) } else { (b.max[axis], 0.3) };
                (min[axis], max[axis]) = (plane.min(plane + outward), plane.max(plane + outward));
                faces.push((box_of(min, max), colour));
            }
        }
        let (centres, halves): (Vec<_>, Vec<_>) = boxes.into_iter().unzip();
        rec.log(
            self.path("search_cuboids"),
            &rerun::Boxes3D::from_centers_and_half_sizes(centres, halves)
                .with_colors(colours)
                .with_labels(labels)
                .with_fill_mode(rerun::FillMode::MajorWireframe),
        )?;
        let (boxes, colours): (Vec<_>, Vec<_>) = faces.into_iter().unzip();
        let (centres, halves): (Vec<_>, Vec<_>) = boxes.into_iter().unzip();
        rec.log(
            self.path("face_coverage"),
            &rerun::Boxes3D::from_centers_and_half_sizes(centres, halves).with_colors(colours).with_fill_mode(rerun::FillMode::Solid),
        )
    }

    fn draw_footprint(&self, rec: &RecordingStream) -> Result<(), rerun::RecordingStreamError> {
        let (Some(s), Some(m), Some(c)) = (&self.state, &self.map, &self.coverage) else { return Ok(()) };
        match footprint(s.position, m, c, 1.0) {
            Some(f) => {
                let mut square: Vec<[f32; 3]> = f.corners.iter().map(|p| f32x3(*p)).collect();
                square.push(square[0]);
                rec.log(self.path("camera_footprint"), &rerun::LineStrips3D::new([square]).with_colors([[255, 255, 0]]).with_radii([0.5]))
            }
            None => rec.log(self.path("camera_footprint"), &rerun::Clear::flat()),
        }
    }

    /// The status panel: phase, planner status, progress, counters.
    pub fn status_text(&self) -> String {
        let mut t = format!("## {}\n\n", self.id);
        if let Some(c) = &self.plan {
            let phase = Phase::from_wire(c.phase).map_or("?", Phase::as_str);
            let status = PlannerStatus::from_wire(c.status).map_or("?".to_string(), |s| format!("{s:?}"));
            let cause = FallbackCause::from_wire(c.fallback_cause).map_or("?".to_string(), |s| format!("{s:?}"));
            t += &format!(
                "- phase **{phase}**, planner {status} (fallback cause {cause})\n- cuboids visited **{} / {}**\n- last solve {:.1} ms, map version {}\n",
                c.cuboids_visited,
                c.cuboids_total,
                c.solve_us as f64 * 1e-3,
                c.map_version
            );
        }
        if let Some(s) = &self.state {
            t += &format!(
                "- mission time {:.1} s, position ({:.1}, {:.1}, {:.1}) m, speed {:.1} m/s\n",
                s.sim_time_s,
                s.position[0],
                s.position[1],
                s.position[2],
                (s.velocity.iter().map(|v| v * v).sum::<f64>()).sqrt()
            );
        }
        if let Some(m) = &self.map {
            t += &format!("- map: {} objects, {} obstacles\n", m.object_count, m.obstacle_count);
        }
        let l = self.state_latency.summary();
        t += &format!(
            "- received: {} states, {} plans; dropped {}\n- state latency p50 {:.1} ms, p99 {:.1} ms\n",
            self.states,
            self.plans,
            self.drops,
            l.p50 * 1e-3,
            l.p99 * 1e-3
        );
        t
    }
}

/// Every vehicle seen, by id.
#[derive(Default)]
pub struct Fleet {
    pub vehicles: BTreeMap<VehicleId, VehicleView>,
}

impl Fleet {
    pub fn vehicle(&mut self, id: &VehicleId) -> &mut VehicleView {
        let n = self.vehicles.len();
        self.vehicles.entry(id.clone()).or_insert_with(|| VehicleView::new(id.clone(), n))
    }
}
