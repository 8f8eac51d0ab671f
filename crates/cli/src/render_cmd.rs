//! `ficl render`: camera views of the drone scenario written to PNG, for figures and debugging.
//!
//! Without `--fidelity` it writes a gallery: every fidelity level of the render config side by side (LF1, LF2, HF shipped)
//! (left to right), the top row from the start pose, the bottom row from 15 m in front of the
//! worker facing it. With `--fidelity` it writes one view from `--pose`. The goal and forest come
//! from the episode that `--seed` samples for `--difficulty` (the goal can be overridden). PNG
//! encoding lives here because ficl-render does no IO.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use ficl_drone::{Camera, DroneConfig, EpisodeParams, ForestCamera, RenderConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Difficulty level whose goal distribution places the worker (near, mid, far).
    #[arg(long, default_value = "near")]
    difficulty: String,
    /// Episode seed: samples the goal and the forest.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Image side in pixels (each view is SIZE × SIZE).
    #[arg(long, default_value_t = 64)]
    size: usize,
    /// Output PNG path.
    #[arg(long)]
    out: PathBuf,
    /// Render one view at this fidelity level (LF1, LF2, HF) instead of the gallery.
    #[arg(long)]
    fidelity: Option<String>,
    /// Camera pose for the single view: X,Y,Z,PITCH,YAW (metres, radians).
    #[arg(long, value_parser = parse_floats::<5>, allow_hyphen_values = true)]
    pose: Option<[f32; 5]>,
    /// Override the sampled goal (worker position): X,Y,Z.
    #[arg(long, value_parser = parse_floats::<3>, allow_hyphen_values = true)]
    goal: Option<[f32; 3]>,
    /// TOML file with a [render] table (camera FOV, fidelity profiles, forest); defaults otherwise.
    #[arg(long)]
    config: Option<PathBuf>,
}

/// Parses `N` comma-separated finite floats.
fn parse_floats<const N: usize>(s: &str) -> Result<[f32; N], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(format!(
            "expected {N} comma-separated numbers, got {} in {s:?}",
            parts.len()
        ));
    }
    let mut out = [0.0f32; N];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f32>()
            .map_err(|e| format!("{p:?} is not a number: {e}"))?;
        if !o.is_finite() {
            return Err(format!("{p:?} is not finite"));
        }
    }
    Ok(out)
}

/// Reads the `[render]` table of a TOML file (other tables are ignored).
pub fn load_render_config(path: Option<&Path>) -> anyhow::Result<RenderConfig> {
    let Some(path) = path else {
        return Ok(RenderConfig::default());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("while reading {}", path.display()))?;
    let mut table: toml::Table =
        toml::from_str(&text).with_context(|| format!("while parsing {}", path.display()))?;
    let config: RenderConfig = match table.remove("render") {
        Some(v) => v
            .try_into()
            .with_context(|| format!("in the [render] table of {}", path.display()))?,
        None => RenderConfig::default(),
    };
    config
        .validate()
        .with_context(|| format!("in {}", path.display()))?;
    Ok(config)
}

/// Writes an RGB u8 image as PNG.
pub fn write_png(path: &Path, width: usize, height: usize, rgb: &[u8]) -> anyhow::Result<()> {
    let file = std::fs::File::create(path)
        .with_context(|| format!("while creating {}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .with_context(|| format!("while writing {}", path.display()))?;
    writer
        .write_image_data(rgb)
        .with_context(|| format!("while writing {}", path.display()))?;
    writer
        .finish()
        .with_context(|| format!("while writing {}", path.display()))?;
    Ok(())
}

pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    if args.size == 0 || args.size > 2048 {
        bail!("--size must be in 1..=2048 (got {})", args.size);
    }
    let render = load_render_config(args.config.as_deref())?;
    let drone = DroneConfig::default();
    let difficulty = drone.difficulty_index(&args.difficulty).with_context(|| {
        let names: Vec<&str> = drone.difficulties.iter().map(|d| d.name.as_str()).collect();
        format!(
            "unknown --difficulty {:?} (expected one of {})",
            args.difficulty,
            names.join(", ")
        )
    })?;
    let params = EpisodeParams::sample(
        &drone,
        difficulty,
        0,
        &mut ChaCha8Rng::seed_from_u64(args.seed),
    );
    let goal = args.goal.unwrap_or(params.goal.map(|g| g as f32));
    let n = args.size;

    if let Some(fidelity) = &args.fidelity {
        let mut camera = ForestCamera::new(&render, n, n, &[fidelity.as_str()])?;
        camera.reset(params.scene_seed, goal, 0)?;
        let [x, y, z, pitch, yaw] = args.pose.unwrap_or([0.0; 5]);
        let mut image = vec![0u8; n * n * 3];
        camera.render([x, y, z], pitch, yaw, &mut image);
        write_png(&args.out, n, n, &image)?;
        println!(
            "wrote {} ({fidelity}, {n}×{n}, goal {goal:?})",
            args.out.display()
        );
        return Ok(());
    }
    if args.pose.is_some() {
        bail!("--pose needs --fidelity (the gallery uses fixed poses)");
    }

    // Gallery: 3 columns (LF1, LF2, HF) × 2 rows (start pose; 15 m in front of the worker).
    let gap = 2;
    let names = render.level_names();
    let (cols, rows) = (names.len(), 2);
    let width = cols * n + (cols - 1) * gap;
    let height = rows * n + (rows - 1) * gap;
    let mut canvas = vec![255u8; width * height * 3];
    let mut camera = ForestCamera::new(&render, n, n, &names)?;
    let mut tile = vec![0u8; n * n * 3];
    let poses = [
        ([0.0, 0.0, 0.0], 0.0),
        ([goal[0] - 15.0, goal[1], goal[2]], 0.0),
    ];
    for col in 0..names.len() {
        camera.reset(params.scene_seed, goal, col)?;
        for (row, (position, yaw)) in poses.iter().enumerate() {
            camera.render(*position, 0.0, *yaw, &mut tile);
            let (x0, y0) = (col * (n + gap), row * (n + gap));
            for i in 0..n {
                let dst = ((y0 + i) * width + x0) * 3;
                canvas[dst..dst + n * 3].copy_from_slice(&tile[i * n * 3..(i + 1) * n * 3]);
            }
        }
    }
    write_png(&args.out, width, height, &canvas)?;
    println!(
        "wrote {} (columns LF1, LF2, HF; rows: start pose, 15 m in front of the worker; goal {goal:?})",
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_floats_checks_count_and_values() {
        assert_eq!(parse_floats::<3>("1, -2.5,3").unwrap(), [1.0, -2.5, 3.0]);
        assert!(parse_floats::<3>("1,2").unwrap_err().contains("expected 3"));
        assert!(parse_floats::<2>("1,x")
            .unwrap_err()
            .contains("not a number"));
        assert!(parse_floats::<1>("inf").unwrap_err().contains("not finite"));
    }
}
