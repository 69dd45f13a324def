//! `face_coverage.svg`: every searched face's grid as the camera left it (imaged, not imaged,
//! occluded), one panel per face, drawn in the face's own lateral axes (for a side face, the
//! horizontal axis across and height up). Runs of equal points along a row are one rectangle, so
//! a 0.5 m grid of a 60 m face stays a few hundred elements.

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use world::coverage::{FaceGrid, PointState};
use world::model::cuboids::lateral_axes;

use runtime::write_atomic;

const PANEL_PX: f64 = 240.0;
const GAP_PX: f64 = 24.0;
/// Three title lines above each panel: the face, what was imaged, its extent.
const TITLE_PX: f64 = 50.0;
const TITLE_FONT_PX: f64 = 12.0;
/// A title line wider than this would run into the next panel's.
const TITLE_MAX_PX: f64 = PANEL_PX + GAP_PX - 6.0;
const PANELS_PER_ROW: usize = 4;

fn class_of(state: PointState) -> &'static str {
    match state {
        PointState::Imaged => "imaged",
        PointState::NotImaged => "missed",
        PointState::Occluded => "occluded",
    }
}

const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

/// The picture of `grids` as an SVG document.
pub(crate) fn render_face_coverage(scenario: &str, grids: &[FaceGrid]) -> String {
    // One metre-to-pixel scale for every panel, so faces compare by size.
    let largest = grids
        .iter()
        .map(|g| {
            let (i, j) = lateral_axes(g.face.axis());
            (g.rect.max[i] - g.rect.min[i]).max(g.rect.max[j] - g.rect.min[j])
        })
        .fold(1e-9_f64, f64::max);
    let scale = PANEL_PX / largest;
    let cols = grids.len().clamp(1, PANELS_PER_ROW);
    let rows = grids.len().div_ceil(PANELS_PER_ROW).max(1);
    let width = GAP_PX + cols as f64 * (PANEL_PX + GAP_PX);
    let height = 40.0 + rows as f64 * (PANEL_PX + TITLE_PX + GAP_PX) + 30.0;
    let mut s = String::new();
    let _ = writeln!(s, r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" font-family="sans-serif">"#);
    let _ = writeln!(
        s,
        "<style>.imaged{{fill:#3a9d5d}} .missed{{fill:#f2c4c4}} .occluded{{fill:#555}} text{{font-size:12px}} .frame{{fill:none;stroke:#222;stroke-width:1}}</style>"
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(s, r#"<text x="{GAP_PX}" y="22" style="font-size:15px">{scenario}: camera coverage per face</text>"#);
    for (n, g) in grids.iter().enumerate() {
        let (i, j) = lateral_axes(g.face.axis());
        let (wi, wj) = (g.rect.max[i] - g.rect.min[i], g.rect.max[j] - g.rect.min[j]);
        let x0 = GAP_PX + (n % PANELS_PER_ROW) as f64 * (PANEL_PX + GAP_PX);
        let y0 = 40.0 + (n / PANELS_PER_ROW) as f64 * (PANEL_PX + TITLE_PX + GAP_PX) + TITLE_PX;
        let count = |st: PointState| g.states.iter().filter(|x| **x == st).count() as f64 / g.states.len().max(1) as f64;
        let lines = [
            (format!("object[{}] {}", g.object, g.face.name()), "font-weight:bold"),
            (format!("imaged {:.1} %, occluded {:.1} %", 100.0 * count(PointState::Imaged), 100.0 * count(PointState::Occluded)), ""),
            (
                format!(
                    "{} {:.0}..{:.0} m across, {} {:.0}..{:.0} m up",
                    AXIS_NAMES[i], g.rect.min[i], g.rect.max[i], AXIS_NAMES[j], g.rect.min[j], g.rect.max[j]
                ),
                "fill:grey",
            ),
        ];
        for (k, (text, style)) in lines.iter().enumerate() {
            // Squeezed to the panel's pitch if a long line would reach the next panel.
            let fit = if title_width_px(text) > TITLE_MAX_PX {
                format!(r#" textLength="{TITLE_MAX_PX:.0}" lengthAdjust="spacingAndGlyphs""#)
            } else {
                String::new()
            };
            let _ = writeln!(s, r#"<text x="{x0:.1}" y="{:.1}" style="{style}"{fit}>{text}</text>"#, y0 - 38.0 + 15.0 * k as f64);
        }
        let cell = g.cell();
        let (cw, ch) = (cell[0] * scale, cell[1] * scale);
        // Row b (second axis) is drawn upward from the panel's bottom edge.
        for b in 0..g.n[1] {
            let y = y0 + wj * scale - (b + 1) as f64 * ch;
            let mut a = 0;
            while a < g.n[0] {
                let st = g.states[a * g.n[1] + b];
                let start = a;
                while a < g.n[0] && g.states[a * g.n[1] + b] == st {
                    a += 1;
                }
                let _ = writeln!(
                    s,
                    r#"<rect class="{}" x="{:.3}" y="{y:.3}" width="{:.3}" height="{ch:.3}"/>"#,
                    class_of(st),
                    x0 + start as f64 * cw,
                    (a - start) as f64 * cw
                );
            }
        }
        let _ = writeln!(s, r#"<rect class="frame" x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}"/>"#, wi * scale, wj * scale);
    }
    let ly = height - 14.0;
    for (k, (class, label)) in
        [("imaged", "imaged"), ("missed", "not imaged"), ("occluded", "occluded (no position can image)")].iter().enumerate()
    {
        let lx = GAP_PX + k as f64 * 150.0;
        let _ = writeln!(s, r#"<rect class="{class} legend" x="{lx:.0}" y="{:.0}" width="12" height="12"/>"#, ly - 10.0);
        let _ = writeln!(s, r#"<text x="{:.0}" y="{ly:.0}">{label}</text>"#, lx + 16.0);
    }
    s.push_str("</svg>\n");
    s
}

/// A generous estimate of a title line's width at [`TITLE_FONT_PX`] in a sans-serif font
/// (0.62 em a character, wider than the average glyph).
fn title_width_px(text: &str) -> f64 {
    text.chars().count() as f64 * 0.62 * TITLE_FONT_PX
}

/// Writes `face_coverage.svg` into `dir`.
pub(crate) fn write_face_coverage(dir: &Path, scenario: &str, grids: &[FaceGrid]) -> io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join("face_coverage.svg");
    write_atomic(&path, render_face_coverage(scenario, grids).as_bytes())?;
    Ok(path)
}

/// `written` (the other plots' files) with `face_coverage.svg` written and added: the one call
/// beside `write_plots` in `planner simulate` and `planner launch`.
pub(crate) fn with_face_coverage(mut written: Vec<PathBuf>, dir: &Path, scenario: &str, grids: &[FaceGrid]) -> io::Result<Vec<PathBuf>> {
    written.push(write_face_coverage(dir, scenario, grids)?);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use world::coverage::{camera_coverage, CoverageSettings};
    use world::scenario::Scenario;

    /// Total drawn area [px^2] of the rectangles of one class.
    fn drawn_area(svg: &str, class: &str) -> f64 {
        let attr = |line: &str, name: &str| -> f64 {
            let at = line.find(&format!(" {name}=\"")).expect("attribute") + name.len() + 3;
            line[at..].split('"').next().expect("value").parse().expect("number")
        };
        svg.lines().filter(|l| l.starts_with(&format!("<rect class=\"{class}\" x="))).map(|l| attr(l, "width") * attr(l, "height")).sum()
    }

    #[test]
    fn the_picture_draws_each_state_with_its_share_of_the_face() {
        // A 60 m cube searched on +x, one camera straight on at the lower-left quarter: a quarter imaged.
        let d = world::model::camera::distance_for_footprint(30.0, 60.0);
        let text = format!(
            "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [200.0, 200.0, 10.0]\n\
             [camera]\nfov_deg = 60.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 0.001]\nmax_steps = 10\n\
             [[object]]\nmin = [0.0, 0.0, 0.0]\nmax = [60.0, 60.0, 60.0]\ndistance = {d}\nfaces = [\"+x\"]\n"
        );
        let scn = Scenario::parse(&text, Path::new("t.toml")).expect("scenario");
        let c = camera_coverage(&scn, &[[60.0 + d, 15.0, 15.0]], &CoverageSettings::default());
        let svg = render_face_coverage("t", &c.grids);
        let face_px = PANEL_PX * PANEL_PX;
        assert!((drawn_area(&svg, "imaged") - 0.25 * face_px).abs() < 1.0, "{}", drawn_area(&svg, "imaged"));
        assert!((drawn_area(&svg, "missed") - 0.75 * face_px).abs() < 1.0);
        assert_eq!(drawn_area(&svg, "occluded"), 0.0);
        // Height is up: the imaged quarter (z in [0, 30]) sits in the lower half of the panel.
        let first = svg.lines().find(|l| l.starts_with("<rect class=\"imaged\" x=")).expect("an imaged run");
        let y: f64 = first.split("y=\"").nth(1).and_then(|v| v.split('"').next()).and_then(|v| v.parse().ok()).expect("y");
        let panel_top = 40.0 + TITLE_PX;
        assert!(y >= panel_top + 0.5 * PANEL_PX - 1e-6, "imaged row at y = {y}");
        assert!(svg.contains("imaged 25.0 %"));
    }

    /// Each title line fits the panel's pitch (or is squeezed to it), and the three lines of a
    /// panel sit between the panel above and its own frame: the titles of fig6's eight faces, in two rows,
    /// can each be read.
    #[test]
    fn panel_titles_never_run_into_each_other() {
        let scn = Scenario::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper-fig6.toml"))).expect("fig6");
        let c = camera_coverage(&scn, &[scn.agent.start], &CoverageSettings::default());
        assert!(c.grids.len() > PANELS_PER_ROW, "more than one row of panels");
        let svg = render_face_coverage(&scn.name, &c.grids);
        let attr = |line: &str, name: &str| -> Option<f64> { line.split(&format!(" {name}=\"")).nth(1)?.split('"').next()?.parse().ok() };
        let titles: Vec<(f64, f64, &str)> = svg
            .lines()
            .filter(|l| l.starts_with("<text x=") && l.contains("style=") && !l.contains("font-size:15px"))
            .map(|l| (attr(l, "x").unwrap(), attr(l, "y").unwrap(), l))
            .collect();
        assert_eq!(titles.len(), 3 * c.grids.len(), "three lines a panel");
        for (x, y, line) in &titles {
            let text = line.split('>').nth(1).and_then(|t| t.split('<').next()).unwrap();
            let width = attr(line, "textLength").unwrap_or(title_width_px(text));
            assert!(width <= TITLE_MAX_PX + 1e-9, "{text}: {width} px");
            // Its panel: the column of x, the row whose title band holds y.
            let col = ((x - GAP_PX) / (PANEL_PX + GAP_PX)).round();
            assert!((x - (GAP_PX + col * (PANEL_PX + GAP_PX))).abs() < 1e-6);
            let band = (y - 40.0).rem_euclid(PANEL_PX + TITLE_PX + GAP_PX);
            assert!((TITLE_FONT_PX..=TITLE_PX).contains(&band), "{text}: baseline {band} px into its band");
        }
    }
}
