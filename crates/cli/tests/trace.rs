//! `ficl trace`: golden output for hand-checked steps, stopping rules and error messages.

use std::path::PathBuf;
use std::process::{Command, Output};

fn actions_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ficl-trace-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn trace(args: &[&str], actions: &PathBuf) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ficl"))
        .arg("trace")
        .args(args)
        .arg("--actions")
        .arg(actions)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

const HEADER: &str = "t,x,y,z,vx,vy,vz,pitch,yaw,reward,distance,terminated,truncated";

#[test]
fn golden_first_steps() {
    let a = actions_file("golden.csv", "1,0,0,0,0\n1,0,0,0,0\n\n0,0,0,1,-1\n");
    let o = trace(
        &[
            "--difficulty",
            "near",
            "--seed",
            "7",
            "--goal",
            "45,0,0",
            "--offset",
            "0,0,0",
        ],
        &a,
    );
    // Hand-checked (Δt = 1/30, λ/m = 30, drag k = ½·1.204·0.8·0.04 = 0.019264):
    // t=1: v = 30·Δt = 1, x = 1/30, d = 45 − 1/30, r = 1e-4·(1/30).
    // t=2: v = 1 + (30 − k·1²)/30 = 1.99935786…, x = 1/30 + v/30.
    // t=3: no thrust: v = 1.99935786 − k·v²/30; pitch = (π/2)/30, yaw = −(π/2)/30.
    let expected = format!(
        "{HEADER}\n\
         1,0.03333333333333333,0,0,1,0,0,0,0,0.0000033333333,44.96666666666667,0,0\n\
         2,0.09997859555555555,0,0,1.9993578666666667,0,0,0,0,0.000006664526,44.900021404444445,0,0\n\
         3,0.16653829496920322,0,0,1.9967909824094303,0,0,0.05235987755982988,-0.05235987755982988,0.00000665597,44.8334617050308,0,0\n"
    );
    assert_eq!(stdout(&o), expected);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("d0 = 45; Tmax = 288"), "{err}");
}

fn rows(out: &str) -> Vec<Vec<f64>> {
    let mut lines = out.lines();
    assert_eq!(lines.next(), Some(HEADER));
    lines
        .map(|l| l.split(',').map(|f| f.parse().unwrap()).collect())
        .collect()
}

#[test]
fn stops_at_the_goal() {
    let a = actions_file("thrust.csv", &"1,0,0,0,0\n".repeat(200));
    let out = stdout(&trace(&["--difficulty", "near", "--goal", "20,0,0"], &a));
    let rows = rows(&out);
    assert!(rows.len() < 200);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], (i + 1) as f64, "t counts from 1");
        let last = i + 1 == rows.len();
        assert_eq!(r[10] <= 8.0, last, "distance ≤ 8 exactly at the end");
        assert_eq!(r[11], if last { 1.0 } else { 0.0 });
        assert_eq!(r[12], 0.0);
    }
    // Return telescopes: Σr = 1e-4·(20 − d_T) + 0.1.
    let total: f64 = rows.iter().map(|r| r[9]).sum();
    let d_t = rows.last().unwrap()[10];
    assert!(
        (total - (1e-4 * (20.0 - d_t) + 0.1)).abs() < 1e-7,
        "{total}"
    );
}

#[test]
fn stops_at_tmax() {
    // d0 = 10 → Tmax = ceil(6.4·10) = 64; hovering never reaches the goal.
    let a = actions_file("hover.csv", &"0,0,0,0,0\n".repeat(100));
    let out = stdout(&trace(&["--difficulty", "near", "--goal", "10,0,0"], &a));
    let rows = rows(&out);
    assert_eq!(rows.len(), 64);
    assert!(rows[..63].iter().all(|r| r[12] == 0.0));
    assert_eq!((rows[63][11], rows[63][12]), (0.0, 1.0));
}

#[test]
fn sampled_episode_is_reproducible_and_in_range() {
    let a = actions_file("two.csv", "0.3,0.2,0.1,0,0\n0.3,0.2,0.1,0,0\n");
    let one = trace(&["--difficulty", "far", "--seed", "3"], &a);
    let two = trace(&["--difficulty", "far", "--seed", "3"], &a);
    assert_eq!(stdout(&one), stdout(&two));
    assert_eq!(one.stderr, two.stderr);
    let other = trace(&["--difficulty", "far", "--seed", "4"], &a);
    assert_ne!(one.stderr, other.stderr);
    // stderr: "goal = x,y,z; offset = …; d0 = …; Tmax = …"
    let err = String::from_utf8(one.stderr).unwrap();
    let goal: Vec<f64> = err["goal = ".len()..err.find(';').unwrap()]
        .split(',')
        .map(|f| f.parse().unwrap())
        .collect();
    assert!((goal[0] - 235.0).abs() <= 5.0 && goal[1].abs() <= 45.0 && goal[2] == 0.0);
}

#[test]
fn errors_name_the_problem() {
    let a = actions_file("nan.csv", "0,0,0,0,0\n0,0,NaN,0,0\n");
    let o = trace(&["--difficulty", "near"], &a);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("nan.csv line 2: action component 2 is not finite (got NaN)"),
        "{err}"
    );
    let a = actions_file("short.csv", "0,0,0\n");
    let err = String::from_utf8(trace(&["--difficulty", "near"], &a).stderr).unwrap();
    assert!(
        err.contains("short.csv line 1: expected 5 comma-separated numbers, got 3"),
        "{err}"
    );
    let err = String::from_utf8(trace(&["--difficulty", "nope"], &a).stderr).unwrap();
    assert!(
        err.contains("unknown difficulty \"nope\" (known: near, mid, far)"),
        "{err}"
    );
}
