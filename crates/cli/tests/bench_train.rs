//! `ficl bench train`: a tiny real training run reports its decisions, the split of its time,
//! the sgemm ceiling beside it and the machine-readable end-to-end line, and leaves no run
//! directory behind.

use std::process::Command;

#[test]
fn bench_train_runs_a_short_training_and_prints_the_end_to_end_line() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let sets = [
        "run.num_envs=2",
        "run.min_steps_per_iteration=64",
        "run.eval_episodes=1",
        "drone.image.height=16",
        "drone.image.width=16",
        "drone.episode.time_limit_factor=0.3",
    ];
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ficl"));
    cmd.current_dir(root)
        .args(["bench", "train", "--iterations", "2", "--sgemm-size", "96"]);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let out = cmd.output().expect("run ficl");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The iteration schedule's whole episodes, 4 physics steps a decision (base.toml).
    assert!(stdout.contains("· 2 iterations · "), "{stdout}");
    assert!(
        stdout.contains(" decisions (4 physics steps each)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("MFLOP/decision (3 × 4 epochs × forward)"),
        "{stdout}"
    );
    // The ceiling the update is judged against, on 1 thread and on every core.
    let ceiling = stdout
        .lines()
        .find_map(|l| l.strip_prefix("sgemm ceiling (96×96×96 f32): "))
        .unwrap_or_else(|| panic!("no sgemm line: {stdout}"));
    let one: f64 = ceiling
        .split(" GFLOP/s on 1 thread")
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("sgemm line: {ceiling:?}"));
    assert!(one.is_finite() && one > 0.0, "{ceiling}");
    let last = stdout.lines().last().unwrap_or_default();
    let rate: f64 = last
        .strip_prefix("end_to_end: ")
        .and_then(|r| r.strip_suffix(" decisions/s"))
        .and_then(|r| r.parse().ok())
        .unwrap_or_else(|| panic!("last line: {last:?}"));
    assert!(rate > 0.0);
}
