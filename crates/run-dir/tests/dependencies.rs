//! The run-directory crate's dependencies are an allowlist — errors, serde, CSV, JSON and libc
//! (the lock's liveness check) — never the learner (burn, ficl-agent), the scenario (ficl-drone) or
//! the engine (ficl-experiment): the data contract between the loop and the report stands alone.

#[test]
fn the_run_directory_crate_depends_only_on_its_allowlist() {
    let manifest = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml"))
        .expect("crates/run-dir/Cargo.toml");
    let mut in_dependencies = false;
    let mut found = Vec::new();
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            in_dependencies = line == "[dependencies]";
        } else if in_dependencies && !line.is_empty() && !line.starts_with('#') {
            found.push(line.split(['.', ' ', '=']).next().unwrap().to_string());
        }
    }
    assert_eq!(found, ["anyhow", "csv", "libc", "serde", "serde_json"]);
}
