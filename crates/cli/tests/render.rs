//! Integration tests of `ficl render` and `ficl bench render`: PNG shape and content, the single
//! view, determinism, and argument errors.

use std::path::Path;
use std::process::Command;

fn ficl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ficl"))
        .args(args)
        .output()
        .expect("run ficl")
}

fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ficl-render-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn gallery_has_three_columns_two_rows_and_shows_the_vest_close_up() {
    let dir = temp_dir("gallery");
    let render_to = |out: &Path| {
        let o = ficl(&[
            "render",
            "--difficulty",
            "near",
            "--seed",
            "3",
            "--size",
            "64",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let out = dir.join("gallery.png");
    render_to(&out);
    let (w, h, rgb) = read_png(&out);
    // 3 tiles of 64 with 2-pixel gaps; 2 rows.
    assert_eq!((w, h), (3 * 64 + 2 * 2, 2 * 64 + 2));
    // The bottom row (15 m in front of the worker) holds red vest pixels in every column.
    for col in 0..3usize {
        let x0 = col * 66;
        let red = (66..130usize)
            .flat_map(|y| (x0..x0 + 64).map(move |x| (y, x)))
            .filter(|&(y, x)| {
                let p = &rgb[(y * w as usize + x) * 3..][..3];
                p[0] >= 80 && 2 * p[0] as u32 > 5 * p[1] as u32 && 2 * p[0] as u32 > 5 * p[2] as u32
            })
            .count();
        assert!(red > 0, "no vest pixels in column {col}");
    }
    // Same arguments, same bytes.
    let again = dir.join("again.png");
    render_to(&again);
    assert_eq!(read_png(&out).2, read_png(&again).2);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn single_view_uses_pose_goal_and_fidelity() {
    let dir = temp_dir("single");
    let out = dir.join("v.png");
    let args = |yaw: &str| {
        vec![
            "render".to_string(),
            "--fidelity".into(),
            "HF".into(),
            "--pose".into(),
            format!("30,0,0,0,{yaw}"),
            "--goal".into(),
            "45,0,0".into(),
            "--seed".into(),
            "3".into(),
            "--size".into(),
            "32".into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ]
    };
    let run = |yaw: &str| {
        let a = args(yaw);
        let o = ficl(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (w, h, rgb) = read_png(&out);
        assert_eq!((w, h), (32, 32));
        rgb.chunks(3)
            .filter(|p| p[0] >= 80 && 2 * p[0] as u32 > 5 * p[1] as u32)
            .count()
    };
    assert!(run("0") > 0, "facing the worker from 15 m shows the vest");
    assert_eq!(run("3.14159"), 0, "facing away shows no vest");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_arguments_are_reported() {
    let o = ficl(&["render", "--fidelity", "LF9", "--out", "/nonexistent/x.png"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("fidelity must name a level (render.levels has LF1, LF2, HF), got \"LF9\""));
    let o = ficl(&["render", "--difficulty", "hardest", "--out", "x.png"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown --difficulty"));
    let o = ficl(&[
        "render",
        "--fidelity",
        "HF",
        "--pose",
        "1,2,3",
        "--out",
        "x.png",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("expected 5 comma-separated numbers"));
}

#[test]
fn bench_render_reports_every_level() {
    let o = ficl(&["bench", "render", "--size", "16", "--frames", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for level in ["LF1", "LF2", "HF"] {
        let line = text
            .lines()
            .find(|l| l.starts_with(level))
            .unwrap_or_else(|| panic!("no {level} line in {text}"));
        let ms: f64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert!(ms > 0.0);
    }
}
