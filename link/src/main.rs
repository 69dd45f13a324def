//! `sar_link`: the vehicle's off-board link (see the crate documentation).

fn main() -> std::process::ExitCode {
    runtime::cli::run_main("link", |a: runtime::cli::LinkArgs| link::process::run(&a))
}
