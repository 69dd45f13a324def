//! The only module that talks to HiGHS: turns a [`Milp`] into a HiGHS model, solves it with
//! fixed, deterministic settings and maps the outcome to a [`SolveStatus`].

use std::time::Instant;

use highs::{HighsModelStatus, HighsSolutionStatus, RowProblem, Sense};

use super::model::Milp;

/// HiGHS settings applied to every solve. Each field maps to one HiGHS option.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverSettings {
    /// `time_limit` [s].
    pub time_limit_s: f64,
    /// `mip_rel_gap`.
    pub mip_rel_gap: f64,
    /// `mip_abs_gap`.
    pub mip_abs_gap: f64,
    /// `threads`: HiGHS' worker pool size (fixed for determinism).
    pub threads: u32,
    /// `random_seed` (fixed for determinism).
    pub random_seed: i32,
    /// `presolve` ("choose", "on", "off").
    pub presolve: &'static str,
    /// `mip_heuristic_effort`.
    pub mip_heuristic_effort: f64,
    /// Further options passed verbatim: (name, value).
    pub extra: Vec<(String, OptionValue)>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum OptionValue {
    Bool(bool),
    Int(i32),
    Float(f64),
    Str(String),
}

impl OptionValue {
    /// Parses a command-line value: `true`/`false`, an integer, a float, else a string.
    pub fn parse(text: &str) -> Self {
        match text {
            "true" => OptionValue::Bool(true),
            "false" => OptionValue::Bool(false),
            _ => text
                .parse::<i32>()
                .map(OptionValue::Int)
                .or_else(|_| text.parse::<f64>().map(OptionValue::Float))
                .unwrap_or_else(|_| OptionValue::Str(text.to_string())),
        }
    }
}

impl SolverSettings {
    /// The settings of the per-tick P2 solves, tuned on this machine (docs/performance.md has the
    /// measurements behind each line). With a feasible warm start there is always an incumbent,
    /// so HiGHS' own primal heuristics and sub-MIPs mostly spend time re-finding it, and the
    /// problems are small enough that restarts, probing and reliability strong branching cost
    /// more than they prune.
    pub(crate) fn real_time() -> Self {
        let off = |name: &str| (name.to_string(), OptionValue::Bool(false));
        Self {
            mip_heuristic_effort: 0.0,
            extra: vec![
                off("mip_heuristic_run_rins"),
                off("mip_heuristic_run_rens"),
                off("mip_heuristic_run_feasibility_jump"),
                off("mip_heuristic_run_root_reduced_cost"),
                off("mip_heuristic_run_zi_round"),
                off("mip_heuristic_run_shifting"),
                off("mip_allow_restart"),
                off("mip_allow_cut_separation_at_nodes"),
                // Presolve rule 15 (probing).
                ("presolve_rule_off".to_string(), OptionValue::Int(1 << 15)),
                // Pseudocost branching from the first node instead of strong branching.
                ("mip_pscost_minreliable".to_string(), OptionValue::Int(0)),
                ("mip_pool_soft_limit".to_string(), OptionValue::Int(50)),
                ("mip_lp_age_limit".to_string(), OptionValue::Int(3)),
            ],
            ..Self::default()
        }
    }
}

/// Which HiGHS settings a P2 solve uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum SolverProfile {
    /// HiGHS' defaults (deterministic: one thread, fixed seed): the model solved off the shelf.
    // `--highs-profile defaults` on the command line; the reports' name is accepted too.
    #[cfg_attr(feature = "clap", value(name = "defaults", alias = "highs-defaults"))]
    HighsDefaults,
    /// Tuned for the per-tick P2 solves: no heuristics or restarts that re-find a warm start
    /// (`SolverSettings::real_time`).
    RealTime,
}

impl SolverProfile {
    pub fn settings(self) -> SolverSettings {
        match self {
            SolverProfile::HighsDefaults => SolverSettings::default(),
            SolverProfile::RealTime => SolverSettings::real_time(),
        }
    }
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            time_limit_s: 10.0,
            mip_rel_gap: 1e-4,
            mip_abs_gap: 1e-6,
            threads: 1,
            random_seed: 0,
            presolve: "choose",
            mip_heuristic_effort: 0.05,
            extra: Vec::new(),
        }
    }
}

/// Outcome of a solve; none of these is an error of the program. Serialized as its
/// [`SolveStatus::as_str`] name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveStatus {
    /// Solved to the requested gap.
    Optimal,
    /// Time limit reached with a feasible incumbent.
    TimeLimited,
    /// Time limit reached without any feasible point.
    TimeLimitNoSolution,
    /// Proven infeasible.
    Infeasible,
    /// HiGHS failed, and how.
    SolverError(SolverFailure),
}

