//! (P2) as a [`Milp`]: the paper's formulation as written, and the compact, pruned one.
//!
//! Both share the dynamics (P2_1), (P2_8), limits (P2_9), (P2_10), the linearised objective
//! (mission_objective, see `epigraph`) and the ground / surveillance bounds. They differ in how
//! "the agent is inside cuboid n at step tau" and "the agent is outside obstacle psi" are encoded.
//! `docs/formulation.md` argues why the compact encoding is equivalent.

use super::box_faces::{hull, sample_outside, support};
use super::epigraph::{epigraph_value, max_error, tangent_points};
use super::incumbent::incumbent_boxes;
use super::p2_options::{Formulation, P2Options};
use super::problem::P2Problem;
use super::separation::{add_separation, AvoidancePair, Separation};
use crate::milp::trajectory::{add_trajectory, clipped_reach, TrajectoryVars};
use crate::milp::{Milp, Var};
use world::model::geometry::{Aabb, Vec3};

/// Where every variable of the built model lives, for warm starts and decoding.
#[derive(Clone, Debug)]
pub struct P2Model {
    pub milp: Milp,
    pub formulation: Formulation,
    pub horizon: usize,
    pub u: Vec<[Var; 3]>,
    pub p: Vec<[Var; 3]>,
    pub v: Vec<[Var; 3]>,
    pub(super) dist_epi: Vec<([Var; 3], [Vec<f64>; 3])>,
    pub(super) du_epi: Vec<([Var; 3], Vec<f64>)>,
    /// Compact: (tau, n, w). Paper: (tau, n, b~).
    pub visit: Vec<(usize, usize, Var)>,
    /// Paper only: (tau, n, face, b).
    paper_faces: Vec<(usize, usize, usize, Var)>,
    /// Paper only: (n, b^).
    paper_hat: Vec<(usize, Var)>,
    /// (n, y).
    pub reward: Vec<(usize, Var)>,
    /// (tau, obstacle, face, binary, sense): compact `s` (1 = this face separates), paper `z`
    /// (1 = this face is relaxed).
    obstacle_faces: Vec<(usize, usize, usize, Var)>,
    /// Obstacle pairs whose separation is forced to one face without a binary.
    pub forced_pairs: usize,
    /// True when some obstacle cannot be avoided at some step within the reachable boxes.
    pub trivially_infeasible: bool,
    /// Bound on the objective error of the linearisation (mission_objective units).
    pub objective_error_bound: f64,
    /// Per-step reachable boxes used for pruning and big-M.
    pub reach: Vec<Aabb>,
}

