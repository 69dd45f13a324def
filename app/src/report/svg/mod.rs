//! SVG pictures of a flight, in the style of the paper's Fig. 4b, 5 and 6: an oblique 3D view,
//! the x-y and x-z views and, with an assessment phase, the distance to each waypoint over time.
//!
//! The SVG is written as plain text so the planner needs no plotting dependency; every number
//! goes through the [`Svg`] builder, which drops anything non-finite instead of writing `NaN`.

use std::fmt::{self, Write as _};
use std::io;
use std::path::{Path, PathBuf};

use runtime::write_atomic;

use planner::report::FlightLog;
use world::model::geometry::{Aabb, Vec3};

mod engine;
mod plots2d;
mod view3d;

use engine::*;
use interfaces::Phase;
use plots2d::*;
use view3d::*;

/// Phase name that marks an executed position as part of the assessment (P1) phase.
const ASSESSMENT: Phase = Phase::Assessment;

/// Oblique camera of the 3D view: azimuth from the -y axis towards +x, so x runs left to right
/// and y recedes into the picture, as in the paper's 3D figures.
const AZIMUTH_DEG: f64 = 35.0;
const ELEVATION_DEG: f64 = 25.0;
/// Each axis of the 3D view is drawn at least this fraction of the longest one, so a scene that is
/// wide but low (the usual case) still shows flight height; tick labels keep the values honest.
const MIN_BOX_ASPECT: f64 = 0.2;
/// Margin added around the data on every side whose surveillance bound is infinite.
const DATA_MARGIN: f64 = 0.1;
/// Smallest side of a top/side plot as a fraction of the space available (see [`Canvas::equal_aspect`]).
const MIN_AREA_FRACTION: f64 = 0.35;

const OBJECT: Rgb = Rgb(0xff, 0x8c, 0x1a);
const OBSTACLE: Rgb = Rgb(0x9a, 0x9a, 0x9a);
const VISITED: Rgb = Rgb(0x2e, 0xa0, 0x5a);
const UNVISITED: Rgb = Rgb(0xd6, 0x27, 0x28);
const ASSESS_PATH: Rgb = Rgb(0x1f, 0x77, 0xb4);
const SEARCH_PATH: Rgb = Rgb(0x00, 0x8a, 0x00);
const START: Rgb = Rgb(0x00, 0xb0, 0x00);
const FINAL: Rgb = Rgb(0xd6, 0x27, 0x28);
const PLAN: Rgb = Rgb(0xe3, 0x1a, 0x1c);
const WAYPOINT: Rgb = Rgb(0x00, 0xa0, 0x00);
const GRID: Rgb = Rgb(0xe2, 0xe2, 0xe2);
const PANE: Rgb = Rgb(0xf6, 0xf6, 0xf6);
const INK: Rgb = Rgb(0x22, 0x22, 0x22);
/// One colour per waypoint in the distance plot (matplotlib's tab10, which the paper's plots use).
const PALETTE: [Rgb; 10] = [
    Rgb(0x1f, 0x77, 0xb4),
    Rgb(0xff, 0x7f, 0x0e),
    Rgb(0x2c, 0xa0, 0x2c),
    Rgb(0xd6, 0x27, 0x28),
    Rgb(0x94, 0x67, 0xbd),
    Rgb(0x8c, 0x56, 0x4b),
    Rgb(0xe3, 0x77, 0xc2),
    Rgb(0x7f, 0x7f, 0x7f),
    Rgb(0xbc, 0xbd, 0x22),
    Rgb(0x17, 0xbe, 0xcf),
];

/// Writes `view_3d.svg`, `top.svg`, `side.svg` and (with waypoints) `assessment_distance.svg`
/// into `dir`, creating it if needed, and returns their paths in that order.
///
/// Each file is replaced atomically, so a viewer refreshing the directory never shows half a plot.
pub(crate) fn write_plots(dir: &Path, log: &FlightLog) -> io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let scene = Scene::new(log);
    let mut docs = vec![
        ("view_3d.svg", render_3d(&scene)),
        ("top.svg", render_ortho(&scene, &OrthoView::TOP)),
        ("side.svg", render_ortho(&scene, &OrthoView::SIDE)),
    ];
    if !log.waypoints.is_empty() {
        docs.push(("assessment_distance.svg", render_distance(log)));
    }
    let mut written = Vec::with_capacity(docs.len());
    for (name, doc) in docs {
        let path = dir.join(name);
        write_atomic(&path, doc.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}

// ---------------------------------------------------------------------------------------------
// Scene: what is drawn, with infinite bounds replaced by something finite.
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Object,
    Obstacle,
    Cuboid { visited: bool },
}