/// How HiGHS failed, kept so that a report says what HiGHS said, not only that it failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverFailure {
    /// HiGHS would not take the model (`Highs_passModel` refused it).
    Setup,
    /// HiGHS refused one of the `extra` options (they are checked when the settings are built,
    /// so reaching this is a bug).
    OptionRefused,
    /// `Highs_run` returned an error.
    Run,
    /// HiGHS ran and ended with this model status (HiGHS's name: "ModelError", "SolveError",
    /// "Unbounded", ...).
    ModelStatus(&'static str),
}

impl std::fmt::Display for SolverFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolverFailure::Setup => f.write_str("HiGHS refused the model"),
            SolverFailure::OptionRefused => f.write_str("HiGHS refused an option"),
            SolverFailure::Run => f.write_str("Highs_run returned an error"),
            SolverFailure::ModelStatus(s) => write!(f, "HiGHS model status {s}"),
        }
    }
}

impl std::fmt::Display for SolveStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolveStatus::SolverError(why) => write!(f, "{} ({why})", self.as_str()),
            _ => f.write_str(self.as_str()),
        }
    }
}

impl serde::Serialize for SolveStatus {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

/// HiGHS's name of a model status that is not an answer.
fn model_status_name(status: HighsModelStatus) -> &'static str {
    match status {
        HighsModelStatus::NotSet => "NotSet",
        HighsModelStatus::LoadError => "LoadError",
        HighsModelStatus::ModelError => "ModelError",
        HighsModelStatus::PresolveError => "PresolveError",
        HighsModelStatus::SolveError => "SolveError",
        HighsModelStatus::PostsolveError => "PostsolveError",
        HighsModelStatus::ModelEmpty => "ModelEmpty",
        HighsModelStatus::Unbounded => "Unbounded",
        HighsModelStatus::ReachedMemoryLimit => "ReachedMemoryLimit",
        HighsModelStatus::Optimal => "Optimal without a feasible point",
        _ => "Unknown",
    }
}

impl From<SolveStatus> for runtime::run_report::P1Status {
    fn from(s: SolveStatus) -> Self {
        use runtime::run_report::P1Status;
        match s {
            SolveStatus::Optimal => P1Status::Optimal,
            SolveStatus::TimeLimited => P1Status::TimeLimited,
            SolveStatus::TimeLimitNoSolution => P1Status::TimeLimitNoSolution,
            SolveStatus::Infeasible => P1Status::Infeasible,
            SolveStatus::SolverError(_) => P1Status::SolverError,
        }
    }
}

impl SolveStatus {
    pub fn has_solution(self) -> bool {
        matches!(self, SolveStatus::Optimal | SolveStatus::TimeLimited)
    }
    pub fn as_str(self) -> &'static str {
        match self {
            SolveStatus::Optimal => "optimal",
            SolveStatus::TimeLimited => "time_limited",
            SolveStatus::TimeLimitNoSolution => "time_limit_no_solution",
            SolveStatus::Infeasible => "infeasible",
            SolveStatus::SolverError(_) => "solver_error",
        }
    }
}

#[derive(Clone, Debug)]
pub struct MilpSolution {
    pub status: SolveStatus,
    /// Column values (empty without a solution).
    pub x: Vec<f64>,
    pub objective: f64,
    pub mip_gap: f64,
    /// Branch-and-bound nodes explored.
    pub nodes: i64,
    /// Wall time of model transfer plus solve [s].
    pub solve_s: f64,
}

/// Whether HiGHS takes the option `name` with `value` (tried on an empty model), else why not.
pub fn check_option(name: &str, value: &OptionValue) -> Result<(), String> {
    let Ok(mut model) = RowProblem::default().try_optimise(Sense::Minimise) else {
        return Err("HiGHS could not be started".into());
    };
    model.make_quiet();
    set_option(&mut model, name, value)
}

/// Sets one HiGHS option; an integer is also tried as a float (`mip_rel_gap=1`).
fn set_option(model: &mut highs::Model, name: &str, value: &OptionValue) -> Result<(), String> {
    let ok = match value {
        OptionValue::Bool(b) => model.try_set_option(name, *b),
        OptionValue::Int(i) => model.try_set_option(name, *i).or_else(|_| model.try_set_option(name, *i as f64)),
        OptionValue::Float(f) => model.try_set_option(name, *f),
        OptionValue::Str(s) => model.try_set_option(name, s.as_str()),
    };
    ok.map_err(|e| format!("HiGHS refuses it ({e:?}): an unknown name, or a value of the wrong type or range"))
}

