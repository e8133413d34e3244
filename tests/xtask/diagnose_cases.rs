//! `cargo xtask diagnose --check`: every shipped case's files are read and paired
//! (each set of its scenario's board) without a simulation.

use std::process::Command;

fn xtask() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
}

#[test]
fn every_diagnose_case_reads_its_files() {
    // `--check` reads each shipped case's scenarios and recording sets (and checks that
    // each set is of its scenario's board) without simulating: a case whose files were
    // moved, or a set remade for another board, fails here, not ten minutes into a run.
    let o = xtask()
        .args(["diagnose", "--case", "all", "--check"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for needle in [
        "synthetic-paper: files read",
        "concealed-drag: files read",
        "dem-made: files read: R600",
        "R1000: scenarios/across-models/r1000-spring-level.ron (linear-spring snow), 5 trials of scenarios/recordings/dem-made/r1000",
        "Rst: scenarios/across-models/rst-spring-level.ron",
    ] {
        assert!(out.contains(needle), "missing {needle:?} in:\n{out}");
    }
}
