//! QP polish: the MILP's squares are tangent-plane epigraphs (`epigraph.rs`);
//! with its binaries fixed, the paper's exact quadratic objective is a convex QP over the
//! continuous variables, solved here by HiGHS' QP solver.

use super::{P2Model, P2Problem};
use crate::milp::{solve_qp, SolveStatus, SolverSettings};

/// A polished solution.
#[derive(Clone, Debug)]
pub(crate) struct Polished {
    /// Column values of `model.milp` (epigraph columns carry no meaning).
    pub x: Vec<f64>,
    /// The exact objective (mission_objective) of the polished solution (at most that of the MILP's).
    pub objective_after: f64,
}

/// The exact (mission_objective) of a solution `x` of `model`:
/// `(a/T) sum_tau ||p_{t+tau+1} - x*||^2 + b sum_{tau>=1} ||u_{t+tau} - u_{t+tau-1}||^2 - c sum_n y_n`,
/// the squares evaluated, not their tangent planes (every other cost of the model counts as built).
pub(crate) fn exact_objective(model: &P2Model, pb: &P2Problem, x: &[f64]) -> f64 {
    let [wa, wb, _] = pb.weights;
    let w = wa / model.horizon as f64;
    let mut linear = model.milp.objective(x);
    for e in epigraph_columns(model) {
        linear -= model.milp.cost[e] * x[e];
    }
    // (mission_objective), first term.
    let dist: f64 =
        if wa > 0.0 { model.p.iter().flat_map(|p| (0..3).map(move |k| (x[p[k].0] - pb.target[k]).powi(2))).sum::<f64>() * w } else { 0.0 };
    // Second term.
    let du: f64 = if wb > 0.0 {
        model.u.windows(2).flat_map(|u| (0..3).map(move |k| (x[u[1][k].0] - x[u[0][k].0]).powi(2))).sum::<f64>() * wb
    } else {
        0.0
    };
    linear + dist + du
}

fn epigraph_columns(model: &P2Model) -> impl Iterator<Item = usize> + '_ {
    model.dist_epi.iter().flat_map(|(v, _)| v.iter().map(|c| c.0)).chain(model.du_epi.iter().flat_map(|(v, _)| v.iter().map(|c| c.0)))
}

/// Fixes the binaries of `x` (a MILP solution of `model`), replaces the epigraphs by the exact
/// squares and solves that QP. `None` when the QP fails or does not improve the exact objective.
pub(crate) fn polish(model: &P2Model, pb: &P2Problem, x: &[f64], settings: &SolverSettings) -> Option<Polished> {
    let [wa, wb, _] = pb.weights;
    let w = wa / model.horizon as f64;
    let mut qp = model.milp.clone();
    for i in 0..qp.num_cols() {
        if qp.integer[i] {
            let v = x[i].round();
            qp.col_lo[i] = v;
            qp.col_hi[i] = v;
            qp.integer[i] = false;
        }
    }
    for e in epigraph_columns(model) {
        // Kept with their tangent rows (always satisfiable, e is unbounded above) at no cost.
        qp.cost[e] = 0.0;
    }
    let n = qp.num_cols();
    let mut diag = vec![0.0; n];
    let mut off: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    if wa > 0.0 {
        for p in &model.p {
            for k in 0..3 {
                // w (p - x*)^2 = w p^2 - 2 w x* p + w x*^2: Q = 2w, c = -2 w x*.
                let c = p[k].0;
                diag[c] += 2.0 * w;
                qp.cost[c] += -2.0 * w * pb.target[k];
                qp.objective_offset += w * pb.target[k] * pb.target[k];
            }
        }
    }
    if wb > 0.0 {
        for u in model.u.windows(2) {
            for k in 0..3 {
                // b (u1 - u0)^2: Q = [[2b, -2b], [-2b, 2b]].
                let (a, b) = (u[0][k].0, u[1][k].0);
                diag[a] += 2.0 * wb;
                diag[b] += 2.0 * wb;
                let (lo, hi) = (a.min(b), a.max(b));
                off[lo].push((hi, -2.0 * wb));
            }
        }
    }
    let q_lower: Vec<Vec<(usize, f64)>> = (0..n)
        .map(|j| {
            let mut col = Vec::with_capacity(1 + off[j].len());
            if diag[j] != 0.0 {
                col.push((j, diag[j]));
            }
            col.extend(off[j].iter().copied());
            col
        })
        .collect();
    let sol = solve_qp(&qp, &q_lower, settings);
    if sol.status != SolveStatus::Optimal || model.milp.max_violation(&sol.x) > 1e-6 {
        return None;
    }
    let before = exact_objective(model, pb, x);
    let after = exact_objective(model, pb, &sol.x);
    (after <= before).then_some(Polished { x: sol.x, objective_after: after })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::milp::solve;
    use crate::search::P2Options;
    use world::model::dynamics::{AgentModel, AgentState};
    use world::model::geometry::Aabb;

    #[test]
    fn the_polish_lowers_the_exact_objective_and_keeps_the_milps_visits() {
        let agent = AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0);
        let cuboids = [Aabb::new([30.0, -1.0, 9.0], [32.0, 1.0, 11.0]), Aabb::new([60.0, 20.0, 9.0], [62.0, 22.0, 11.0])];
        let keep_out = [Aabb::new([12.0, -6.0, 0.0], [18.0, 6.0, 30.0])];
        let pb = P2Problem {
            model: &agent,
            x0: AgentState { position: [0.0, 0.0, 10.0], velocity: [0.0; 3] },
            horizon: 8,
            cuboids: &cuboids,
            visited: &[false, false],
            keep_out: &keep_out,
            bounds: Aabb::new([-200.0, -200.0, 0.0], [200.0, 200.0, 100.0]),
            target: cuboids[0].centre(),
            weights: [0.3, 0.001, 1.5],
            incumbent: None,
        };
        let model = P2Model::build(&pb, &P2Options::default());
        let settings = SolverSettings { mip_rel_gap: 1e-6, ..SolverSettings::real_time() };
        let milp = solve(&model.milp, None, &settings);
        assert_eq!(milp.status, SolveStatus::Optimal);
        let p = polish(&model, &pb, &milp.x, &settings).expect("the fixed-binary QP solves");
        // The tangent planes under-estimate each square: the MILP's own objective is below its
        // exact one, and the QP over the same binaries can only lower the exact one.
        let before = exact_objective(&model, &pb, &milp.x);
        assert!(milp.objective <= before + 1e-6, "{} vs {before}", milp.objective);
        assert!(p.objective_after <= before, "{before} -> {}", p.objective_after);
        assert!(model.milp.max_violation(&p.x) <= 1e-6);
        assert_eq!(model.planned_visits(&p.x), model.planned_visits(&milp.x), "the binaries stay fixed");
        assert!(p.objective_after.is_finite() && (p.objective_after - exact_objective(&model, &pb, &p.x)).abs() < 1e-9);
    }
}