impl P2Model {
    /// Panics on options that [`P2Options::validate`] refuses ([`Mpc::new`](super::Mpc::new)
    /// checks them once, up front): they would loop forever in the tangent points.
    pub fn build(pb: &P2Problem, opt: &P2Options) -> Self {
        if let Err(e) = opt.validate() {
            panic!("P2Model::build: {e}");
        }
        let t_len = pb.horizon;
        let m = pb.model;
        let mut milp = Milp::new();
        let [wa, wb, wc] = pb.weights;

        let mut reach = clipped_reach(m, &pb.x0, t_len, &pb.bounds);
        let incumbent = match pb.incumbent {
            Some(j0) if opt.incumbent_prune && opt.prune && opt.formulation == Formulation::Compact => Some(j0),
            _ => None,
        };
        if let Some(j0) = incumbent {
            reach = incumbent_boxes(pb, opt, &reach, j0);
        }
        // A finite box around everything, for the big-M of the unpruned models.
        let mut world = reach.iter().fold(Aabb::new(pb.x0.position, pb.x0.position), |acc, r| hull(&acc, r));
        for c in pb.cuboids.iter().chain(pb.keep_out.iter()) {
            world = hull(&world, c);
        }
        world = world.inflated(10.0);
        let region = |tau: usize| if opt.prune { reach[tau] } else { world };

        // (P2_1), (P2_8), (P2_9), (P2_10) and the ground / surveillance bounds.
        let TrajectoryVars { u, p, v } = add_trajectory(&mut milp, m, &pb.x0, t_len, &pb.bounds);
        if incumbent.is_some() {
            // The incumbent boxes are not implied by the dynamics: state them, so every big-M and
            // pruning decision below stays valid for every point of the model.
            for (tau, r) in reach.iter().enumerate() {
                for k in 0..3 {
                    let c = p[tau][k].0;
                    milp.col_lo[c] = milp.col_lo[c].max(r.min[k]);
                    milp.col_hi[c] = milp.col_hi[c].min(r.max[k]);
                }
            }
        }

        // (mission_objective), first term: a ||H x_{t+tau+1} - x*||^2, applied at every tau and
        // averaged (our reading of tau*, see docs/formulation.md), as tangent-plane epigraphs.
        let mut error_bound = 0.0;
        let mut dist_epi = Vec::new();
        if wa > 0.0 {
            let w = wa / t_len as f64;
            for tau in 0..t_len {
                let r = reach[tau];
                let mut vars = [Var(0); 3];
                let mut pts: [Vec<f64>; 3] = Default::default();
                for k in 0..3 {
                    let (lo, hi) = (r.min[k] - pb.target[k], r.max[k] - pb.target[k]);
                    pts[k] = tangent_points(lo, hi, opt.distance_resolution, opt.tangent_growth);
                    error_bound += w * max_error(&pts[k], lo, hi);
                    let e = milp.add_col(w, 0.0, f64::INFINITY);
                    for g in &pts[k] {
                        // e >= 2 g (p - x*) - g^2
                        milp.add_ge(&[(e, 1.0), (p[tau][k], -2.0 * g)], -2.0 * g * pb.target[k] - g * g);
                    }
                    vars[k] = e;
                }
                dist_epi.push((vars, pts));
            }
        }
        // Second term: b sum_{tau=1}^{T-1} ||u_{t+tau} - u_{t+tau-1}||^2.
        let mut du_epi = Vec::new();
        if wb > 0.0 {
            let span = 2.0 * m.u_max;
            let pts = tangent_points(-span, span, opt.control_resolution, opt.tangent_growth);
            for tau in 1..t_len {
                let mut vars = [Var(0); 3];
                for k in 0..3 {
                    let e = milp.add_col(wb, 0.0, f64::INFINITY);
                    for g in &pts {
                        milp.add_ge(&[(e, 1.0), (u[tau][k], -2.0 * g), (u[tau - 1][k], 2.0 * g)], -g * g);
                    }
                    vars[k] = e;
                }
                error_bound += 3.0 * wb * max_error(&pts, -span, span);
                du_epi.push((vars, pts.clone()));
            }
        }

        let mut model = P2Model {
            milp,
            formulation: opt.formulation,
            horizon: t_len,
            u,
            p,
            v,
            dist_epi,
            du_epi,
            visit: Vec::new(),
            paper_faces: Vec::new(),
            paper_hat: Vec::new(),
            reward: Vec::new(),
            obstacle_faces: Vec::new(),
            forced_pairs: 0,
            trivially_infeasible: false,
            objective_error_bound: error_bound,
            reach: reach.clone(),
        };
        match opt.formulation {
            Formulation::Paper => model.add_paper_search(pb, &world, wc),
            Formulation::Compact => model.add_compact_search(pb, opt, &region, wc),
        }
        match opt.formulation {
            Formulation::Paper => model.add_paper_avoidance(pb, opt, &world),
            Formulation::Compact => model.add_compact_avoidance(pb, opt, &region),
        }
        model
    }