/// Solves `milp`; `start`, when given, is offered to HiGHS as the initial incumbent.
pub fn solve(milp: &Milp, start: Option<&[f64]>, settings: &SolverSettings) -> MilpSolution {
    let t0 = Instant::now();
    let Ok(mut model) = load(milp, Integrality::Kept).try_optimise(Sense::Minimise) else {
        return failed(t0, SolverFailure::Setup);
    };
    model.make_quiet();
    model.set_option("time_limit", settings.time_limit_s.max(1e-3));
    model.set_option("mip_rel_gap", settings.mip_rel_gap);
    model.set_option("mip_abs_gap", settings.mip_abs_gap);
    model.set_option("threads", settings.threads.max(1) as i32);
    model.set_option("random_seed", settings.random_seed);
    model.set_option("presolve", settings.presolve);
    model.set_option("mip_heuristic_effort", settings.mip_heuristic_effort);
    for (name, value) in &settings.extra {
        if set_option(&mut model, name, value).is_err() {
            return failed(t0, SolverFailure::OptionRefused);
        }
    }
    if let Some(x) = start {
        // A rejected start is not fatal: HiGHS then solves from scratch.
        let _ = model.try_set_solution(Some(x), None, None, None);
    }
    let Ok(solved) = model.try_solve() else { return failed(t0, SolverFailure::Run) };
    let status = status_of(&solved);
    let nodes = int64_info(&solved, c"mip_node_count");
    let (x, objective) = if status.has_solution() {
        let x = solved.get_solution().columns().to_vec();
        let obj = milp.objective(&x);
        (x, obj)
    } else {
        (Vec::new(), f64::NAN)
    };
    let mip_gap = solved.double_info_value(c"mip_gap").unwrap_or(f64::NAN);
    MilpSolution { status, x, objective, mip_gap, nodes, solve_s: t0.elapsed().as_secs_f64() }
}

/// Solves `min c'x + 0.5 x'Qx` over `milp`'s rows and bounds with every column continuous (the
/// caller fixes the integers by their bounds): a convex QP by HiGHS' QP solver. `q_lower[j]`
/// holds the entries `(i, Q_ij)`, `i >= j`, of column `j` of `Q`'s lower triangle (Q positive
/// semidefinite). `x` is the QP's optimum, `objective` its value with the quadratic part.
pub fn solve_qp(milp: &Milp, q_lower: &[Vec<(usize, f64)>], settings: &SolverSettings) -> MilpSolution {
    let t0 = Instant::now();
    let Ok(mut model) = load(milp, Integrality::Relaxed).try_optimise(Sense::Minimise) else {
        return failed(t0, SolverFailure::Setup);
    };
    model.make_quiet();
    model.set_option("time_limit", settings.time_limit_s.max(1e-3));
    model.set_option("threads", settings.threads.max(1) as i32);
    model.set_option("random_seed", settings.random_seed);
    let mut q: Vec<Vec<(i32, f64)>> = vec![Vec::new(); milp.num_cols()];
    for (j, col) in q_lower.iter().enumerate().take(milp.num_cols()) {
        q[j] = col.iter().map(|&(i, v)| (i as i32, v)).collect();
    }
    if model.try_pass_hessian(highs::HessianFormat::Triangular, q).is_err() {
        return failed(t0, SolverFailure::Setup);
    }
    let Ok(solved) = model.try_solve() else { return failed(t0, SolverFailure::Run) };
    let status = status_of(&solved);
    let (x, objective) = if status.has_solution() {
        let x = solved.get_solution().columns().to_vec();
        let quad: f64 = q_lower
            .iter()
            .enumerate()
            .flat_map(|(j, col)| col.iter().map(move |&(i, v)| (i, j, v)))
            .map(|(i, j, v)| if i == j { 0.5 * v * x[i] * x[i] } else { v * x[i] * x[j] })
            .sum();
        let obj = milp.objective(&x) + quad;
        (x, obj)
    } else {
        (Vec::new(), f64::NAN)
    };
    MilpSolution { status, x, objective, mip_gap: 0.0, nodes: 0, solve_s: t0.elapsed().as_secs_f64() }
}

/// Whether the integer columns stay integer when a [`Milp`] is loaded.
#[derive(Clone, Copy, PartialEq)]
enum Integrality {
    Kept,
    /// Every column continuous (the QP polish fixes the integers by their bounds).
    Relaxed,
}

/// `milp`'s columns, bounds and rows as a HiGHS row problem.
fn load(milp: &Milp, integrality: Integrality) -> RowProblem {
    let mut pb = RowProblem::default();
    let cols: Vec<_> = (0..milp.num_cols())
        .map(|i| {
            let (c, lo, hi) = (milp.cost[i], milp.col_lo[i], milp.col_hi[i]);
            if milp.integer[i] && integrality == Integrality::Kept {
                pb.add_integer_column(c, lo..=hi)
            } else {
                pb.add_column(c, lo..=hi)
            }
        })
        .collect();
    for r in 0..milp.num_rows() {
        let terms: Vec<_> = milp.row(r).iter().map(|(v, k)| (cols[v.0], *k)).collect();
        pb.add_row(milp.row_lo[r]..=milp.row_hi[r], terms);
    }
    pb
}

