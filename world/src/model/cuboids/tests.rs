//! Unit tests of the cuboid generator's private parts (the public API's are in `world/tests/`).

use super::*;

fn cube(min: Vec3, side: f64, d: f64, faces: Vec<Face>) -> ObjectOfInterest {
    ObjectOfInterest { bounds: Aabb::new(min, min.map(|v| v + side)), distance: d, faces }
}

#[test]
fn paper_fig5_has_sixteen_cuboids_in_both_modes() {
    let o = cube([225.0, 180.0, 0.0], 60.0, 27.0, vec![Face::MinusX, Face::PlusY, Face::PlusX, Face::MinusY]);
    for mode in [CuboidMode::Paper, CuboidMode::Guaranteed] {
        let c = search_cuboids(std::slice::from_ref(&o), 60.0, mode, 2.0);
        assert_eq!(c.len(), 16, "{mode:?}");
        // 30 m cells, cuboids 27 m in front of their face.
        assert!(c.iter().all(|c| (c.cell.size().iter().fold(0.0_f64, |m, v| m.max(*v)) - 30.0).abs() < 1e-9));
    }
}

#[test]
fn paper_fig6_has_four_plus_sixteen() {
    let lateral = vec![Face::MinusX, Face::PlusY, Face::PlusX, Face::MinusY];
    let objs = [cube([0.0; 3], 60.0, 53.0, lateral.clone()), cube([300.0, 0.0, 0.0], 60.0, 27.0, lateral)];
    let c = search_cuboids(&objs, 60.0, CuboidMode::Guaranteed, 2.0);
    assert_eq!(c.iter().filter(|c| c.object == 0).count(), 4);
    assert_eq!(c.iter().filter(|c| c.object == 1).count(), 16);
}

#[test]
fn any_point_of_a_guaranteed_cuboid_images_its_whole_cell() {
    let o = cube([0.0; 3], 60.0, 27.0, vec![Face::PlusX]);
    let cubs = search_cuboids(std::slice::from_ref(&o), 60.0, CuboidMode::Guaranteed, 2.0);
    for c in &cubs {
        let k = c.face.axis();
        let (i, j) = lateral_axes(k);
        // Corners of the cuboid are the worst positions: the footprint must contain the cell.
        for corner in 0..8 {
            let p = [0, 1, 2].map(|a| if corner >> a & 1 == 1 { c.bounds.max[a] } else { c.bounds.min[a] });
            let delta = p[k] - o.bounds.max[k];
            assert!(delta >= 27.0 - 1e-9);
            let half = 0.5 * footprint_side(delta, 60.0);
            for a in [i, j] {
                assert!(p[a] - half <= c.cell.min[a] + 1e-9 && p[a] + half >= c.cell.max[a] - 1e-9, "corner {corner}");
            }
        }
    }
    let centres: Vec<Vec3> = cubs.iter().map(|c| c.bounds.min).collect();
    assert!((coverage(&[o], &cubs, 60.0, &centres).fraction - 1.0).abs() < 1e-9);
}

fn fig5_cube_with(obstacles: &str) -> Scenario {
    let text = format!(
        "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [60.0, 230.0, 10.0]\n\
         [camera]\nfov_deg = 60.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 1.5]\nmax_steps = 10\n\
         [bounds]\nmin = [0.0, 0.0, 0.0]\nmax = [600.0, 400.0, 120.0]\n\
         [[object]]\nmin = [225.0, 180.0, 0.0]\nmax = [285.0, 240.0, 60.0]\ndistance = 27.0\nfaces = [\"-x\", \"+y\", \"+x\", \"-y\"]\n{obstacles}"
    );
    Scenario::parse(&text, std::path::Path::new("t.toml")).expect("scenario")
}

#[test]
fn cuboids_that_see_their_cells_are_left_alone() {
    // An obstacle far from every zone changes nothing.
    let scn = fig5_cube_with("[[obstacle]]\nmin = [500.0, 20.0, 0.0]\nmax = [520.0, 40.0, 30.0]\n");
    for mode in [CuboidMode::Paper, CuboidMode::Guaranteed] {
        let (kept, adjusted) = visible_cuboids(&scn, mode);
        assert_eq!(kept, search_cuboids(&scn.objects, 60.0, mode, 2.0), "{mode:?}");
        assert!(adjusted.is_empty());
    }
}