    /// (P2_2)-(P2_4) and (P2_11) as written, with one big-M valid over the whole `world`.
    fn add_paper_search(&mut self, pb: &P2Problem, world: &Aabb, wc: f64) {
        let big_m = world.min.iter().chain(world.max.iter()).fold(0.0_f64, |a, v| a.max(v.abs())) + 1.0;
        let faces = 6.0;
        for (n, c) in pb.cuboids.iter().enumerate() {
            let hs = c.halfspaces();
            let mut tildes = Vec::with_capacity(self.horizon);
            for tau in 0..self.horizon {
                let mut sum = Vec::with_capacity(7);
                for (l, h) in hs.iter().enumerate() {
                    let b = self.milp.add_binary(0.0);
                    // (P2_2): A_{n,l} H x + (M - B_{n,l}) b <= M
                    self.milp.add_le(&[(self.p[tau][h.axis], h.sign), (b, big_m - h.offset)], big_m);
                    self.paper_faces.push((tau, n, l, b));
                    sum.push((b, -1.0));
                }
                let bt = self.milp.add_binary(0.0);
                // (P2_3): L b~ - sum_l b <= 0
                sum.push((bt, faces));
                self.milp.add_le(&sum, 0.0);
                self.visit.push((tau, n, bt));
                tildes.push(bt);
            }
            let hat = self.milp.add_binary(0.0);
            // (P2_11): b^_n <= sum_tau b~_{tau,n}
            let mut row: Vec<(Var, f64)> = tildes.iter().map(|b| (*b, -1.0)).collect();
            row.push((hat, 1.0));
            self.milp.add_le(&row, 0.0);
            self.paper_hat.push((n, hat));
            let y = self.milp.add_binary(-wc);
            // (P2_4) as printed: y_n <= b^_n + V(n). For visited cuboids this rewards a constant
            // c (decisions unchanged); we report the objective without that constant.
            let visited = if pb.visited[n] { 1.0 } else { 0.0 };
            self.milp.add_le(&[(y, 1.0), (hat, -1.0)], visited);
            if pb.visited[n] {
                self.milp.objective_offset += wc;
            }
            self.reward.push((n, y));
        }
    }

    /// One binary `w_{tau,n}` per reachable (step, unvisited cuboid), per-face big-M from the
    /// reachable box; `y_n` continuous (integral at the optimum, see docs/formulation.md).
    fn add_compact_search(&mut self, pb: &P2Problem, opt: &P2Options, region: &dyn Fn(usize) -> Aabb, wc: f64) {
        for (n, c) in pb.cuboids.iter().enumerate() {
            if pb.visited[n] {
                continue; // (P2_4): no reward for visited cuboids, so no binaries either.
            }
            let mut ws = Vec::new();
            for tau in 0..self.horizon {
                let r = region(tau);
                if opt.prune && !r.intersects(c) {
                    continue;
                }
                let w = self.milp.add_binary(0.0);
                for h in c.halfspaces() {
                    // w = 1  =>  A_{n,l} p <= B_{n,l}   (P2_2, P2_3 merged)
                    let big_m = support(&r, h.axis, h.sign) - h.offset;
                    if big_m > 0.0 {
                        self.milp.add_le(&[(self.p[tau][h.axis], h.sign), (w, big_m)], h.offset + big_m);
                    }
                }
                self.visit.push((tau, n, w));
                ws.push(w);
            }
            if ws.is_empty() {
                continue;
            }
            let y = self.milp.add_col(-wc, 0.0, 1.0);
            // (P2_11)+(P2_4): y_n <= sum_tau w_{tau,n}; at most one counted visit per cuboid.
            let mut row: Vec<(Var, f64)> = ws.iter().map(|w| (*w, -1.0)).collect();
            row.push((y, 1.0));
            self.milp.add_le(&row, 0.0);
            let once: Vec<(Var, f64)> = ws.iter().map(|w| (*w, 1.0)).collect();
            self.milp.add_le(&once, 1.0);
            self.reward.push((n, y));
        }
    }

