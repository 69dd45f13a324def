//! The one safety check of a planned trajectory, used by the MPC on its solutions, by the fallback
//! on a shifted plan and by the mission on every command it hands out; below both, so that the
//! search does not reach up into the mission for it.

use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{dist, Aabb, Vec3};

/// Samples (and by default the segments between them) clear of every keep-out box, already grown
/// by the safety margin, and inside the surveillance bounds. A hair of slack (0.1 mm) keeps a plan
/// that touches a grown face, as the MILP's `>=` rows allow, from counting as a contact.
pub(crate) fn is_safe(x0: &Vec3, states: &[AgentState], keep_out: &[Aabb], bounds: &Aabb, segments: bool) -> bool {
    let mut prev = *x0;
    for s in states {
        let p = s.position;
        if !bounds.contains(&p, 1e-6) {
            return false;
        }
        for o in keep_out {
            let core = o.inflated(-1e-4);
            if core.contains_strictly(&p, 0.0) || (segments && core.segment_intersects(&prev, &p)) {
                return false;
            }
        }
        prev = p;
    }
    true
}

/// The braking path after the first step of `states`: that step, then braking until the speed is
/// below 0.1 m/s (at most `max_steps` steps).
pub(crate) fn stopping_path(agent: &AgentModel, first: &AgentState, max_steps: usize) -> Vec<AgentState> {
    let mut path = vec![*first];
    let mut s = *first;
    for _ in 0..max_steps {
        if s.velocity.iter().map(|v| v * v).sum::<f64>().sqrt() < 0.1 {
            break;
        }
        s = agent.step(&s, &agent.braking_control(&s));
        path.push(s);
    }
    path
}

/// Whether a step into `first` commits the vehicle only to space the map has seen: with a map
/// that holds every box within `sensing_range` of the measured position `x0`, the braking path from
/// `first` must stay within that range less the `margin` the boxes were grown by (a grown box can
/// reach a point only if its box is within `margin` of it), and clear of the known boxes.
pub(crate) fn commits_within(
    agent: &AgentModel,
    x0: &AgentState,
    first: &AgentState,
    sensing_range: f64,
    margin: f64,
    keep_out: &[Aabb],
    bounds: &Aabb,
) -> bool {
    let path = stopping_path(agent, first, 20);
    let seen = path.iter().all(|s| dist(&s.position, &x0.position) <= sensing_range - margin);
    seen && is_safe(&x0.position, &path, keep_out, bounds, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_whose_braking_path_leaves_the_sensed_ball_is_not_committed() {
        let agent = AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0);
        let bounds = Aabb::new([-1e4; 3], [1e4; 3]);
        let x0 = AgentState { position: [0.0; 3], velocity: [15.0, 0.0, 0.0] };
        let first = agent.step(&x0, &[0.0; 3]);
        // From 15 m/s: 15 m to the first sample, then about 12 + 4 m of braking.
        let stop = stopping_path(&agent, &first, 20);
        let reach = stop.iter().map(|s| s.position[0]).fold(0.0, f64::max);
        assert!(reach > 20.0 && reach < 40.0, "{reach}");
        assert!(commits_within(&agent, &x0, &first, 100.0, 1.0, &[], &bounds));
        assert!(!commits_within(&agent, &x0, &first, reach, 1.0, &[], &bounds), "the braking path ends outside the range");
        // A known box on the braking path.
        let wall = Aabb::new([reach - 2.0, -10.0, -10.0], [reach + 10.0, 10.0, 10.0]);
        assert!(!commits_within(&agent, &x0, &first, 100.0, 1.0, &[wall], &bounds));
    }
}
