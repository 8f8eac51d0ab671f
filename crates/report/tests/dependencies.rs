//! The report crate's dependencies are an allowlist: numbers, figures and a seeded RNG, never the
//! learner (burn, ficl-agent), the scenario (ficl-drone) or the engine (ficl-experiment). These
//! four third-party crates pull none of them in, so the allowlist keeps burn out of the whole tree.

#[test]
fn the_report_crate_depends_only_on_its_allowlist() {
    let manifest = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml"))
        .expect("crates/report/Cargo.toml");
    let mut in_dependencies = false;
    let mut found = Vec::new();
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            in_dependencies = line == "[dependencies]";
        } else if in_dependencies && !line.is_empty() && !line.starts_with('#') {
            found.push(line.split(['.', ' ', '=']).next().unwrap().to_string());
        }
    }
    assert_eq!(found, ["anyhow", "plotters", "rand", "rand_chacha"]);
}
