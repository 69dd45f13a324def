//! The 2D plots: top and side views, and distance to the nearest object.

use super::*;

/// An axis-aligned orthographic view of the scene.
pub(super) struct OrthoView {
    pub(super) name: &'static str,
    /// World axes shown horizontally and vertically.
    pub(super) h: usize,
    pub(super) v: usize,
    /// Unit vector towards the viewer, for drawing the far boxes first.
    pub(super) toward: Vec3,
}

impl OrthoView {
    pub(super) const TOP: OrthoView = OrthoView { name: "top view (x-y)", h: 0, v: 1, toward: [0.0, 0.0, 1.0] };
    pub(super) const SIDE: OrthoView = OrthoView { name: "side view (x-z)", h: 0, v: 2, toward: [0.0, -1.0, 0.0] };
}

pub(super) const AXIS_NAMES: [&str; 3] = ["x [m]", "y [m]", "z [m]"];
pub(super) const PLOT_W: f64 = 800.0;
pub(super) const PLOT_H: f64 = 600.0;
/// Plot area of the 800x600 pictures; the right-hand column holds the legend.
pub(super) const PLOT_AREA: PxRect = PxRect { left: 80.0, top: 50.0, right: 620.0, bottom: 540.0 };

pub(super) fn render_ortho(scene: &Scene, view: &OrthoView) -> String {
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
pub(super) fn draw_flight(svg: &mut Svg, scene: &Scene, at: &dyn Fn(&Vec3) -> Px) {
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
pub(super) fn render_distance(log: &FlightLog) -> String {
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
