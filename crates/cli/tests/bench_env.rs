//! `ficl bench env`: the physics-only lines that scripts parse keep their shape, and
//! `--camera` reports one line per fidelity level (figures are not asserted).

use std::process::Command;

fn bench_env(args: &[&str]) -> Vec<String> {
    let out = Command::new(env!("CARGO_BIN_EXE_ficl"))
        .args(["bench", "env"])
        .args(args)
        .output()
        .expect("run ficl");
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn physics_only_lines_keep_their_shape() {
    let lines = bench_env(&["--steps", "2000", "--envs", "4", "--threads", "2"]);
    assert_eq!(lines.len(), 4, "{lines:?}");
    assert!(lines[0].starts_with("physics-only drone steps, difficulty far ("));
    assert!(lines[1].starts_with("single env, 1 thread: 2000 steps in "));
    assert!(lines[1].contains(" M steps/s (") && lines[1].contains(" episodes, checksum "));
    assert!(lines[2].starts_with("VecEnv 4 envs, 1 thread(s): 2000 steps in "));
    assert!(lines[3].starts_with("VecEnv 4 envs, 2 thread(s): 2000 steps in "));
    assert!(lines[3].ends_with(" episodes)") && lines[3].contains(" M/s per thread, "));
}

#[test]
fn camera_reports_every_fidelity_level() {
    let lines = bench_env(&[
        "--camera",
        "--image-size",
        "8",
        "--envs",
        "2",
        "--steps",
        "20",
        "--threads",
        "1",
    ]);
    assert_eq!(lines.len(), 4, "{lines:?}");
    assert!(
        lines[0].starts_with("camera drone steps: 2 envs, 8x8 images, difficulty far, 1 thread(s)")
    );
    for (line, level) in lines[1..].iter().zip(["LF1", "LF2", "HF"]) {
        assert!(
            line.starts_with(&format!("{level}: 20 steps in ")),
            "{line}"
        );
        assert!(
            line.contains(" env steps/s (") && line.ends_with(" episodes)"),
            "{line}"
        );
    }
}