/// A solve that ended in `why` before HiGHS gave an answer.
fn failed(t0: Instant, why: SolverFailure) -> MilpSolution {
    MilpSolution {
        status: SolveStatus::SolverError(why),
        x: Vec::new(),
        objective: f64::NAN,
        mip_gap: f64::NAN,
        nodes: 0,
        solve_s: t0.elapsed().as_secs_f64(),
    }
}

/// HiGHS' model status, and whether it holds a feasible point, as a [`SolveStatus`]: a limit
/// reached with a point is `TimeLimited`, without one `TimeLimitNoSolution`.
fn status_of(solved: &highs::SolvedModel) -> SolveStatus {
    let has_point = solved.primal_solution_status() == HighsSolutionStatus::Feasible;
    match solved.status() {
        HighsModelStatus::Optimal if has_point => SolveStatus::Optimal,
        HighsModelStatus::ReachedTimeLimit
        | HighsModelStatus::ReachedIterationLimit
        | HighsModelStatus::ReachedSolutionLimit
        | HighsModelStatus::ReachedInterrupt
        | HighsModelStatus::ObjectiveBound
        | HighsModelStatus::ObjectiveTarget => {
            if has_point {
                SolveStatus::TimeLimited
            } else {
                SolveStatus::TimeLimitNoSolution
            }
        }
        HighsModelStatus::Infeasible | HighsModelStatus::UnboundedOrInfeasible => SolveStatus::Infeasible,
        other => SolveStatus::SolverError(SolverFailure::ModelStatus(model_status_name(other))),
    }
}

fn int64_info(solved: &highs::SolvedModel, name: &std::ffi::CStr) -> i64 {
    let mut v: i64 = 0;
    // SAFETY: the pointer is HiGHS' own live instance; the name is NUL-terminated and the
    // out-pointer is a valid i64 (HiGHS' int64 info type).
    let status = unsafe { highs_sys::Highs_getInt64InfoValue(solved.as_ptr() as *mut _, name.as_ptr(), &mut v) };
    if status == highs_sys::kHighsStatusOk as highs_sys::HighsInt {
        v
    } else {
        -1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_knapsack_is_solved_exactly() {
        // max 5a + 4b + 3c  s.t. 2a + 3b + c <= 5, a,b,c binary  ->  a = 1, c = 1, (b = 0): 8 ... or a,b: 9 (2+3=5)
        let mut m = Milp::new();
        let a = m.add_binary(-5.0);
        let b = m.add_binary(-4.0);
        let c = m.add_binary(-3.0);
        m.add_le(&[(a, 2.0), (b, 3.0), (c, 1.0)], 5.0);
        let s = solve(&m, None, &SolverSettings::default());
        assert_eq!(s.status, SolveStatus::Optimal);
        assert!((s.objective + 9.0).abs() < 1e-9, "{}", s.objective);
        assert!(m.max_violation(&s.x) < 1e-9);
        // A feasible start is accepted and the answer does not change.
        let s2 = solve(&m, Some(&[1.0, 0.0, 1.0]), &SolverSettings::default());
        assert!((s2.objective + 9.0).abs() < 1e-9);
    }

    #[test]
    fn infeasible_is_a_status_not_a_panic() {
        let mut m = Milp::new();
        let a = m.add_binary(1.0);
        m.add_ge(&[(a, 1.0)], 2.0);
        assert_eq!(solve(&m, None, &SolverSettings::default()).status, SolveStatus::Infeasible);
    }

    #[test]
    fn a_failure_keeps_what_highs_said() {
        // min -x, x >= 0 unbounded above, with one integer so the MIP solver runs: no answer.
        let mut m = Milp::new();
        let x = m.add_col(-1.0, 0.0, f64::INFINITY);
        let b = m.add_binary(0.0);
        m.add_ge(&[(x, 1.0), (b, 1.0)], 0.0);
        let s = solve(&m, None, &SolverSettings::default());
        assert!(!s.status.has_solution(), "{}", s.status);
        if let SolveStatus::SolverError(why) = s.status {
            assert!(matches!(why, SolverFailure::ModelStatus(name) if name.starts_with("Unbounded")), "{why}");
        }
        // A rejected extra option names itself as the failure, not as "solver_error" alone.
        let settings = SolverSettings { extra: vec![("no_such_option".into(), OptionValue::Int(1))], ..SolverSettings::default() };
        let s = solve(&m, None, &settings);
        assert_eq!(s.status, SolveStatus::SolverError(SolverFailure::OptionRefused));
        assert_eq!(s.status.to_string(), "solver_error (HiGHS refused an option)");
        assert_eq!(serde_json::to_string(&s.status).unwrap(), "\"solver_error\"");
    }
}