    /// (P2_5)-(P2_6) with `>=` plus a margin, for every step, obstacle and face, one big-M.
    fn add_paper_avoidance(&mut self, pb: &P2Problem, opt: &P2Options, world: &Aabb) {
        let eps = opt.strict_margin;
        for (psi, o) in pb.keep_out.iter().enumerate() {
            let hs = o.halfspaces();
            for tau in 0..self.horizon {
                let mut row = Vec::with_capacity(6);
                for (l, h) in hs.iter().enumerate() {
                    // Relaxed (z = 1) the row must hold anywhere in the world: M = B + eps - min A p.
                    let big_m = h.offset + eps + support(world, h.axis, -h.sign);
                    let z = self.milp.add_binary(0.0);
                    // (P2_5): A_{psi,l} H x >= B_{psi,l} + eps - M z
                    self.milp.add_ge(&[(self.p[tau][h.axis], h.sign), (z, big_m)], h.offset + eps);
                    if opt.segment_avoidance {
                        if tau == 0 {
                            if !sample_outside(h.sign, h.axis, h.offset, &pb.x0.position, eps) {
                                self.milp.col_lo[z.0] = 1.0;
                            }
                        } else {
                            self.milp.add_ge(&[(self.p[tau - 1][h.axis], h.sign), (z, big_m)], h.offset + eps);
                        }
                    }
                    self.obstacle_faces.push((tau, psi, l, z));
                    row.push((z, 1.0));
                }
                // (P2_6): sum_l z <= L - 1
                self.milp.add_le(&row, 5.0);
                if opt.segment_avoidance && tau == 0 && row.iter().all(|(z, _)| self.milp.col_lo[z.0] == 1.0) {
                    // The measured position is inside the grown box: keep only the sample check.
                    for (z, _) in &row {
                        self.milp.col_lo[z.0] = 0.0;
                    }
                }
            }
        }
    }

    /// Binaries only where an obstacle is reachable and only for faces that can separate.
    fn add_compact_avoidance(&mut self, pb: &P2Problem, opt: &P2Options, region: &dyn Fn(usize) -> Aabb) {
        for (psi, o) in pb.keep_out.iter().enumerate() {
            for tau in 0..self.horizon {
                let prev = if tau == 0 { Aabb::new(pb.x0.position, pb.x0.position) } else { region(tau - 1) };
                let pair = AvoidancePair { tau, obstacle: o, here: region(tau), prev, x0: pb.x0.position };
                match add_separation(&mut self.milp, &self.p, &pair, opt.strict_margin, opt.segment_avoidance, opt.prune) {
                    Separation::Skipped => {}
                    Separation::Forced => self.forced_pairs += 1,
                    Separation::Impossible => self.trivially_infeasible = true,
                    Separation::Binaries(faces) => {
                        self.obstacle_faces.extend(faces.into_iter().map(|(l, s)| (tau, psi, l, s)));
                    }
                }
            }
        }
    }