/// A box clipped to the drawn extent, so half-infinite obstacles still have finite corners.
struct SceneBox {
    aabb: Aabb,
    kind: Kind,
}

/// The flight log plus the finite world extent every view is fitted to.
struct Scene<'a> {
    log: &'a FlightLog,
    extent: Aabb,
    boxes: Vec<SceneBox>,
}

impl<'a> Scene<'a> {
    fn new(log: &'a FlightLog) -> Self {
        let extent = scene_extent(log);
        let kinds = log
            .objects
            .iter()
            .map(|b| (b, Kind::Object))
            .chain(log.obstacles.iter().map(|b| (b, Kind::Obstacle)))
            .chain(log.cuboids.iter().map(|(b, v)| (b, Kind::Cuboid { visited: *v })));
        let boxes = kinds.filter_map(|(b, kind)| clip(b, &extent).map(|aabb| SceneBox { aabb, kind })).collect();
        Scene { log, extent, boxes }
    }

    fn solids(&self) -> impl Iterator<Item = &SceneBox> {
        self.boxes.iter().filter(|b| !matches!(b.kind, Kind::Cuboid { .. }))
    }

    fn cuboids(&self) -> impl Iterator<Item = (&Aabb, bool)> {
        self.boxes.iter().filter_map(|b| match b.kind {
            Kind::Cuboid { visited } => Some((&b.aabb, visited)),
            _ => None,
        })
    }

    /// Whether executed position `i` belongs to the assessment phase (missing phases count as search).
    fn is_assessment(&self, i: usize) -> bool {
        self.log.phases.get(i).is_some_and(|p| *p == ASSESSMENT)
    }

    /// The flown path split where the phase changes; each run starts at the sample before it
    /// (the start for the first) so the coloured pieces join up without a gap.
    fn path_runs(&self) -> Vec<(bool, Vec<Vec3>)> {
        let mut runs: Vec<(bool, Vec<Vec3>)> = Vec::new();
        let mut prev = self.log.start;
        for (i, p) in self.log.positions.iter().enumerate() {
            let assess = self.is_assessment(i);
            match runs.last_mut() {
                Some((a, pts)) if *a == assess => pts.push(*p),
                _ => runs.push((assess, vec![prev, *p])),
            }
            prev = *p;
        }
        runs
    }

    /// Legend entries for what this scene actually contains.
    fn legend(&self) -> Vec<LegendEntry> {
        let log = self.log;
        let has = |k: Kind| self.boxes.iter().any(|b| b.kind == k);
        let n = log.positions.len();
        let any_assess = (0..n).any(|i| self.is_assessment(i));
        let any_search = (0..n).any(|i| !self.is_assessment(i));
        let mut e = Vec::new();
        let mut add = |present: bool, label: &str, swatch: Swatch| {
            if present {
                e.push(LegendEntry { label: label.to_string(), swatch });
            }
        };
        add(has(Kind::Object), "object of interest", Swatch::Fill(OBJECT));
        add(has(Kind::Obstacle), "obstacle", Swatch::Fill(OBSTACLE));
        add(has(Kind::Cuboid { visited: true }), "cuboid, visited", Swatch::Outline(VISITED));
        add(has(Kind::Cuboid { visited: false }), "cuboid, unvisited", Swatch::Outline(UNVISITED));
        add(any_assess, "assessment path", Swatch::Line { colour: ASSESS_PATH, dashed: false, marker: Some(Marker::Diamond) });
        add(any_search, "search path", Swatch::Line { colour: SEARCH_PATH, dashed: false, marker: Some(Marker::Diamond) });
        add(is_finite3(&log.start), "start", Swatch::Marker(Marker::Square, START));
        add(n > 0, "final position", Swatch::Marker(Marker::Diamond, FINAL));
        add(!log.last_plan.is_empty(), "last plan", Swatch::Line { colour: PLAN, dashed: true, marker: Some(Marker::Circle) });
        add(!log.waypoints.is_empty(), "waypoints", Swatch::Marker(Marker::Ring, WAYPOINT));
        e
    }
}

