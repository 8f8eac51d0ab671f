//! Fuzzed teacher event files for `ficl teacher replay`: random event lines — every
//! field at ordinary, extreme, negative, missing or mistyped values, and lines that are no JSON
//! at all — give either a clean replay or an error naming the line; never a panic, a hang, or a
//! non-finite number in the Q values and probabilities it prints.

use std::io::Write;
use std::process::{Command, Stdio};

use proptest::prelude::*;

const CONFIG: &str = r#"
[curriculum]
difficulties = ["easy", "hard"]
fidelities = ["lo", "hi"]

[teacher]
kind = "window"
cost_aware = true
alpha = 0.5
beta = 2.0
window = 3
temperature = 0.5
"#;

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        (-3i64..12).prop_map(|v| v.to_string()),
        (-1.0f64..1.0).prop_map(|v| format!("{v}")),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("1e-320".to_string()),
        Just("0".to_string()),
        Just("18446744073709551616".to_string()),
        Just("\"0.1\"".to_string()),
        Just("null".to_string()),
    ]
}

fn line() -> impl Strategy<Value = String> {
    prop_oneof![
        8 => (number(), number(), number(), number(), any::<u8>()).prop_map(|(t, i, r, c, drop)| {
            let fields = [("task", t), ("iteration", i), ("mean_return", r), ("cost", c)];
            let kept: Vec<String> = fields
                .iter()
                .enumerate()
                .filter(|(k, _)| drop % 7 != *k as u8)
                .map(|(_, (name, v))| format!("\"{name}\": {v}"))
                .collect();
            format!("{{{}}}", kept.join(", "))
        }),
        1 => "[ -~]{0,40}",
        1 => Just(String::new()),
    ]
}

fn replay(events: &str) -> std::process::Output {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("replay.toml");
    std::fs::write(&config, CONFIG).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_ficl"))
        .args(["teacher", "replay", "--events", "-", "--config"])
        .arg(&config)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(events.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn fuzzed_event_files_replay_or_fail_cleanly(lines in proptest::collection::vec(line(), 0..12)) {
        let out = replay(&(lines.join("\n") + "\n"));
        let stderr = String::from_utf8_lossy(&out.stderr);
        prop_assert!(!stderr.contains("panicked"), "panic: {stderr}");
        prop_assert!(matches!(out.status.code(), Some(0) | Some(1)), "status {:?}: {stderr}", out.status);
        if !out.status.success() {
            prop_assert!(stderr.contains("line "), "the error names the line: {stderr}");
        }
        for l in String::from_utf8_lossy(&out.stdout).lines() {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            for key in ["q", "p", "costs"] {
                for x in v[key].as_array().unwrap() {
                    prop_assert!(x.as_f64().is_some_and(f64::is_finite), "{key} in {l}");
                }
            }
        }
    }
}
