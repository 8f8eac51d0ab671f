//! The arrows that must never exist in the crate graph (ARCHITECTURE.md): the run directory
//! (ficl-run-dir) depends on an allowlist of third-party crates only, and the report
//! (ficl-report) on the run directory and an allowlist of third-party crates — never the learner
//! (burn, ficl-agent), the scenario (ficl-drone) or this engine — and those third-party crates
//! pull none of ours in, so burn stays out of both trees.

use std::path::Path;

/// The names under `[dependencies]` of a crate's manifest, in order.
fn dependencies(manifest: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(manifest).expect("the crate's Cargo.toml");
    let mut in_dependencies = false;
    let mut found = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            in_dependencies = line == "[dependencies]";
        } else if in_dependencies && !line.is_empty() && !line.starts_with('#') {
            found.push(line.split(['.', ' ', '=']).next().unwrap().to_string());
        }
    }
    found
}

#[test]
fn the_report_and_run_directory_crates_depend_only_on_their_allowlists() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    assert_eq!(
        dependencies(&crates.join("report/Cargo.toml")),
        [
            "anyhow",
            "ficl-run-dir",
            "plotters",
            "rand",
            "rand_chacha",
            "serde_json",
            "toml"
        ]
    );
    assert_eq!(
        dependencies(&crates.join("run-dir/Cargo.toml")),
        ["anyhow", "csv", "libc", "serde", "serde_json", "toml"]
    );
}