#[test]
fn a_pillar_in_front_of_a_face_replaces_the_cuboids_behind_it_and_no_other() {
    // scenarios/occluded-face.toml: a pillar 2-4 m off the -x face (plane x = 225), y in [195, 210].
    let scn = fig5_cube_with("[[obstacle]]\nmin = [221.0, 195.0, 0.0]\nmax = [223.0, 210.0, 45.0]\n");
    let all = search_cuboids(&scn.objects, 60.0, CuboidMode::Guaranteed, 2.0);
    let (kept, adjusted) = visible_cuboids(&scn, CuboidMode::Guaranteed);
    // The 12 cuboids of the other faces and the two -x cells above y = 210 are untouched.
    let untouched: Vec<&SearchCuboid> = all.iter().filter(|c| c.face != Face::MinusX || c.cell.min[1] >= 210.0).collect();
    assert_eq!(untouched.len(), 14);
    assert!(untouched.iter().all(|c| kept.contains(c)));
    // Both cells behind the pillar (y in [180, 210]) were replaced, and the reason names the pillar.
    for c in all.iter().filter(|c| c.face == Face::MinusX && c.cell.min[1] < 210.0) {
        assert!(!kept.contains(c), "{:?}", c.cell);
    }
    assert!(adjusted.iter().filter(|a| a.action == "dropped").all(|a| a.hidden_by.starts_with("obstacle[0]")));
    // No kept cuboid looks at its cell centre through the pillar.
    let pillar = scn.obstacles[0];
    for c in &kept {
        let cell_centre = c.cell.centre();
        assert!(!pillar.segment_intersects(&c.bounds.centre(), &cell_centre), "{:?}", c.cell);
    }
    // Quarters of the hidden cells took their place: some area, less than the two cells had.
    let new_on_face: f64 = kept
        .iter()
        .filter(|c| c.face == Face::MinusX && c.cell.min[1] < 210.0)
        .map(|c| (c.cell.max[1] - c.cell.min[1]) * (c.cell.max[2] - c.cell.min[2]))
        .sum();
    assert!(new_on_face > 0.0 && new_on_face < 1800.0, "{new_on_face}");
    assert!(adjusted.iter().any(|a| a.action == "split") && adjusted.iter().any(|a| a.action == "dropped"));
}

/// The scene of `world/tests/visible_cuboids.rs`: a 10 x 20 x 10 m box at the origin searched
/// on +x (plane x = 10) from d = 5 m, FoV 90 deg (`r(delta) = 2 delta`), cuboid depth 0.5 m.
fn box_scene(obstacles: &[(Vec3, Vec3)]) -> Scenario {
    let obstacles: String = obstacles.iter().map(|(min, max)| format!("[[obstacle]]\nmin = {min:?}\nmax = {max:?}\n")).collect();
    let text = format!(
        "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [100.0, 100.0, 10.0]\n\
         [camera]\nfov_deg = 90.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 1.5]\nmax_steps = 10\ncuboid_depth = 0.5\n\
         [[object]]\nmin = [0.0, 0.0, 0.0]\nmax = [10.0, 20.0, 10.0]\ndistance = 5.0\nfaces = [\"+x\"]\n{obstacles}"
    );
    Scenario::parse(&text, std::path::Path::new("t.toml")).expect("scenario")
}

/// The box scene's +x face grid, a cuboid 4 m square over its middle at camera distances 4.75 to
/// 5.25 m, and the face point under the cuboid's centre.
fn face_and_cuboid() -> (FaceGrid, Aabb, Vec3) {
    let grid = FaceGrid::new(0, Face::PlusX, &Aabb::new([10.0, 0.0, 0.0], [10.0, 20.0, 10.0]), CELL_TEST_GRID_M);
    (grid, Aabb::new([14.75, 3.0, 3.0], [15.25, 7.0, 7.0]), [10.0, 5.0, 5.0])
}

