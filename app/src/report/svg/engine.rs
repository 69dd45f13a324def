//! The SVG writer the plots draw with: pixels, colours, shapes, text, legends, axes.

use super::*;

/// A pixel position (x right, y down).
pub(super) type Px = (f64, f64);

#[derive(Clone, Copy, PartialEq, Debug)]
pub(super) struct Rgb(pub(super) u8, pub(super) u8, pub(super) u8);

impl Rgb {
    /// The colour darkened (`f < 1`) or lightened towards white (`f > 1`); used to shade box faces.
    pub(super) fn scaled(self, f: f64) -> Rgb {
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
pub(super) struct PxRect {
    pub(super) left: f64,
    pub(super) top: f64,
    pub(super) right: f64,
    pub(super) bottom: f64,
}

impl PxRect {
    pub(super) fn width(&self) -> f64 {
        self.right - self.left
    }
    pub(super) fn height(&self) -> f64 {
        self.bottom - self.top
    }
}

/// An SVG document under construction.
///
/// Elements with any non-finite coordinate are dropped (polylines are split around such points),
/// which is what keeps `NaN` out of the files whatever the log contains. Writing into a `String`
/// cannot fail, so the `fmt::Result`s are discarded.
pub(super) struct Svg {
    pub(super) out: String,
}

impl Svg {
    pub(super) fn new(width: f64, height: f64) -> Self {
        let mut out = String::new();
        let _ = writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="Helvetica, Arial, sans-serif" font-size="12">"#
        );
        let _ = writeln!(out, r#"<rect x="0" y="0" width="{width}" height="{height}" fill="white"/>"#);
        Svg { out }
    }

    pub(super) fn finish(mut self) -> String {
        self.out.push_str("</svg>\n");
        self.out
    }

    pub(super) fn raw(&mut self, s: &str) {
        self.out.push_str(s);
        self.out.push('\n');
    }

    pub(super) fn line(&mut self, a: Px, b: Px, style: &str) {
        if finite(&[a, b]) {
            let _ = writeln!(self.out, r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" {style}/>"#, a.0, a.1, b.0, b.1);
        }
    }

    /// Many independent segments as one `<path>` (grids, wireframes), which keeps files small.
    pub(super) fn segments(&mut self, segs: &[(Px, Px)], style: &str) {
        let mut d = String::new();
        for (a, b) in segs.iter().filter(|(a, b)| finite(&[*a, *b])) {
            let _ = write!(d, "M{:.2} {:.2}L{:.2} {:.2}", a.0, a.1, b.0, b.1);
        }
        if !d.is_empty() {
            let _ = writeln!(self.out, r#"<path d="{d}" fill="none" {style}/>"#);
        }
    }

    /// A polyline, split into pieces around non-finite points; pieces of one point are dropped.
    pub(super) fn polyline(&mut self, pts: &[Px], style: &str) {
        for run in pts.split(|p| !finite(&[*p])) {
            if run.len() >= 2 {
                let _ = writeln!(self.out, r#"<polyline points="{}" fill="none" {style}/>"#, points(run));
            }
        }
    }

    pub(super) fn polygon(&mut self, pts: &[Px], style: &str) {
        if pts.len() >= 3 && finite(pts) {
            let _ = writeln!(self.out, r#"<polygon points="{}" {style}/>"#, points(pts));
        }
    }

    pub(super) fn circle(&mut self, c: Px, r: f64, style: &str) {
        if finite(&[c]) {
            let _ = writeln!(self.out, r#"<circle cx="{:.2}" cy="{:.2}" r="{r:.2}" {style}/>"#, c.0, c.1);
        }
    }

    /// Text at `at`; `attrs` carries anchor, size and so on. The text itself is escaped here.
    pub(super) fn text(&mut self, at: Px, text: &str, attrs: &str) {
        if finite(&[at]) {
            let _ = writeln!(self.out, r#"<text x="{:.2}" y="{:.2}" {attrs}>{}</text>"#, at.0, at.1, esc(text));
        }
    }

    pub(super) fn title(&mut self, width: f64, text: &str) {
        self.text((width / 2.0, 28.0), text, r#"text-anchor="middle" font-size="17" font-weight="bold""#);
    }

    /// Starts a group clipped to `area`, so stray points (outside finite bounds) stay in the frame.
    pub(super) fn begin_clip(&mut self, id: &str, area: &PxRect) {
        let _ = writeln!(
            self.out,
            r#"<clipPath id="{id}"><rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}"/></clipPath><g clip-path="url(#{id})">"#,
            area.left,
            area.top,
            area.width(),
            area.height()
        );
    }

    pub(super) fn end_group(&mut self) {
        self.raw("</g>");
    }

    pub(super) fn marker(&mut self, kind: Marker, c: Px, r: f64, colour: Rgb) {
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

pub(super) fn finite(pts: &[Px]) -> bool {
    pts.iter().all(|p| p.0.is_finite() && p.1.is_finite())
}

pub(super) fn points(pts: &[Px]) -> String {
    let mut s = String::with_capacity(pts.len() * 16);
    for (i, p) in pts.iter().enumerate() {
        let _ = write!(s, "{}{:.2},{:.2}", if i > 0 { " " } else { "" }, p.0, p.1);
    }
    s
}

#[derive(Clone, Copy)]
pub(super) enum Marker {
    Square,
    Diamond,
    Circle,
    /// Hollow circle, for waypoints, so what lies under them stays visible.
    Ring,
}

pub(super) enum Swatch {
    Fill(Rgb),
    Outline(Rgb),
    Line { colour: Rgb, dashed: bool, marker: Option<Marker> },
    Marker(Marker, Rgb),
}

pub(super) struct LegendEntry {
    pub(super) label: String,
    pub(super) swatch: Swatch,
}

pub(super) const LEGEND_ROW: f64 = 20.0;

/// Draws the legend as a framed column starting at `(x, y)`, at most `max_height` tall; entries
/// that do not fit are summarised as "+k more" rather than running off the picture.
pub(super) fn draw_legend(svg: &mut Svg, x: f64, y: f64, max_height: f64, entries: &[LegendEntry]) {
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
pub(super) struct Canvas {
    pub(super) area: PxRect,
    pub(super) x: (f64, f64),
    pub(super) y: (f64, f64),
}

impl Canvas {
    pub(super) fn new(area: PxRect, x: (f64, f64), y: (f64, f64)) -> Self {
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
    pub(super) fn equal_aspect(avail: PxRect, x: (f64, f64), y: (f64, f64)) -> Self {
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

    pub(super) fn map(&self, x: f64, y: f64) -> Px {
        let a = &self.area;
        (a.left + (x - self.x.0) / (self.x.1 - self.x.0) * a.width(), a.bottom - (y - self.y.0) / (self.y.1 - self.y.0) * a.height())
    }

    pub(super) fn x_ticks(&self) -> Vec<f64> {
        nice_ticks(self.x.0, self.x.1, (self.area.width() / 80.0).round().max(2.0) as usize)
    }

    pub(super) fn y_ticks(&self) -> Vec<f64> {
        nice_ticks(self.y.0, self.y.1, (self.area.height() / 60.0).round().max(2.0) as usize)
    }

    /// Light grid lines at the ticks, drawn first so the data sits on top of them.
    pub(super) fn draw_grid(&self, svg: &mut Svg) {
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
    pub(super) fn draw_axes(&self, svg: &mut Svg, x_label: &str, y_label: &str) {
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
