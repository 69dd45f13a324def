//! `sar_station`: the ground station (see the crate documentation).

fn main() -> std::process::ExitCode {
    runtime::cli::run_main("station", station::process::run)
}
