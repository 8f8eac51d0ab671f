//! `ficl bench agent` runs end to end on a tiny configuration and ends with its two
//! machine-readable lines (figures are not asserted).

use std::process::Command;

#[test]
fn bench_agent_prints_figures_and_summary_lines() {
    let out = Command::new(env!("CARGO_BIN_EXE_ficl"))
        .args([
            "bench", "agent", "--size", "16", "--reps", "1", "--envs", "2", "--steps", "8",
        ])
        .args(["--iterations", "1", "--skip-impala"])
        .output()
        .expect("run ficl");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert!(lines.iter().any(|l| l.starts_with("default ")), "{stdout}");
    // The run.num_envs batch (8 by default) is timed besides 1 and 16.
    assert!(lines.iter().any(|l| l.contains("infer b8 ms")), "{stdout}");
    let n = lines.len();
    assert!(
        lines[n - 2].starts_with("learner: ") && lines[n - 2].ends_with(" samples/s"),
        "{stdout}"
    );
    assert!(
        lines[n - 1].starts_with("train_step_b64: ") && lines[n - 1].ends_with(" ms"),
        "{stdout}"
    );
    let rate: f64 = lines[n - 2]["learner: ".len()..]
        .trim_end_matches(" samples/s")
        .parse()
        .unwrap();
    assert!(rate > 0.0);
}

#[cfg(not(feature = "wgpu"))]
#[test]
fn bench_agent_on_a_backend_not_compiled_in_names_the_feature() {
    let out = Command::new(env!("CARGO_BIN_EXE_ficl"))
        .args([
            "bench", "agent", "--size", "16", "--reps", "1", "--device", "wgpu",
        ])
        .output()
        .expect("run ficl");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("Wgpu is not compiled in") && stderr.contains("cargo feature"),
        "{stderr}"
    );
}
