//! `estimator_stub`: stands in for the real state estimator (it will own the simulated plant) in the
//! three-process pipeline over iceoryx2. Not built yet: the pipeline is the next milestone, so this
//! binary says so and exits with an error instead of pretending to run.

use std::process::ExitCode;

fn main() -> ExitCode {
    eprintln!("estimator_stub: not implemented yet; the iceoryx2 pipeline is the next milestone (use `planner simulate`)");
    ExitCode::FAILURE
}
