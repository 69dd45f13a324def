//! The incumbent boxes (`P2Problem::incumbent`, compact and pruned) on two cases small enough
//! to compute by hand: the boxes must be exactly as tight as the objective bound allows, not
//! only valid (`formulation.rs` checks that no plan at least as good as the incumbent is cut off;
//! a box left at the reachable box would pass that).
//!
//! The agent: dT = 1 s, m = 1 kg, no drag, v_max = 15 m/s, u_max = 20 N, so from velocity `v0`
//! the reachable box of step 0 is the point `p0 + v0` and that of step 1 adds `[-15, 15]` per
//! axis. Horizon 2 and `a = 3`, so each squared distance term weighs `a / T = 1.5`. The
//! distance epigraph's tangent points are `0, +-0.5, +-1, +-2, ...` (the defaults), and a tangent
//! at `g` turns `e <= E` into `s <= (E + g^2) / (2 g)`: for `E = 1` the tangent at 1 gives
//! exactly 1, for `E = 5` the one at 2 gives 2.25.
//!
//! A bound must never be tighter than by hand (that would cut off plans), and may be looser
//! only by the documented slack: 1e-6 relative in the budget plus 1e-6 m on each face, here
//! below 1e-5 m.

use planner::search::{P2Model, P2Options, P2Problem};
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{Aabb, Vec3};

const TARGET: Vec3 = [30.0, -40.0, 500.0];
const SLACK: f64 = 1e-5;

fn agent() -> AgentModel {
    AgentModel::new(1.0, 1.0, 0.0, 15.0, 20.0)
}

fn assert_face(got: f64, want: f64, outwards: f64, what: &str) {
    let beyond = outwards * (got - want);
    assert!((0.0..=SLACK).contains(&beyond), "{what}: face at {got}, by hand {want} (outwards by {beyond})");
}

fn assert_box(got: &Aabb, min: Vec3, max: Vec3, what: &str) {
    for k in 0..3 {
        assert_face(got.min[k], min[k], -1.0, &format!("{what}, min[{k}]"));
        assert_face(got.max[k], max[k], 1.0, &format!("{what}, max[{k}]"));
    }
}

fn build(pb: &P2Problem, passes: usize) -> P2Model {
    let opt = P2Options { incumbent_passes: passes, ..P2Options::default() };
    assert!(opt.incumbent_prune && opt.prune, "the defaults cut with the incumbent");
    P2Model::build(pb, &opt)
}

/// Floors of the other terms: the surveillance bound `x >= 32` keeps both steps 2 m past the
/// target in x, so each x term is at least `2^2 = 4` (2 is a tangent point: the epigraph is exact
/// there) and every plan pays at least 8. With the incumbent `j0 = 13.5` the budget of all six
/// terms is `13.5 / 1.5 = 9`: step 1's y and z terms get `9 - 8 = 1` (`|s| <= 1`), its x term
/// `9 - 4 = 5` (`s <= 2.25`, the lower face stays at the bound). Step 0 is a point and stays one.
#[test]
fn the_floors_of_the_other_terms_tighten_each_box_to_its_hand_computed_faces() {
    let m = agent();
    let x0 = AgentState { position: TARGET, velocity: [2.0, 0.0, 0.0] };
    let t = TARGET;
    let mut pb = P2Problem {
        model: &m,
        x0,
        horizon: 2,
        cuboids: &[],
        visited: &[],
        keep_out: &[],
        bounds: Aabb::new([t[0] + 2.0, f64::NEG_INFINITY, 0.0], [f64::INFINITY; 3]),
        target: t,
        weights: [3.0, 0.0, 0.0],
        incumbent: None,
    };
    let full = build(&pb, 1);
    let step0 = [t[0] + 2.0, t[1], t[2]];
    assert_eq!(full.reach[0], Aabb::new(step0, step0));
    assert_eq!(full.reach[1], Aabb::new([t[0] + 2.0, t[1] - 15.0, t[2] - 15.0], [t[0] + 17.0, t[1] + 15.0, t[2] + 15.0]));

    pb.incumbent = Some(13.5);
    let cut = build(&pb, 1);
    assert_eq!(cut.reach[0], full.reach[0], "a point box stays");
    assert_box(&cut.reach[1], [t[0] + 2.0, t[1] - 1.0, t[2] - 1.0], [t[0] + 2.25, t[1] + 1.0, t[2] + 1.0], "step 1");
}

/// Rewards: `c = 0.5` per unvisited cuboid some box meets. Of the four cuboids, one is around the
/// target, one 5..6 m along x (inside step 1's reachable box), one visited and one 100 m away
/// (outside every box): two count, so the first pass has the budget `(1 + 2 * 0.5) / 1.5 = 4/3`
/// and step 1's box is `|s| <= (4/3 + 1) / 2 = 7/6` per axis. That box no longer meets the cuboid
/// at 5 m: a second pass has `(1 + 0.5) / 1.5 = 1`, so `|s| <= 1`, and a third pass changes no
/// count, so more passes end there.
#[test]
fn rewards_only_of_cuboids_the_boxes_meet_count_and_further_passes_tighten_once_the_count_falls() {
    let m = agent();
    let t = TARGET;
    let around = |lo: Vec3, hi: Vec3| Aabb::new([0, 1, 2].map(|k| t[k] + lo[k]), [0, 1, 2].map(|k| t[k] + hi[k]));
    let cuboids = [
        around([-0.5; 3], [0.5; 3]),
        around([5.0, -0.5, -0.5], [6.0, 0.5, 0.5]),
        around([-3.0, -0.5, -0.5], [-2.0, 0.5, 0.5]),
        around([100.0, -0.5, -0.5], [101.0, 0.5, 0.5]),
    ];
    let visited = [false, false, true, false];
    let pb = P2Problem {
        model: &m,
        x0: AgentState { position: t, velocity: [0.0; 3] },
        horizon: 2,
        cuboids: &cuboids,
        visited: &visited,
        keep_out: &[],
        bounds: Aabb::new([f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0], [f64::INFINITY; 3]),
        target: t,
        weights: [3.0, 0.0, 0.5],
        incumbent: Some(1.0),
    };
    let within = |r: f64| (t.map(|v| v - r), t.map(|v| v + r));
    let one = build(&pb, 1);
    assert_eq!(one.reach[0], Aabb::new(t, t));
    let (lo, hi) = within(7.0 / 6.0);
    assert_box(&one.reach[1], lo, hi, "one pass");
    for passes in [2, 4] {
        let more = build(&pb, passes);
        let (lo, hi) = within(1.0);
        assert_box(&more.reach[1], lo, hi, &format!("{passes} passes"));
    }
}
