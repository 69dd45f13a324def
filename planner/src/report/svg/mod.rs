//! SVG pictures of a flight, in the style of the paper's Fig. 4b, 5 and 6: an oblique 3D view,
//! the x-y and x-z views and, with an assessment phase, the distance to each waypoint over time.
//!
//! The SVG is written as plain text so the planner needs no plotting dependency; every number
//! goes through the [`Svg`] builder, which drops anything non-finite instead of writing `NaN`.

use std::fmt::{self, Write as _};
use std::io;
use std::path::{Path, PathBuf};

use runtime::write_atomic;

use super::FlightLog;
use crate::model::geometry::{Aabb, Vec3};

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
pub fn write_plots(dir: &Path, log: &FlightLog) -> io::Result<Vec<PathBuf>> {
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

// ---------------------------------------------------------------------------------------------
// SVG builder.
// ---------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    fn unique_dir(tag: &str) -> PathBuf {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        std::env::temp_dir().join(format!("planner_svg_{tag}_{}_{n}", std::process::id()))
    }

    fn sample_log() -> FlightLog {
        FlightLog {
            scenario: "demo & <test>".to_string(),
            bounds: Some(Aabb::new([f64::NEG_INFINITY, -5.0, 0.0], [f64::INFINITY, f64::INFINITY, f64::INFINITY])),
            objects: vec![Aabb::new([4.0, 4.0, 0.0], [6.0, 6.0, 3.0])],
            obstacles: vec![Aabb::new([8.0, 0.0, 0.0], [9.0, 2.0, f64::INFINITY])],
            cuboids: vec![(Aabb::new([3.0, 3.0, 0.0], [5.0, 7.0, 4.0]), true), (Aabb::new([5.0, 3.0, 0.0], [7.0, 7.0, 4.0]), false)],
            start: [0.0, 0.0, 2.0],
            positions: vec![[1.0, 0.5, 2.5], [2.0, 1.0, 3.0], [3.0, 2.0, 4.0], [4.0, 2.5, 4.5], [f64::NAN, 3.0, 5.0]],
            phases: vec![Phase::Assessment, Phase::Assessment, Phase::Assessment, Phase::Search, Phase::Search],
            waypoints: vec![[5.0, 5.0, 6.0]],
            last_plan: vec![[4.5, 3.0, 5.0], [5.0, 3.5, 5.0], [5.5, 4.0, 5.0]],
        }
    }

    fn check_svg(path: &Path) -> String {
        let text = fs::read_to_string(path).expect("read svg");
        let t = text.trim();
        assert!(t.starts_with("<svg"), "{} does not start with <svg", path.display());
        assert!(t.ends_with("</svg>"), "{} does not end with </svg>", path.display());
        assert!(!text.contains("NaN"), "{} contains NaN", path.display());
        assert!(!text.contains("inf"), "{} contains an infinity", path.display());
        text
    }

    #[test]
    fn writes_all_four_plots() {
        let dir = unique_dir("full");
        let paths = write_plots(&dir, &sample_log()).expect("write plots");
        let names: Vec<_> = paths.iter().map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned())).collect();
        assert_eq!(names, ["view_3d.svg", "top.svg", "side.svg", "assessment_distance.svg"].map(|n| Some(n.to_string())).to_vec());
        for p in &paths {
            assert!(p.exists());
            let text = check_svg(p);
            assert!(text.contains("<polyline") || text.contains("<path"), "{} has no line", p.display());
            assert!(text.contains("demo &amp; &lt;test&gt;"), "{} lacks the escaped title", p.display());
        }
        let distance = fs::read_to_string(&paths[3]).expect("read distance plot");
        assert!(distance.contains(">w1<") && distance.contains("time step") && distance.contains("L1 distance [m]"));
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn empty_log_writes_three_plots() {
        let dir = unique_dir("empty");
        let paths = write_plots(&dir, &FlightLog::default()).expect("write plots");
        assert_eq!(paths.len(), 3);
        for p in &paths {
            check_svg(p);
        }
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn infinite_bounds_fall_back_to_data_plus_margin() {
        let log = sample_log();
        let e = scene_extent(&log);
        assert_eq!(e.min[1], -5.0);
        assert_eq!(e.min[2], 0.0);
        // x data spans 0..9 (the NaN is skipped), so a 0.9 m margin on either side.
        assert!((e.min[0] + 0.9).abs() < 1e-9 && (e.max[0] - 9.9).abs() < 1e-9, "{e:?}");
        assert!(e.max[2] > 6.0 && e.max[2].is_finite());
    }

    #[test]
    fn nice_ticks_are_round_and_inside() {
        assert_eq!(nice_ticks(0.0, 10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(nice_ticks(-0.9, 9.9, 6), vec![0.0, 2.0, 4.0, 6.0, 8.0]);
        assert_eq!(tick_labels(&nice_ticks(0.0, 0.3, 3)), ["0.0", "0.1", "0.2", "0.3"]);
        assert!(nice_ticks(f64::NEG_INFINITY, 1.0, 5).is_empty());
        assert_eq!(nice_ticks(2.0, 2.0, 5), vec![2.0]);
    }

    /// The `points` of every `<polyline>` drawn in `colour`.
    fn polylines(svg: &str, colour: Rgb) -> Vec<String> {
        let stroke = format!(r#"stroke="{colour}""#);
        svg.lines()
            .filter(|l| l.starts_with("<polyline") && l.contains(&stroke))
            .filter_map(|l| l.split(r#"points=""#).nth(1).and_then(|r| r.split('"').next()).map(str::to_string))
            .collect()
    }

    /// The `points` of every `<polygon>` whose fill is `colour`.
    fn polygons(svg: &str, colour: Rgb) -> Vec<String> {
        let fill = format!(r#"fill="{colour}""#);
        svg.lines()
            .filter(|l| l.starts_with("<polygon") && l.contains(&fill))
            .filter_map(|l| l.split(r#"points=""#).nth(1).and_then(|r| r.split('"').next()).map(str::to_string))
            .collect()
    }

    /// The paper's Fig. 5 world (scenarios/paper-fig5.toml: bounds 600 x 400 x 120 m, the cube
    /// [225, 180, 0] .. [285, 240, 60], start [60, 230, 10]) and the first two steps of a search
    /// path from the start.
    fn fig5_log() -> FlightLog {
        FlightLog {
            scenario: "paper-fig5".into(),
            bounds: Some(Aabb::new([0.0; 3], [600.0, 400.0, 120.0])),
            objects: vec![Aabb::new([225.0, 180.0, 0.0], [285.0, 240.0, 60.0])],
            start: [60.0, 230.0, 10.0],
            positions: vec![[75.0, 230.0, 10.0], [90.0, 215.0, 25.0]],
            phases: vec![Phase::Search, Phase::Search],
            ..Default::default()
        }
    }

    /// Top view of fig5, by hand: the 600 x 400 m world in the 540 x 490 px plot area (left 80,
    /// top 50) at the same scale on both axes, s = min(540 / 600, 490 / 400) = 0.9 px/m, so
    /// 540 x 360 px, centred vertically: top 50 + (490 - 360) / 2 = 115, bottom 475. A point
    /// (x, y) is at (80 + 0.9 x, 475 - 0.9 y): the start (60, 230) at (134, 268).
    #[test]
    fn top_view_puts_fig5_at_its_hand_computed_pixels() {
        let svg = render_ortho(&Scene::new(&fig5_log()), &OrthoView::TOP);
        assert_eq!(polylines(&svg, SEARCH_PATH), ["134.00,268.00 147.50,268.00 161.00,281.50"], "{svg}");
        // The cube: (225, 180) .. (285, 240); the second polygon of that fill is its legend swatch.
        assert_eq!(polygons(&svg, OBJECT)[0], "282.50,313.00 336.50,313.00 336.50,259.00 282.50,259.00");
        // The start marker, a square of half side 5.5 px around (134, 268).
        assert!(polygons(&svg, START).contains(&"128.50,262.50 139.50,262.50 139.50,273.50 128.50,273.50".to_string()), "{svg}");
        // The frame is the world's extent.
        assert!(svg.contains(r#"<polygon points="80.00,115.00 620.00,115.00 620.00,475.00 80.00,475.00" fill="none""#), "{svg}");
    }

    /// Side view of fig5 (x-z), by hand: at s = 0.9 px/m the 120 m of height would be 108 px,
    /// below the minimum of 35 % of 490 px = 171.5 px, so the z range grows upwards to
    /// 171.5 / 0.9 = 190.6 m (the ground stays on the bottom edge): top 50 + (490 - 171.5) / 2 =
    /// 209.25, bottom 380.75. A point (x, z) is at (80 + 0.9 x, 380.75 - 0.9 z).
    #[test]
    fn side_view_puts_fig5_at_its_hand_computed_pixels() {
        let svg = render_ortho(&Scene::new(&fig5_log()), &OrthoView::SIDE);
        assert_eq!(polylines(&svg, SEARCH_PATH), ["134.00,371.75 147.50,371.75 161.00,358.25"], "{svg}");
        assert_eq!(polygons(&svg, OBJECT)[0], "282.50,380.75 336.50,380.75 336.50,326.75 282.50,326.75");
        assert!(svg.contains(r#"<polygon points="80.00,209.25 620.00,209.25 620.00,380.75 80.00,380.75" fill="none""#), "{svg}");
    }

    /// 3D view of fig5: the projection pinned at the values it has today (a change of camera,
    /// stretch or fit moves them), and its directions checked: +x to the right, +y into the
    /// picture (up on the screen), +z up.
    #[test]
    fn view_3d_puts_fig5_where_it_was_and_keeps_the_axes_directions() {
        let log = fig5_log();
        let scene = Scene::new(&log);
        let cam = Camera::fit(&scene.extent, &VIEW3_AREA);
        let px = |p: Vec3| {
            let q = cam.project(&p);
            ((q.0 * 100.0).round() / 100.0, (q.1 * 100.0).round() / 100.0)
        };
        let start = px(log.start);
        let svg = render_3d(&scene);
        let path = polylines(&svg, SEARCH_PATH);
        assert_eq!(path.len(), 1, "{svg}");
        assert!(path[0].starts_with(&format!("{:.2},{:.2} ", start.0, start.1)), "{} vs {start:?}", path[0]);
        assert_eq!(start, START_3D_FIG5, "the fig5 start moved in the 3D view");
        let (dx, dy, dz) = (px([70.0, 230.0, 10.0]), px([60.0, 240.0, 10.0]), px([60.0, 230.0, 20.0]));
        assert!(dx.0 > start.0, "+x runs left to right");
        assert!(dy.1 < start.1, "+y recedes (up the picture)");
        assert!(dz.1 < start.1 && (dz.0 - start.0).abs() < 1e-9, "+z is straight up");
        // The world box fills the drawing area on one axis and stays inside it on the other.
        let corners: Vec<Px> = corners(&scene.extent).iter().map(|c| cam.project(c)).collect();
        let (l, r) = corners.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (t, b) = corners.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let fills_x = (l - VIEW3_AREA.left).abs() < 1e-6 && (r - VIEW3_AREA.right).abs() < 1e-6;
        let fills_y = (t - VIEW3_AREA.top).abs() < 1e-6 && (b - VIEW3_AREA.bottom).abs() < 1e-6;
        assert!(fills_x || fills_y, "box spans x {l}..{r}, y {t}..{b}");
        assert!(l >= VIEW3_AREA.left - 1e-6 && r <= VIEW3_AREA.right + 1e-6 && t >= VIEW3_AREA.top - 1e-6 && b <= VIEW3_AREA.bottom + 1e-6);
    }

    /// Pixel of the fig5 start in the 3D view (see `view_3d_puts_fig5_where_it_was_...`).
    const START_3D_FIG5: Px = (246.96, 327.99);

    /// The distance plot, by hand: L1 distances 100, 75, 42, 21, 0 m at steps 0..4 to one
    /// waypoint; x spans the steps over the 540 px plot area (135 px per step from 80), y spans
    /// 0 .. 1.05 * 100 m over 490 px (4.667 px/m up from 540).
    #[test]
    fn distance_plot_puts_each_step_at_its_hand_computed_pixel() {
        let log = FlightLog {
            waypoints: vec![[0.0, 0.0, 0.0]],
            positions: vec![[100.0, 0.0, 0.0], [50.0, 25.0, 0.0], [0.0, 0.0, 42.0], [-7.0, -7.0, 7.0], [0.0, 0.0, 0.0]],
            phases: vec![Phase::Assessment; 5],
            ..Default::default()
        };
        let svg = render_distance(&log);
        assert_eq!(polylines(&svg, PALETTE[0]), ["80.00,73.33 215.00,190.00 350.00,344.00 485.00,442.00 620.00,540.00"], "{svg}");
    }

    #[test]
    fn escapes_markup() {
        assert_eq!(esc("a & <b>"), "a &amp; &lt;b&gt;");
    }
}
