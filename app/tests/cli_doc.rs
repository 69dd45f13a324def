//! `docs/cli.md` is generated from the command lines' clap definitions, so the flag reference is
//! never a second hand-kept copy: this test renders every command's `--help` and fails when the
//! file differs. `SAR_BLESS=1 cargo test --release -p app --test cli_doc` writes it anew.

use clap::CommandFactory;

fn section(out: &mut String, title: &str, mut cmd: clap::Command) {
    cmd = cmd.term_width(100);
    out.push_str(&format!("## `{title}`\n\n```text\n{}```\n\n", cmd.render_long_help().to_string().trim_end().to_owned() + "\n"));
}

fn rendered() -> String {
    let mut out = String::from(
        "# Command lines\n\n\
         Generated from the clap definitions (`app/src/cli.rs`, `app/src/bench/cli.rs`,\n\
         `runtime/src/cli/`) by `app/tests/cli_doc.rs`; regenerate with\n\
         `SAR_BLESS=1 cargo test --release -p app --test cli_doc`. Each binary prints the same with `--help`.\n\n",
    );
    let planner = app::cli::PlannerCli::command();
    for name in ["simulate", "launch", "gen-world", "node"] {
        let sub = planner.find_subcommand(name).unwrap_or_else(|| panic!("planner {name}")).clone();
        section(&mut out, &format!("planner {name}"), sub);
    }
    let bench = planner.find_subcommand("bench").expect("planner bench").clone();
    for sub in bench.get_subcommands() {
        section(&mut out, &format!("planner bench {}", sub.get_name()), sub.clone());
    }
    section(&mut out, "px4_bridge", runtime::cli::BridgeArgs::command());
    section(&mut out, "mock_px4", runtime::cli::MockPx4Args::command());
    section(&mut out, "estimator_stub", runtime::cli::EstimatorArgs::command());
    section(&mut out, "controller_stub", runtime::cli::ControllerArgs::command());
    section(&mut out, "sar_link", runtime::cli::LinkArgs::command());
    section(&mut out, "sar_station (planner station)", runtime::cli::StationArgs::command());
    out.trim_end().to_string() + "\n"
}

#[test]
fn docs_cli_md_is_the_command_lines_help() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/cli.md");
    let want = rendered();
    if std::env::var_os("SAR_BLESS").is_some() {
        std::fs::write(&path, &want).expect("write docs/cli.md");
        return;
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    if have != want {
        let first = have.lines().zip(want.lines()).position(|(a, b)| a != b).unwrap_or(have.lines().count().min(want.lines().count()));
        panic!(
            "docs/cli.md is not the command lines' help (first difference at line {}: {:?} vs {:?}); \
             regenerate it with `SAR_BLESS=1 cargo test --release -p app --test cli_doc`",
            first + 1,
            have.lines().nth(first).unwrap_or(""),
            want.lines().nth(first).unwrap_or("")
        );
    }
}