/// The surveillance bounds where finite, otherwise the extent of everything drawn plus a margin.
///
/// The scenario default is an unbounded world (only the ground at z = 0), so fitting to the data
/// is the common case, not an edge case. Every axis ends up finite and non-empty.
fn scene_extent(log: &FlightLog) -> Aabb {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut add = |p: &Vec3| {
        for k in 0..3 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    };
    for b in log.objects.iter().chain(&log.obstacles).chain(log.cuboids.iter().map(|(b, _)| b)) {
        add(&b.min);
        add(&b.max);
    }
    log.positions.iter().chain(&log.waypoints).chain(&log.last_plan).chain([&log.start]).for_each(&mut add);

    let bounds = log.bounds.unwrap_or(Aabb { min: [f64::NEG_INFINITY; 3], max: [f64::INFINITY; 3] });
    let mut extent = Aabb { min: [0.0; 3], max: [1.0; 3] };
    for k in 0..3 {
        let (dlo, dhi) = if lo[k] <= hi[k] { (lo[k], hi[k]) } else { (0.0, 0.0) };
        let margin = (DATA_MARGIN * (dhi - dlo)).max(0.5);
        let min = if bounds.min[k].is_finite() { bounds.min[k] } else { dlo - margin };
        let max = if bounds.max[k].is_finite() { bounds.max[k] } else { dhi + margin };
        // Guard against data lying entirely beyond a finite bound on the other side.
        let (min, max) = if max > min { (min, max) } else { (min.min(max), min.min(max) + 1.0) };
        extent.min[k] = min;
        extent.max[k] = max;
    }
    extent
}

/// `b` cut down to `extent`, or `None` when nothing of it is inside (or it has NaN corners).
fn clip(b: &Aabb, extent: &Aabb) -> Option<Aabb> {
    let min = [0, 1, 2].map(|k| b.min[k].max(extent.min[k]));
    let max = [0, 1, 2].map(|k| b.max[k].min(extent.max[k]));
    (0..3).all(|k| min[k] <= max[k]).then_some(Aabb { min, max })
}

fn is_finite3(p: &Vec3) -> bool {
    p.iter().all(|v| v.is_finite())
}

fn dot(a: &Vec3, b: &Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn corners(b: &Aabb) -> [Vec3; 8] {
    std::array::from_fn(|i| [0, 1, 2].map(|k| if i >> k & 1 == 1 { b.max[k] } else { b.min[k] }))
}

/// The 12 edges of a box, as pairs of corners that differ in one coordinate.
fn edges(b: &Aabb) -> Vec<(Vec3, Vec3)> {
    let c = corners(b);
    (0..8).flat_map(|i| [1, 2, 4].into_iter().filter(move |bit| i & bit == 0).map(move |bit| (c[i], c[i | bit]))).collect()
}

// ---------------------------------------------------------------------------------------------
// Axis ticks and text.
// ---------------------------------------------------------------------------------------------

/// About `n` round tick values (1, 2 or 5 times a power of ten) inside `[lo, hi]`, so labels read
/// as metres or steps rather than arbitrary fractions of the range.
fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi < lo {
        return Vec::new();
    }
    if hi == lo || n == 0 {
        return vec![lo];
    }
    let raw = (hi - lo) / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * mag).find(|s| *s >= raw * (1.0 - 1e-9)).unwrap_or(10.0 * mag);
    // The small slack keeps a tick sitting exactly on `lo` or `hi` despite rounding (0.3 / 0.1 > 3).
    let first = (lo / step - 1e-9).ceil();
    let last = (hi / step + 1e-9).floor();
    let count = (last - first).max(-1.0) as i64 + 1;
    (0..count.min(1000)).map(|i| (first + i as f64) * step).map(|t| if t.abs() < step * 1e-9 { 0.0 } else { t }).collect()
}

/// Labels for `ticks` with as many decimals as their spacing needs, the same for all of them.
fn tick_labels(ticks: &[f64]) -> Vec<String> {
    let step = if ticks.len() >= 2 { ticks[1] - ticks[0] } else { 1.0 };
    let decimals = if step >= 1.0 { 0 } else { (-step.log10().floor()).clamp(0.0, 6.0) as usize };
    ticks.iter().map(|t| format!("{t:.decimals$}")).collect()
}

/// Escapes text for SVG character data and attribute values.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

fn title(log: &FlightLog, view: &str) -> String {
    if log.scenario.is_empty() {
        view.to_string()
    } else {
        format!("{} \u{2014} {view}", log.scenario)
    }
}

#[cfg(test)]
mod tests;