/// A 4 cm box around the middle of the segment `p -> q`.
fn speck(p: Vec3, q: Vec3) -> (Vec3, Vec3) {
    let m = [0, 1, 2].map(|k| 0.5 * (p[k] + q[k]));
    (m.map(|v| v - 0.02), m.map(|v| v + 0.02))
}

/// `hidden_from` tests every one of the cuboid's 8 corners and its centre: a speck on the sight
/// line from just one of them to the face point q = (10, 5, 5) fails the cuboid, in both modes,
/// named as obstacle 0. The speck is missed from every other position: at its x, the line from
/// the corner with the same y and z but the other depth passes about 0.1 m from its centre in y
/// and z, clear of its 2 cm half side (the speck of (14.75, 3, 3) is at (12.375, 4, 4); from
/// (15.25, 3, 3) the line is at y = z = 4.095 there), the other lines at least 1 m. q is within 2 m of every position, inside every
/// footprint (half side >= 4.75 m). A speck off every line, (12.5, 5.5, 5.5), hides nothing.
#[test]
fn hidden_from_tests_each_corner_and_the_centre() {
    let (grid, bounds, q) = face_and_cuboid();
    let positions = [
        [14.75, 3.0, 3.0],
        [15.25, 3.0, 3.0],
        [14.75, 7.0, 3.0],
        [15.25, 7.0, 3.0],
        [14.75, 3.0, 7.0],
        [15.25, 3.0, 7.0],
        [14.75, 7.0, 7.0],
        [15.25, 7.0, 7.0],
        [15.0, 5.0, 5.0],
    ];
    for mode in [CuboidMode::Paper, CuboidMode::Guaranteed] {
        for p in positions {
            let scn = box_scene(&[speck(p, q)]);
            assert_eq!(hidden_from(&scn, &grid, &bounds, &[q], &[0], mode), Some(0), "{mode:?}: speck on the line from {p:?}");
        }
        let off = [12.5, 5.5, 5.5];
        let scn = box_scene(&[(off.map(|v| v - 0.02), off.map(|v| v + 0.02))]);
        assert_eq!(hidden_from(&scn, &grid, &bounds, &[q], &[0], mode), None, "{mode:?}");
    }
}

/// When two boxes each hide the point from one corner, the one named is the one seen from the
/// corner tested first, the all-min corner (14.75, 3, 3) (positions go from the min corner, x
/// fastest, to the max corner, then the centre): obstacle 1 here, although obstacle 0, seen from
/// the max corner (15.25, 7, 7), comes first in the blocker list. This is the box
/// `CuboidAdjustment::hidden_by` reports.
#[test]
fn hidden_from_names_the_box_seen_from_the_min_corner_first() {
    let (grid, bounds, q) = face_and_cuboid();
    let scn = box_scene(&[speck([15.25, 7.0, 7.0], q), speck([14.75, 3.0, 3.0], q)]);
    for mode in [CuboidMode::Paper, CuboidMode::Guaranteed] {
        assert_eq!(hidden_from(&scn, &grid, &bounds, &[q], &[0, 1], mode), Some(1), "{mode:?}");
    }
}

/// A face point outside every test position's footprint: (10, 14, 5) is 7-11 m from the
/// positions (y in 3..7) along y, more than the half side r(delta)/2 = delta <= 5.25 m, though
/// within 2 m along z. In paper mode it is not asked for, even behind a wall hiding it from
/// everywhere (x in [11, 12]); a point inside all the footprints, (10, 6, 5), behind the same
/// wall fails the cuboid. In guaranteed mode the point outside fails the cuboid by itself, with no box
/// in the way: `usize::MAX`, "the footprint". Pins the footprint test: both lateral axes, the
/// offset (not the ratio) of the coordinates, half of `r(delta)`.
#[test]
fn hidden_from_asks_only_for_points_in_the_footprint_and_guaranteed_mode_for_all() {
    let (grid, bounds, _) = face_and_cuboid();
    let (outside, inside) = ([10.0, 14.0, 5.0], [10.0, 6.0, 5.0]);
    let scn = box_scene(&[([11.0, -10.0, -10.0], [12.0, 30.0, 20.0])]);
    assert_eq!(hidden_from(&scn, &grid, &bounds, &[outside], &[0], CuboidMode::Paper), None);
    assert_eq!(hidden_from(&scn, &grid, &bounds, &[inside], &[0], CuboidMode::Paper), Some(0));
    let open = box_scene(&[]);
    assert_eq!(hidden_from(&open, &grid, &bounds, &[outside], &[], CuboidMode::Guaranteed), Some(usize::MAX));
    assert_eq!(hidden_from(&open, &grid, &bounds, &[inside], &[], CuboidMode::Guaranteed), None);
}

