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
use interfaces::Phase;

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

/// A pixel position (x right, y down).
type Px = (f64, f64);

#[derive(Clone, Copy, PartialEq, Debug)]
struct Rgb(u8, u8, u8);

impl Rgb {
    /// The colour darkened (`f < 1`) or lightened towards white (`f > 1`); used to shade box faces.
    fn scaled(self, f: f64) -> Rgb {
        let ch = |c: u8| {
            let c = c as f64;
            let v = if f <= 1.0 { c * f } else { c + (255.0 - c) * (f - 1.0).min(1.0) };
            v.round().clamp(0.0, 255.0) as u8
        };
        Rgb(ch(self.0), ch(self.1), ch(self.2))
    }
}

impl fmt::Display for Rgb {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// A pixel rectangle (the plot area inside the margins).
#[derive(Clone, Copy)]
struct PxRect {
    left: f64,
    top: f64,
    right: f64,
    bottom: f64,
}

impl PxRect {
    fn width(&self) -> f64 {
        self.right - self.left
    }
    fn height(&self) -> f64 {
        self.bottom - self.top
    }
}

/// An SVG document under construction.
///
/// Elements with any non-finite coordinate are dropped (polylines are split around such points),
/// which is what keeps `NaN` out of the files whatever the log contains. Writing into a `String`
/// cannot fail, so the `fmt::Result`s are discarded.
struct Svg {
    out: String,
}

impl Svg {
    fn new(width: f64, height: f64) -> Self {
        let mut out = String::new();
        let _ = writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="Helvetica, Arial, sans-serif" font-size="12">"#
        );
        let _ = writeln!(out, r#"<rect x="0" y="0" width="{width}" height="{height}" fill="white"/>"#);
        Svg { out }
    }

    fn finish(mut self) -> String {
        self.out.push_str("</svg>\n");
        self.out
    }

    fn raw(&mut self, s: &str) {
        self.out.push_str(s);
        self.out.push('\n');
    }

