//! Mixed-integer programs: a solver-independent model and the HiGHS backend.
pub mod highs_backend;
pub mod model;
pub mod trajectory;

pub use highs_backend::{
    check_option, solve, solve_qp, MilpSolution, OptionValue, SolveStatus, SolverFailure, SolverProfile, SolverSettings,
};
pub use model::{Milp, Var};