/// `cuboid_for` (the cuboid of a split quarter) sizes a cell's cuboid as `search_cuboids` does,
/// in both modes: on fig5's cube every generated cuboid is rebuilt from its cell and depth range.
/// By hand for the -x face (plane x = 225, d = 27, depth 2): x in [197, 199] in paper mode
/// ([26, 28] m from the face), [196, 198] in guaranteed mode ([27, 29] m).
#[test]
fn cuboid_for_sizes_a_cell_as_search_cuboids_does() {
    let o = cube([225.0, 180.0, 0.0], 60.0, 27.0, vec![Face::MinusX, Face::PlusY, Face::PlusX, Face::MinusY]);
    for (mode, x) in [(CuboidMode::Paper, [197.0, 199.0]), (CuboidMode::Guaranteed, [196.0, 198.0])] {
        let all = search_cuboids(std::slice::from_ref(&o), 60.0, mode, 2.0);
        for c in &all {
            let b = cuboid_for(c.object, c.face, c.cell, c.depth_range, mode, 60.0);
            assert_eq!((b.object, b.face, b.cell, b.depth_range), (c.object, c.face, c.cell, c.depth_range));
            for k in 0..3 {
                assert!(
                    (b.bounds.min[k] - c.bounds.min[k]).abs() < 1e-9 && (b.bounds.max[k] - c.bounds.max[k]).abs() < 1e-9,
                    "{mode:?} {c:?}"
                );
            }
        }
        let minus_x = all.iter().find(|c| c.face == Face::MinusX).expect("a -x cuboid");
        assert_eq!([minus_x.bounds.min[0], minus_x.bounds.max[0]], x, "{mode:?}");
    }
}

/// What an adjustment reports: the box that hid the cell by its label (an obstacle, or an
/// object, indexed after the obstacles), the footprint for `hidden_from`'s `usize::MAX`, the
/// surveillance area, the quarter text for a quarter that is seen; and the share of the cell's
/// test points that nothing can image, 1 - 3/4 = 0.25 here.
#[test]
fn adjustments_name_the_hider_and_the_occluded_share() {
    let scn = box_scene(&[([11.0, 9.7, 0.0], [13.0, 10.3, 15.0])]);
    let c = search_cuboids(&scn.objects, 90.0, CuboidMode::Paper, 0.5).remove(0);
    let points = [[10.0, 0.5, 0.5], [10.0, 1.5, 0.5], [10.0, 0.5, 1.5], [10.0, 1.5, 1.5]];
    let cases: [(Hidden, &str); 5] = [
        (Hidden::from_test(0), "obstacle[0] [11.0, 9.7, 0.0]-[13.0, 10.3, 15.0]"),
        (Hidden::from_test(1), "object[0] [0.0, 0.0, 0.0]-[10.0, 20.0, 10.0]"),
        (Hidden::from_test(usize::MAX), "the footprint (the cell is wider than it)"),
        (Hidden::By(Hider::Bounds), "the surveillance area"),
        (Hidden::Seen, "(a quarter of a hidden cell, which it sees)"),
    ];
    for (hidden, label) in cases {
        let a = adjustment(&scn, &c, "moved", [0.0, -1.0, 0.0], hidden, &points[..3], &points);
        let want = CuboidAdjustment {
            object: 0,
            face: "+x",
            cell: c.cell,
            action: "moved",
            shift: [0.0, -1.0, 0.0],
            hidden_by: label.to_string(),
            occluded_fraction: 0.25,
        };
        assert_eq!(a, want, "{label}");
    }
}

#[test]
fn union_area_counts_overlap_once() {
    let a = union_area(&[[0.0, 2.0, 0.0, 2.0], [1.0, 3.0, 1.0, 3.0]]);
    assert!((a - 7.0).abs() < 1e-12);
}