    /// A full column vector for the rollout of `controls` from `x0`, binaries derived from it.
    pub fn start_vector(&self, pb: &P2Problem, opt: &P2Options, controls: &[Vec3]) -> Vec<f64> {
        let mut x = vec![0.0; self.milp.num_cols()];
        let traj = pb.model.rollout(&pb.x0, controls);
        for tau in 0..self.horizon {
            for k in 0..3 {
                x[self.u[tau][k].0] = controls[tau][k];
                x[self.p[tau][k].0] = traj[tau].position[k];
                x[self.v[tau][k].0] = traj[tau].velocity[k];
            }
        }
        for (tau, (vars, pts)) in self.dist_epi.iter().enumerate() {
            for k in 0..3 {
                x[vars[k].0] = epigraph_value(&pts[k], traj[tau].position[k] - pb.target[k]).max(0.0);
            }
        }
        for (i, (vars, pts)) in self.du_epi.iter().enumerate() {
            let tau = i + 1;
            for k in 0..3 {
                x[vars[k].0] = epigraph_value(pts, controls[tau][k] - controls[tau - 1][k]).max(0.0);
            }
        }
        let inside = |tau: usize, n: usize| pb.cuboids[n].contains(&traj[tau].position, -1e-9);
        let mut counted = vec![false; pb.cuboids.len()];
        for &(tau, n, var) in &self.visit {
            let hit = inside(tau, n) && (self.formulation == Formulation::Paper || !counted[n]);
            if hit {
                counted[n] = true;
            }
            x[var.0] = if hit { 1.0 } else { 0.0 };
        }
        for &(tau, n, l, var) in &self.paper_faces {
            let h = pb.cuboids[n].halfspaces()[l];
            x[var.0] = if h.lhs(&traj[tau].position) <= h.offset - 1e-9 { 1.0 } else { 0.0 };
        }
        for &(n, var) in &self.paper_hat {
            x[var.0] = if counted[n] { 1.0 } else { 0.0 };
        }
        for &(n, var) in &self.reward {
            let credit = counted[n] || (self.formulation == Formulation::Paper && pb.visited[n]);
            x[var.0] = if credit { 1.0 } else { 0.0 };
        }
        // Obstacles: pick, per (tau, psi), the first face that separates the sample (and segment).
        // An optimal plan sits exactly on the margin (its rows are `>= offset + strict_margin`), so
        // a sample within half the feasibility tolerance (1e-7) short of it still counts.
        let eps = opt.strict_margin - 0.5e-7;
        let mut chosen: std::collections::HashMap<(usize, usize), usize> = Default::default();
        for &(tau, psi, l, _) in &self.obstacle_faces {
            if chosen.contains_key(&(tau, psi)) {
                continue;
            }
            let h = pb.keep_out[psi].halfspaces()[l];
            let here = sample_outside(h.sign, h.axis, h.offset, &traj[tau].position, eps);
            let before = if tau == 0 { pb.x0.position } else { traj[tau - 1].position };
            let prev = !opt.segment_avoidance || sample_outside(h.sign, h.axis, h.offset, &before, eps);
            let lo_ok = self.obstacle_faces.iter().any(|&(t2, p2, l2, var)| {
                t2 == tau && p2 == psi && l2 == l && self.milp.col_hi[var.0] >= 0.5 && self.milp.col_lo[var.0] <= 0.5
            });
            if here && prev && lo_ok {
                chosen.insert((tau, psi), l);
            }
        }
        for &(tau, psi, l, var) in &self.obstacle_faces {
            let picked = chosen.get(&(tau, psi)) == Some(&l);
            x[var.0] = match (self.formulation, picked) {
                (Formulation::Compact, true) => 1.0,
                (Formulation::Compact, false) => 0.0,
                (Formulation::Paper, true) => 0.0,
                (Formulation::Paper, false) => 1.0,
            };
        }
        x
    }

    /// Controls `u_{t+tau|t}` of a solution.
    pub fn controls(&self, x: &[f64]) -> Vec<Vec3> {
        self.u.iter().map(|u| u.map(|v| x[v.0])).collect()
    }

    /// Cuboids the solution plans to visit, with the step.
    pub fn planned_visits(&self, x: &[f64]) -> Vec<(usize, usize)> {
        self.visit.iter().filter(|(_, _, v)| x[v.0] > 0.5).map(|(t, n, _)| (*t, *n)).collect()
    }

    pub fn num_binaries(&self) -> usize {
        self.milp.num_binaries()
    }
}

/// The paper's binary count `2 N |J| + T [N |J| (L + 1) + |Psi| L]` (Sec. VII-B).
pub fn paper_binary_count(cuboids_per_object: usize, objects: usize, horizon: usize, obstacles: usize) -> usize {
    let l = 6;
    2 * cuboids_per_object * objects + horizon * (cuboids_per_object * objects * (l + 1) + obstacles * l)
}
