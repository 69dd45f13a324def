//! The plots of small flight logs: files written, geometry where it should be.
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