    fn line(&mut self, a: Px, b: Px, style: &str) {
        if finite(&[a, b]) {
            let _ = writeln!(self.out, r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" {style}/>"#, a.0, a.1, b.0, b.1);
        }
    }

    /// Many independent segments as one `<path>` (grids, wireframes), which keeps files small.
    fn segments(&mut self, segs: &[(Px, Px)], style: &str) {
        let mut d = String::new();
        for (a, b) in segs.iter().filter(|(a, b)| finite(&[*a, *b])) {
            let _ = write!(d, "M{:.2} {:.2}L{:.2} {:.2}", a.0, a.1, b.0, b.1);
        }
        if !d.is_empty() {
            let _ = writeln!(self.out, r#"<path d="{d}" fill="none" {style}/>"#);
        }
    }

    /// A polyline, split into pieces around non-finite points; pieces of one point are dropped.
    fn polyline(&mut self, pts: &[Px], style: &str) {
        for run in pts.split(|p| !finite(&[*p])) {
            if run.len() >= 2 {
                let _ = writeln!(self.out, r#"<polyline points="{}" fill="none" {style}/>"#, points(run));
            }
        }
    }

    fn polygon(&mut self, pts: &[Px], style: &str) {
        if pts.len() >= 3 && finite(pts) {
            let _ = writeln!(self.out, r#"<polygon points="{}" {style}/>"#, points(pts));
        }
    }

    fn circle(&mut self, c: Px, r: f64, style: &str) {
        if finite(&[c]) {
            let _ = writeln!(self.out, r#"<circle cx="{:.2}" cy="{:.2}" r="{r:.2}" {style}/>"#, c.0, c.1);
        }
    }

    /// Text at `at`; `attrs` carries anchor, size and so on. The text itself is escaped here.
    fn text(&mut self, at: Px, text: &str, attrs: &str) {
        if finite(&[at]) {
            let _ = writeln!(self.out, r#"<text x="{:.2}" y="{:.2}" {attrs}>{}</text>"#, at.0, at.1, esc(text));
        }
    }

    fn title(&mut self, width: f64, text: &str) {
        self.text((width / 2.0, 28.0), text, r#"text-anchor="middle" font-size="17" font-weight="bold""#);
    }

    /// Starts a group clipped to `area`, so stray points (outside finite bounds) stay in the frame.
    fn begin_clip(&mut self, id: &str, area: &PxRect) {
        let _ = writeln!(
            self.out,
            r#"<clipPath id="{id}"><rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}"/></clipPath><g clip-path="url(#{id})">"#,
            area.left,
            area.top,
            area.width(),
            area.height()
        );
    }

    fn end_group(&mut self) {
        self.raw("</g>");
    }

    fn marker(&mut self, kind: Marker, c: Px, r: f64, colour: Rgb) {
        let edge = colour.scaled(0.6);
        match kind {
            Marker::Square => self.polygon(
                &[(c.0 - r, c.1 - r), (c.0 + r, c.1 - r), (c.0 + r, c.1 + r), (c.0 - r, c.1 + r)],
                &format!(r#"fill="{colour}" stroke="{edge}" stroke-width="1""#),
            ),
            Marker::Diamond => self.polygon(
                &[(c.0, c.1 - r), (c.0 + r, c.1), (c.0, c.1 + r), (c.0 - r, c.1)],
                &format!(r#"fill="{colour}" stroke="{edge}" stroke-width="0.8""#),
            ),
            Marker::Circle => self.circle(c, r, &format!(r#"fill="{colour}" stroke="{edge}" stroke-width="0.8""#)),
            Marker::Ring => self.circle(c, r, &format!(r#"fill="white" fill-opacity="0.6" stroke="{colour}" stroke-width="2""#)),
        }
    }
}

fn finite(pts: &[Px]) -> bool {
    pts.iter().all(|p| p.0.is_finite() && p.1.is_finite())
}

fn points(pts: &[Px]) -> String {
    let mut s = String::with_capacity(pts.len() * 16);
    for (i, p) in pts.iter().enumerate() {
        let _ = write!(s, "{}{:.2},{:.2}", if i > 0 { " " } else { "" }, p.0, p.1);
    }
    s
}

#[derive(Clone, Copy)]
enum Marker {
    Square,
    Diamond,
    Circle,
    /// Hollow circle, for waypoints, so what lies under them stays visible.
    Ring,
}

enum Swatch {
    Fill(Rgb),
    Outline(Rgb),
    Line { colour: Rgb, dashed: bool, marker: Option<Marker> },
    Marker(Marker, Rgb),
}

struct LegendEntry {
    label: String,
    swatch: Swatch,
}

const LEGEND_ROW: f64 = 20.0;

/// Draws the legend as a framed column starting at `(x, y)`, at most `max_height` tall; entries
/// that do not fit are summarised as "+k more" rather than running off the picture.
fn draw_legend(svg: &mut Svg, x: f64, y: f64, max_height: f64, entries: &[LegendEntry]) {
    if entries.is_empty() {
        return;
    }
    let fit = (((max_height - 10.0) / LEGEND_ROW).floor().max(1.0)) as usize;
    let (shown, hidden) = if entries.len() > fit { (fit - 1, entries.len() - (fit - 1)) } else { (entries.len(), 0) };
    let rows = shown + usize::from(hidden > 0);
    let width = 158.0;
    svg.raw(&format!(
        r#"<rect x="{x:.2}" y="{y:.2}" width="{width}" height="{:.2}" fill="white" stroke="{}" stroke-width="1" rx="3"/>"#,
        rows as f64 * LEGEND_ROW + 8.0,
        Rgb(0xbb, 0xbb, 0xbb)
    ));
    for (i, e) in entries.iter().take(shown).enumerate() {
        let cy = y + 4.0 + LEGEND_ROW * (i as f64 + 0.5);
        let (sx, ex) = (x + 8.0, x + 32.0);
        let mid = (0.5 * (sx + ex), cy);
        match e.swatch {
            Swatch::Fill(c) => svg.polygon(
                &[(sx + 4.0, cy - 6.0), (ex - 4.0, cy - 6.0), (ex - 4.0, cy + 6.0), (sx + 4.0, cy + 6.0)],
                &format!(r#"fill="{c}" stroke="{}" stroke-width="0.8""#, c.scaled(0.55)),
            ),
            Swatch::Outline(c) => svg.polygon(
                &[(sx + 4.0, cy - 6.0), (ex - 4.0, cy - 6.0), (ex - 4.0, cy + 6.0), (sx + 4.0, cy + 6.0)],
                &format!(r#"fill="{c}" fill-opacity="0.08" stroke="{c}" stroke-width="1.5""#),
            ),
            Swatch::Line { colour, dashed, marker } => {
                let dash = if dashed { r#" stroke-dasharray="5,3""# } else { "" };
                svg.line((sx, cy), (ex, cy), &format!(r#"stroke="{colour}" stroke-width="2"{dash}"#));
                if let Some(m) = marker {
                    svg.marker(m, mid, 3.0, colour);
                }
            }
            Swatch::Marker(m, c) => svg.marker(m, mid, 5.0, c),
        }
        svg.text((ex + 8.0, cy), &e.label, r#"dominant-baseline="central""#);
    }
    if hidden > 0 {
        let cy = y + 4.0 + LEGEND_ROW * (shown as f64 + 0.5);
        svg.text((x + 40.0, cy), &format!("+{hidden} more"), r#"dominant-baseline="central" font-style="italic""#);
    }
}

// ---------------------------------------------------------------------------------------------
// 2D plots: top, side and the distance plot.
// ---------------------------------------------------------------------------------------------

/// Maps a world rectangle onto a pixel rectangle, world y up and pixel y down.
struct Canvas {
    area: PxRect,
    x: (f64, f64),
    y: (f64, f64),
}

impl Canvas {
    fn new(area: PxRect, x: (f64, f64), y: (f64, f64)) -> Self {
        Canvas { area, x, y }
    }

    /// Same scale on both axes: a top or side view that stretched one axis would misrepresent
    /// clearances around obstacles.
    ///
    /// The plot area shrinks to the data's aspect ratio (left-aligned, vertically centred in
    /// `avail`) rather than padding the world range, so the frame ends at the real extent and a
    /// side view shows no fake space below the ground. Only where that would leave the plot
    /// thinner than [`MIN_AREA_FRACTION`] of the space is the world range widened instead:
    /// symmetrically in x, upwards only in y so the ground stays on the bottom edge.
    fn equal_aspect(avail: PxRect, x: (f64, f64), y: (f64, f64)) -> Self {
        let s = (avail.width() / (x.1 - x.0)).min(avail.height() / (y.1 - y.0));
        let (mut x, mut y) = (x, y);
        let min_w = MIN_AREA_FRACTION * avail.width();
        if (x.1 - x.0) * s < min_w {
            let grow = 0.5 * (min_w / s - (x.1 - x.0));
            x = (x.0 - grow, x.1 + grow);
        }
        let min_h = MIN_AREA_FRACTION * avail.height();
        if (y.1 - y.0) * s < min_h {
            y.1 = y.0 + min_h / s;
        }
        let (w, h) = ((x.1 - x.0) * s, (y.1 - y.0) * s);
        let top = avail.top + 0.5 * (avail.height() - h);
        Canvas { area: PxRect { left: avail.left, top, right: avail.left + w, bottom: top + h }, x, y }
    }

    fn map(&self, x: f64, y: f64) -> Px {
        let a = &self.area;
        (a.left + (x - self.x.0) / (self.x.1 - self.x.0) * a.width(), a.bottom - (y - self.y.0) / (self.y.1 - self.y.0) * a.height())
    }

    fn x_ticks(&self) -> Vec<f64> {
        nice_ticks(self.x.0, self.x.1, (self.area.width() / 80.0).round().max(2.0) as usize)
    }

    fn y_ticks(&self) -> Vec<f64> {
        nice_ticks(self.y.0, self.y.1, (self.area.height() / 60.0).round().max(2.0) as usize)
    }

    /// Light grid lines at the ticks, drawn first so the data sits on top of them.
    fn draw_grid(&self, svg: &mut Svg) {
        let mut segs = Vec::new();
        for t in self.x_ticks() {
            segs.push((self.map(t, self.y.0), self.map(t, self.y.1)));
        }
        for t in self.y_ticks() {
            segs.push((self.map(self.x.0, t), self.map(self.x.1, t)));
        }
        svg.segments(&segs, &format!(r#"stroke="{GRID}" stroke-width="1""#));
    }

    /// Frame, tick marks, tick labels and axis labels, drawn last so data never hides them.
    fn draw_axes(&self, svg: &mut Svg, x_label: &str, y_label: &str) {
        let a = &self.area;
        svg.polygon(
            &[(a.left, a.top), (a.right, a.top), (a.right, a.bottom), (a.left, a.bottom)],
            &format!(r#"fill="none" stroke="{INK}" stroke-width="1""#),
        );
        let tick_style = format!(r#"stroke="{INK}" stroke-width="1""#);
        let xt = self.x_ticks();
        for (t, label) in xt.iter().zip(tick_labels(&xt)) {
            let (px, _) = self.map(*t, self.y.0);
            svg.line((px, a.bottom), (px, a.bottom + 5.0), &tick_style);
            svg.text((px, a.bottom + 18.0), &label, r#"text-anchor="middle" font-size="11""#);
        }
        let yt = self.y_ticks();
        for (t, label) in yt.iter().zip(tick_labels(&yt)) {
            let (_, py) = self.map(self.x.0, *t);
            svg.line((a.left - 5.0, py), (a.left, py), &tick_style);
            svg.text((a.left - 8.0, py), &label, r#"text-anchor="end" dominant-baseline="central" font-size="11""#);
        }
        svg.text((0.5 * (a.left + a.right), a.bottom + 40.0), x_label, r#"text-anchor="middle" font-size="13""#);
        let (lx, ly) = (a.left - 52.0, 0.5 * (a.top + a.bottom));
        svg.text((lx, ly), y_label, &format!(r#"text-anchor="middle" font-size="13" transform="rotate(-90 {lx:.2} {ly:.2})""#));
    }
}

/// An axis-aligned orthographic view of the scene.
struct OrthoView {
    name: &'static str,
    /// World axes shown horizontally and vertically.
    h: usize,
    v: usize,
    /// Unit vector towards the viewer, for drawing the far boxes first.
    toward: Vec3,
}

impl OrthoView {
    const TOP: OrthoView = OrthoView { name: "top view (x-y)", h: 0, v: 1, toward: [0.0, 0.0, 1.0] };
    const SIDE: OrthoView = OrthoView { name: "side view (x-z)", h: 0, v: 2, toward: [0.0, -1.0, 0.0] };
}

const AXIS_NAMES: [&str; 3] = ["x [m]", "y [m]", "z [m]"];
const PLOT_W: f64 = 800.0;
const PLOT_H: f64 = 600.0;
/// Plot area of the 800x600 pictures; the right-hand column holds the legend.
const PLOT_AREA: PxRect = PxRect { left: 80.0, top: 50.0, right: 620.0, bottom: 540.0 };

fn render_ortho(scene: &Scene, view: &OrthoView) -> String {
    let (h, v) = (view.h, view.v);
    let e = &scene.extent;
    let canvas = Canvas::equal_aspect(PLOT_AREA, (e.min[h], e.max[h]), (e.min[v], e.max[v]));
    let at = |p: &Vec3| canvas.map(p[h], p[v]);
    let rect = |b: &Aabb| {
        [canvas.map(b.min[h], b.min[v]), canvas.map(b.max[h], b.min[v]), canvas.map(b.max[h], b.max[v]), canvas.map(b.min[h], b.max[v])]
    };

    let mut svg = Svg::new(PLOT_W, PLOT_H);
    canvas.draw_grid(&mut svg);
    svg.begin_clip("plot", &canvas.area);

    let mut solids: Vec<&SceneBox> = scene.solids().collect();
    solids.sort_by(|a, b| dot(&a.aabb.centre(), &view.toward).total_cmp(&dot(&b.aabb.centre(), &view.toward)));
    for b in solids {
        let c = if b.kind == Kind::Object { OBJECT } else { OBSTACLE };
        svg.polygon(&rect(&b.aabb), &format!(r#"fill="{c}" stroke="{}" stroke-width="1""#, c.scaled(0.55)));
    }
    for (b, visited) in scene.cuboids() {
        let c = if visited { VISITED } else { UNVISITED };
        svg.polygon(&rect(b), &format!(r#"fill="{c}" fill-opacity="0.06" stroke="{c}" stroke-width="1.3""#));
    }
    draw_flight(&mut svg, scene, &at);
    svg.end_group();

    canvas.draw_axes(&mut svg, AXIS_NAMES[h], AXIS_NAMES[v]);
    svg.title(PLOT_W, &title(scene.log, view.name));
    let legend_top = canvas.area.top.min(PLOT_H - 40.0 - LEGEND_ROW * scene.legend().len() as f64).max(PLOT_AREA.top);
    draw_legend(&mut svg, canvas.area.right + 15.0, legend_top, PLOT_H - legend_top - 20.0, &scene.legend());
    svg.finish()
}

/// Path, markers, last plan, waypoints, start and final position, in pixels given by `at`.
/// Shared by all three scene views so the colour code cannot drift between them.
fn draw_flight(svg: &mut Svg, scene: &Scene, at: &dyn Fn(&Vec3) -> Px) {
    let log = scene.log;
    for (assess, run) in scene.path_runs() {
        let c = if assess { ASSESS_PATH } else { SEARCH_PATH };
        let pts: Vec<Px> = run.iter().map(at).collect();
        svg.polyline(&pts, &format!(r#"stroke="{c}" stroke-width="1.8" stroke-linejoin="round""#));
    }
    for (i, p) in log.positions.iter().enumerate() {
        let c = if scene.is_assessment(i) { ASSESS_PATH } else { SEARCH_PATH };
        svg.marker(Marker::Diamond, at(p), 2.6, c);
    }

    let plan: Vec<Px> = log.last_plan.iter().map(at).collect();
    svg.polyline(&plan, &format!(r#"stroke="{PLAN}" stroke-width="1.5" stroke-dasharray="5,3""#));
    for p in &plan {
        svg.marker(Marker::Circle, *p, 3.2, PLAN);
    }

    for (j, w) in log.waypoints.iter().enumerate() {
        let p = at(w);
        svg.marker(Marker::Ring, p, 6.0, WAYPOINT);
        svg.text((p.0 + 8.0, p.1 - 8.0), &format!("w{}", j + 1), &format!(r#"fill="{}" font-size="11""#, WAYPOINT.scaled(0.7)));
    }
    svg.marker(Marker::Square, at(&log.start), 5.5, START);
    if let Some(last) = log.positions.last() {
        svg.marker(Marker::Diamond, at(last), 7.5, FINAL);
    }
}

/// The paper's Fig. 4b: L1 distance from the executed assessment positions to each waypoint.
/// A waypoint counts as reached when its curve touches zero (up to the camera tolerance).
fn render_distance(log: &FlightLog) -> String {
    let steps: Vec<(usize, &Vec3)> =
        log.positions.iter().enumerate().filter(|(i, p)| log.phases.get(*i).is_some_and(|ph| *ph == ASSESSMENT) && is_finite3(p)).collect();
    let l1 = |p: &Vec3, w: &Vec3| (0..3).map(|k| (p[k] - w[k]).abs()).sum::<f64>();
    let series: Vec<Vec<Option<(f64, f64)>>> = log
        .waypoints
        .iter()
        .map(|w| {
            // A gap in the step indices (phases interleaved) breaks the line instead of bridging it.
            let mut pts = Vec::with_capacity(steps.len());
            let mut prev: Option<usize> = None;
            for &(i, p) in &steps {
                if prev.is_some_and(|q| q + 1 != i) {
                    pts.push(None);
                }
                pts.push(Some((i as f64, l1(p, w))));
                prev = Some(i);
            }
            pts
        })
        .collect();

    let (t0, t1) = match (steps.first(), steps.last()) {
        (Some(a), Some(b)) => (a.0 as f64, (b.0 as f64).max(a.0 as f64 + 1.0)),
        _ => (0.0, 1.0),
    };
    let d_max = series.iter().flatten().flatten().map(|p| p.1).filter(|d| d.is_finite()).fold(0.0, f64::max);
    let y_top = if d_max > 0.0 { d_max * 1.05 } else { 1.0 };
    let canvas = Canvas::new(PLOT_AREA, (t0, t1), (0.0, y_top));

    let mut svg = Svg::new(PLOT_W, PLOT_H);
    canvas.draw_grid(&mut svg);
    svg.begin_clip("plot", &canvas.area);
    let with_markers = steps.len() <= 200;
    let mut legend = Vec::with_capacity(series.len());
    for (j, s) in series.iter().enumerate() {
        let c = PALETTE[j % PALETTE.len()];
        // `None` becomes a NaN pixel, which `Svg::polyline` treats as a break.
        let px: Vec<Px> = s.iter().map(|p| p.map_or((f64::NAN, f64::NAN), |(t, d)| canvas.map(t, d))).collect();
        svg.polyline(&px, &format!(r#"stroke="{c}" stroke-width="1.8" stroke-linejoin="round""#));
        if with_markers {
            for p in &px {
                svg.circle(*p, 2.2, &format!(r#"fill="{c}""#));
            }
        }
        legend.push(LegendEntry {
            label: format!("w{}", j + 1),
            swatch: Swatch::Line { colour: c, dashed: false, marker: with_markers.then_some(Marker::Circle) },
        });
    }
    svg.end_group();
    if steps.is_empty() {
        let a = &canvas.area;
        svg.text(
            (0.5 * (a.left + a.right), 0.5 * (a.top + a.bottom)),
            "no assessment-phase positions",
            r##"text-anchor="middle" font-size="14" fill="#888888""##,
        );
    }
    canvas.draw_axes(&mut svg, "time step", "L1 distance [m]");
    svg.title(PLOT_W, &title(log, "distance to waypoints (assessment)"));
    draw_legend(&mut svg, PLOT_AREA.right + 15.0, PLOT_AREA.top, PLOT_H - PLOT_AREA.top - 20.0, &legend);
    svg.finish()
}

// ---------------------------------------------------------------------------------------------
// 3D view.
// ---------------------------------------------------------------------------------------------

const VIEW3_W: f64 = 900.0;
const VIEW3_H: f64 = 700.0;
/// Leaves room around the box for the tick labels, which sit outside its edges.
const VIEW3_AREA: PxRect = PxRect { left: 95.0, top: 65.0, right: 700.0, bottom: 630.0 };

/// Oblique orthographic camera: world point -> stretched box coordinates -> pixels.
struct Camera {
    origin: Vec3,
    /// Per-axis factor applied before projecting (see [`MIN_BOX_ASPECT`]).
    stretch: Vec3,
    right: Vec3,
    up: Vec3,
    /// Unit vector from the scene towards the viewer; larger `depth` is nearer.
    toward: Vec3,
    scale: f64,
    offset: Px,
}

impl Camera {
    /// A camera whose picture of `extent` fills `area` as far as the aspect ratio allows.
    fn fit(extent: &Aabb, area: &PxRect) -> Self {
        let (az, el) = (AZIMUTH_DEG.to_radians(), ELEVATION_DEG.to_radians());
        let size = extent.size();
        let longest = size.iter().copied().fold(0.0, f64::max);
        let stretch = size.map(|s| if s > 0.0 { s.max(MIN_BOX_ASPECT * longest) / s } else { 1.0 });
        let mut cam = Camera {
            origin: extent.min,
            stretch,
            right: [az.cos(), az.sin(), 0.0],
            up: [-el.sin() * az.sin(), el.sin() * az.cos(), el.cos()],
            toward: [az.sin() * el.cos(), -az.cos() * el.cos(), el.sin()],
            scale: 1.0,
            offset: (0.0, 0.0),
        };
        let uv: Vec<(f64, f64)> = corners(extent).iter().map(|c| cam.plane(c)).collect();
        let (umin, umax) = uv.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (vmin, vmax) = uv.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        cam.scale = (area.width() / (umax - umin).max(1e-9)).min(area.height() / (vmax - vmin).max(1e-9));
        cam.offset = (
            0.5 * (area.left + area.right) - cam.scale * 0.5 * (umin + umax),
            0.5 * (area.top + area.bottom) + cam.scale * 0.5 * (vmin + vmax),
        );
        cam
    }

    fn box_coords(&self, p: &Vec3) -> Vec3 {
        [0, 1, 2].map(|k| (p[k] - self.origin[k]) * self.stretch[k])
    }

    /// Coordinates in the picture plane before scaling (v up).
    fn plane(&self, p: &Vec3) -> (f64, f64) {
        let q = self.box_coords(p);
        (dot(&q, &self.right), dot(&q, &self.up))
    }

    fn project(&self, p: &Vec3) -> Px {
        let (u, v) = self.plane(p);
        (self.offset.0 + self.scale * u, self.offset.1 - self.scale * v)
    }

    fn depth(&self, p: &Vec3) -> f64 {
        dot(&self.box_coords(p), &self.toward)
    }

    /// Screen direction (unit, pixels) of a world direction, for pushing labels off an edge.
    fn screen_dir(&self, d: &Vec3) -> Px {
        let q = [0, 1, 2].map(|k| d[k] * self.stretch[k]);
        let (u, v) = (dot(&q, &self.right), -dot(&q, &self.up));
        let n = (u * u + v * v).sqrt();
        if n > 1e-12 {
            (u / n, v / n)
        } else {
            (0.0, 1.0)
        }
    }
}

fn render_3d(scene: &Scene) -> String {
    let e = &scene.extent;
    let cam = Camera::fit(e, &VIEW3_AREA);
    let mut svg = Svg::new(VIEW3_W, VIEW3_H);

    // For each axis, the coordinate of the box side facing away from the viewer (the back panes)
    // and of the side facing it (where the axes and their labels go).
    let far = [0, 1, 2].map(|k| if cam.toward[k] > 0.0 { e.min[k] } else { e.max[k] });
    let near = [0, 1, 2].map(|k| if cam.toward[k] > 0.0 { e.max[k] } else { e.min[k] });
    let ticks: [Vec<f64>; 3] = [0, 1, 2].map(|k| nice_ticks(e.min[k], e.max[k], if k == 2 { 5 } else { 6 }));
    draw_panes(&mut svg, &cam, e, &far, &ticks);

    let mut solids: Vec<&SceneBox> = scene.solids().collect();
    solids.sort_by(|a, b| cam.depth(&a.aabb.centre()).total_cmp(&cam.depth(&b.aabb.centre())));
    for b in solids {
        draw_solid_3d(&mut svg, &cam, &b.aabb, if b.kind == Kind::Object { OBJECT } else { OBSTACLE });
    }
    for (b, visited) in scene.cuboids() {
        let c = if visited { VISITED } else { UNVISITED };
        let segs: Vec<(Px, Px)> = edges(b).iter().map(|(p, q)| (cam.project(p), cam.project(q))).collect();
        svg.segments(&segs, &format!(r#"stroke="{c}" stroke-width="1.1" stroke-opacity="0.9""#));
    }
    draw_flight(&mut svg, scene, &|p: &Vec3| cam.project(p));

    draw_axes_3d(&mut svg, &cam, e, &far, &near, &ticks);
    svg.title(VIEW3_W, &title(scene.log, "3D view"));
    draw_legend(&mut svg, VIEW3_AREA.right + 30.0, VIEW3_AREA.top, VIEW3_H - VIEW3_AREA.top - 20.0, &scene.legend());
    svg.finish()
}

/// The ground and the two back walls with grid lines at the ticks, like matplotlib's 3D panes;
/// without them the eye has nothing to judge height and depth against.
fn draw_panes(svg: &mut Svg, cam: &Camera, e: &Aabb, far: &Vec3, ticks: &[Vec<f64>; 3]) {
    let pane_style = format!(r#"fill="{PANE}" stroke="{}" stroke-width="0.8""#, GRID.scaled(0.85));
    let grid_style = format!(r#"stroke="{GRID}" stroke-width="0.8""#);
    // Pane k is the plane p[k] = far[k]; its grid runs along the other two axes.
    for k in [2, 0, 1] {
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let point = |va: f64, vb: f64| {
            let mut p = [0.0; 3];
            p[k] = far[k];
            p[a] = va;
            p[b] = vb;
            cam.project(&p)
        };
        svg.polygon(
            &[point(e.min[a], e.min[b]), point(e.max[a], e.min[b]), point(e.max[a], e.max[b]), point(e.min[a], e.max[b])],
            &pane_style,
        );
        let mut segs = Vec::new();
        for &t in &ticks[a] {
            segs.push((point(t, e.min[b]), point(t, e.max[b])));
        }
        for &t in &ticks[b] {
            segs.push((point(e.min[a], t), point(e.max[a], t)));
        }
        svg.segments(&segs, &grid_style);
    }
}

/// The three visible faces of a solid box, shaded by orientation (top lightest) so boxes read as
/// solids without a lighting model. Callers draw boxes far to near (painter's algorithm).
fn draw_solid_3d(svg: &mut Svg, cam: &Camera, b: &Aabb, colour: Rgb) {
    const SHADE: [f64; 3] = [0.82, 0.68, 1.12];
    for k in 0..3 {
        let at = if cam.toward[k] > 0.0 { b.max[k] } else { b.min[k] };
        let (a, c) = ((k + 1) % 3, (k + 2) % 3);
        let face: Vec<Px> = [(b.min[a], b.min[c]), (b.max[a], b.min[c]), (b.max[a], b.max[c]), (b.min[a], b.max[c])]
            .iter()
            .map(|&(va, vc)| {
                let mut p = [0.0; 3];
                p[k] = at;
                p[a] = va;
                p[c] = vc;
                cam.project(&p)
            })
            .collect();
        svg.polygon(
            &face,
            &format!(r#"fill="{}" stroke="{}" stroke-width="0.8" stroke-linejoin="round""#, colour.scaled(SHADE[k]), colour.scaled(0.5)),
        );
    }
}

/// Axis lines along the front edges of the ground (x, y) and the left vertical edge (z), with
/// tick labels pushed outwards so they never sit on top of the scene.
fn draw_axes_3d(svg: &mut Svg, cam: &Camera, e: &Aabb, far: &Vec3, near: &Vec3, ticks: &[Vec<f64>; 3]) {
    let ink = format!(r#"stroke="{INK}" stroke-width="1.2""#);
    let z0 = e.min[2];
    // (axis, the fixed coordinates of its edge, outward world direction for labels)
    let sign = |k: usize| if near[k] >= far[k] { 1.0 } else { -1.0 };
    let axes: [(usize, Vec3, Vec3); 3] = [
        (0, [0.0, near[1], z0], [0.0, sign(1), 0.0]),
        (1, [near[0], 0.0, z0], [sign(0), 0.0, 0.0]),
        (2, [far[0], near[1], 0.0], [-sign(0), sign(1), 0.0]),
    ];
    for (k, base, outward) in axes {
        let at = |v: f64| {
            let mut p = base;
            p[k] = v;
            p
        };
        let (a, b) = (cam.project(&at(e.min[k])), cam.project(&at(e.max[k])));
        svg.line(a, b, &ink);
        let dir = cam.screen_dir(&outward);
        // Labels left of their point end there; right of it they start there.
        let anchor = if dir.0 < -0.3 {
            "end"
        } else if dir.0 > 0.3 {
            "start"
        } else {
            "middle"
        };
        let label_attrs = format!(r#"text-anchor="{anchor}" dominant-baseline="central" font-size="11""#);
        for (t, label) in ticks[k].iter().zip(tick_labels(&ticks[k])) {
            let p = cam.project(&at(*t));
            svg.line(p, (p.0 + 5.0 * dir.0, p.1 + 5.0 * dir.1), &ink);
            // The ground-level z label would sit on top of the x axis' label at the same corner.
            if k == 2 && *t <= e.min[2] {
                continue;
            }
            svg.text((p.0 + 12.0 * dir.0, p.1 + 12.0 * dir.1), &label, &label_attrs);
        }
        let name_attrs = r#"text-anchor="middle" dominant-baseline="central" font-size="13" font-weight="bold""#;
        if k == 2 {
            // Beside the vertical axis the name would collide with the tick labels; put it on top.
            svg.text((b.0, b.1 - 16.0), AXIS_NAMES[k], name_attrs);
        } else {
            let mid = cam.project(&at(0.5 * (e.min[k] + e.max[k])));
            svg.text((mid.0 + 42.0 * dir.0, mid.1 + 42.0 * dir.1), AXIS_NAMES[k], name_attrs);
        }
    }
}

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
