//! The 3D view: an orthographic camera, back panes, solid boxes and axes.

use super::*;

pub(super) const VIEW3_W: f64 = 900.0;
pub(super) const VIEW3_H: f64 = 700.0;
/// Leaves room around the box for the tick labels, which sit outside its edges.
pub(super) const VIEW3_AREA: PxRect = PxRect { left: 95.0, top: 65.0, right: 700.0, bottom: 630.0 };

/// Oblique orthographic camera: world point -> stretched box coordinates -> pixels.
pub(super) struct Camera {
    pub(super) origin: Vec3,
    /// Per-axis factor applied before projecting (see [`MIN_BOX_ASPECT`]).
    pub(super) stretch: Vec3,
    pub(super) right: Vec3,
    pub(super) up: Vec3,
    /// Unit vector from the scene towards the viewer; larger `depth` is nearer.
    pub(super) toward: Vec3,
    pub(super) scale: f64,
    pub(super) offset: Px,
}

impl Camera {
    /// A camera whose picture of `extent` fills `area` as far as the aspect ratio allows.
    pub(super) fn fit(extent: &Aabb, area: &PxRect) -> Self {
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

    pub(super) fn box_coords(&self, p: &Vec3) -> Vec3 {
        [0, 1, 2].map(|k| (p[k] - self.origin[k]) * self.stretch[k])
    }

    /// Coordinates in the picture plane before scaling (v up).
    pub(super) fn plane(&self, p: &Vec3) -> (f64, f64) {
        let q = self.box_coords(p);
        (dot(&q, &self.right), dot(&q, &self.up))
    }

    pub(super) fn project(&self, p: &Vec3) -> Px {
        let (u, v) = self.plane(p);
        (self.offset.0 + self.scale * u, self.offset.1 - self.scale * v)
    }

    pub(super) fn depth(&self, p: &Vec3) -> f64 {
        dot(&self.box_coords(p), &self.toward)
    }

    /// Screen direction (unit, pixels) of a world direction, for pushing labels off an edge.
    pub(super) fn screen_dir(&self, d: &Vec3) -> Px {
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

pub(super) fn render_3d(scene: &Scene) -> String {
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
pub(super) fn draw_panes(svg: &mut Svg, cam: &Camera, e: &Aabb, far: &Vec3, ticks: &[Vec<f64>; 3]) {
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
pub(super) fn draw_solid_3d(svg: &mut Svg, cam: &Camera, b: &Aabb, colour: Rgb) {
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
pub(super) fn draw_axes_3d(svg: &mut Svg, cam: &Camera, e: &Aabb, far: &Vec3, near: &Vec3, ticks: &[Vec<f64>; 3]) {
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
