//! Trial: the top, side and distance plots of a run drawn with plotters (SVG backend), to compare
//! with the planner's own SVG engine. Reads SCENARIO.toml and the run's trajectory.csv.
use plotters::prelude::*;
use std::path::Path;
use world::model::geometry::Aabb;
use world::scenario::Scenario;

const OBJECT: RGBColor = RGBColor(0xf0, 0x9a, 0x3e);
const OBSTACLE: RGBColor = RGBColor(0x9a, 0x9a, 0x9a);
const CUBOID: RGBColor = RGBColor(0x2c, 0xa0, 0x2c);
const ASSESS: RGBColor = RGBColor(0x94, 0x67, 0xbd);
const SEARCH: RGBColor = RGBColor(0x1f, 0x77, 0xb4);

struct Row { phase: String, p: [f64; 3], step: f64 }

fn rows(csv: &str) -> Vec<Row> {
    std::fs::read_to_string(csv).unwrap().lines().skip(1).map(|l| {
        let f: Vec<&str> = l.split(',').collect();
        Row { step: f[0].parse().unwrap(), phase: f[1].to_string(), p: [f[2].parse().unwrap(), f[3].parse().unwrap(), f[4].parse().unwrap()] }
    }).collect()
}

/// One orthographic view: axes `a`, `b` of the world (0 x, 1 y, 2 z).
fn ortho(path: &str, scn: &Scenario, cuboids: &[Aabb], rows: &[Row], a: usize, b: usize, title: &str) {
    let names = ["x [m]", "y [m]", "z [m]"];
    let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
    let boxes = scn.objects.iter().map(|o| o.bounds).chain(scn.obstacles.iter().copied()).chain(cuboids.iter().copied());
    for bx in boxes { for k in 0..3 { if bx.min[k].is_finite() { lo[k] = lo[k].min(bx.min[k]); } if bx.max[k].is_finite() { hi[k] = hi[k].max(bx.max[k]); } } }
    for r in rows { for k in 0..3 { lo[k] = lo[k].min(r.p[k]); hi[k] = hi[k].max(r.p[k]); } }
    let m = 10.0;
    let root = SVGBackend::new(path, (800, 600)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let mut chart = ChartBuilder::on(&root).caption(title, ("sans-serif", 18)).margin(15).x_label_area_size(40).y_label_area_size(55)
        .build_cartesian_2d(lo[a] - m..hi[a] + m, lo[b].max(0.0) - if b == 2 { 0.0 } else { m }..hi[b] + m).unwrap();
    chart.configure_mesh().x_desc(names[a]).y_desc(names[b]).light_line_style(WHITE.mix(0.0)).draw().unwrap();
    let clip = |v: f64, k: usize| v.clamp(lo[k] - m, hi[k] + m);
    let rect = |bx: &Aabb| [(clip(bx.min[a], a), clip(bx.min[b], b)), (clip(bx.max[a], a), clip(bx.max[b], b))];
    chart.draw_series(scn.obstacles.iter().map(|o| Rectangle::new(rect(o), OBSTACLE.mix(0.6).filled()))).unwrap().label("obstacle")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], OBSTACLE.filled()));
    chart.draw_series(scn.objects.iter().map(|o| Rectangle::new(rect(&o.bounds), OBJECT.mix(0.8).filled()))).unwrap().label("object of interest")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], OBJECT.filled()));
    chart.draw_series(cuboids.iter().map(|c| Rectangle::new(rect(c), CUBOID.stroke_width(1)))).unwrap().label("cuboid, visited")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], CUBOID.stroke_width(1)));
    let mut prev = scn.agent.start;
    for (phase, colour, label) in [("assessment", ASSESS, "assessment path"), ("search", SEARCH, "search path")] {
        let mut segs: Vec<Vec<(f64, f64)>> = vec![];
        let mut last_in = false;
        for r in rows {
            let inside = r.phase == phase;
            if inside { if !last_in { segs.push(vec![(prev[a], prev[b])]); } segs.last_mut().unwrap().push((r.p[a], r.p[b])); }
            last_in = inside; prev = r.p;
        }
        prev = scn.agent.start;
        let mut first = true;
        for s in segs {
            let series = chart.draw_series(LineSeries::new(s.clone(), colour.stroke_width(2))).unwrap();
            if first { series.label(label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], colour.stroke_width(2))); first = false; }
            chart.draw_series(s.iter().map(|p| Circle::new(*p, 2, colour.filled()))).unwrap();
        }
    }
    let st = scn.agent.start;
    chart.draw_series(std::iter::once(Rectangle::new([(st[a] - 3.0, st[b] - 3.0), (st[a] + 3.0, st[b] + 3.0)], BLACK.filled()))).unwrap().label("start")
        .legend(|(x, y)| Rectangle::new([(x + 2, y - 4), (x + 10, y + 4)], BLACK.filled()));
    if let Some(w) = scn.assessment.as_ref().map(|_| scn.assessment_waypoints()) {
        chart.draw_series(w.iter().map(|p| Circle::new((p[a], p[b]), 6, RED.stroke_width(2)))).unwrap().label("waypoints")
            .legend(|(x, y)| Circle::new((x + 6, y), 5, RED.stroke_width(2)));
    }
    chart.configure_series_labels().position(SeriesLabelPosition::UpperRight).background_style(WHITE.mix(0.85)).border_style(BLACK).draw().unwrap();
    root.present().unwrap();
}

fn distance(path: &str, scn: &Scenario, rows: &[Row]) {
    let Some(w) = scn.assessment.as_ref().map(|_| scn.assessment_waypoints()) else { return };
    let rs: Vec<&Row> = rows.iter().filter(|r| r.phase == "assessment").collect();
    let l1 = |p: &[f64; 3], q: &[f64; 3]| (0..3).map(|k| (p[k] - q[k]).abs()).sum::<f64>();
    let ymax = rs.iter().flat_map(|r| w.iter().map(move |q| l1(&r.p, q))).fold(0.0, f64::max);
    let (t0, t1) = (rs.first().map_or(0.0, |r| r.step), rs.last().map_or(1.0, |r| r.step));
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let mut chart = ChartBuilder::on(&root).caption("distance to each waypoint (Fig. 4b)", ("sans-serif", 18)).margin(15).x_label_area_size(40).y_label_area_size(55)
        .build_cartesian_2d(t0..t1, 0.0..ymax * 1.05).unwrap();
    chart.configure_mesh().x_desc("time step").y_desc("L1 distance [m]").draw().unwrap();
    for (i, q) in w.iter().enumerate() {
        let c = Palette99::pick(i).to_rgba();
        chart.draw_series(LineSeries::new(rs.iter().map(|r| (r.step, l1(&r.p, q))), c.stroke_width(2))).unwrap().label(format!("waypoint {}", i + 1))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], c.stroke_width(2)));
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK).draw().unwrap();
    root.present().unwrap();
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let scn = Scenario::load(Path::new(&a[0])).unwrap();
    let rows = rows(&a[1]);
    let out = Path::new(&a[2]);
    let (cuboids, _) = world::model::cuboids::visible_cuboids(&scn, scn.search.cuboid_mode);
    let cb: Vec<Aabb> = cuboids.iter().map(|c| c.bounds).collect();
    ortho(out.join("top.svg").to_str().unwrap(), &scn, &cb, &rows, 0, 1, &format!("{}: top view (x-y)", scn.name));
    ortho(out.join("side.svg").to_str().unwrap(), &scn, &cb, &rows, 0, 2, &format!("{}: side view (x-z)", scn.name));
    distance(out.join("assessment_distance.svg").to_str().unwrap(), &scn, &rows);
}
