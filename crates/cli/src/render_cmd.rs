//! `ficl render`: camera views of the drone scenario written to PNG, for figures and debugging.
//!
//! Without `--fidelity` it writes a gallery: every fidelity level of the render config side by side (LF1, LF2, HF shipped)
//! (left to right), the top row from the start pose, the bottom row from 15 m in front of the
//! worker facing it. With `--fidelity` it writes one view from `--pose`. The goal and forest come
//! from the episode that `--seed` samples for `--difficulty` (the goal can be overridden).
//! `--observations rgb,depth,segmentation` also writes the camera's depth and segmentation planes,
//! colour-mapped, beside the RGB image (`<out>-depth.png`, `<out>-segmentation.png`);
//! `--scenario seeing` draws a scenario preset's world with its camera. PNG
//! encoding and the colour maps live here because ficl-render does no IO.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use ficl_core::env::{ImagePlanes, ObsSpec};
use ficl_drone::scene::class;
use ficl_drone::{
    Camera, DroneConfig, EpisodeParams, ForestCamera, Observation, RenderConfig, DEPTH_FAR,
};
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
    /// A scenario preset by name (thesis, seeing): its [drone] places the worker, its [render]
    /// draws it (a --config's [render] is merged over it).
    #[arg(long)]
    scenario: Option<String>,
    /// Camera outputs to write, comma-separated (rgb, depth, segmentation): depth and
    /// segmentation go beside the RGB image, colour-mapped, as <out>-depth.png and
    /// <out>-segmentation.png.
    #[arg(long, value_delimiter = ',', default_value = "rgb")]
    observations: Vec<String>,
}

/// The planes `--observations` asks for.
fn planes(observations: &[String]) -> anyhow::Result<ImagePlanes> {
    let mut observations: Vec<Observation> = observations
        .iter()
        .map(|name| {
            toml::Value::String(name.trim().to_string())
                .try_into::<Observation>()
                .map_err(|_| {
                    anyhow::anyhow!(
                        "unknown --observations entry {name:?} (allowed: rgb, depth, segmentation)"
                    )
                })
        })
        .collect::<anyhow::Result<_>>()?;
    if !observations.contains(&Observation::Rgb) {
        observations.insert(0, Observation::Rgb);
    }
    let drone = DroneConfig {
        observations,
        ..DroneConfig::default()
    };
    drone
        .validate()
        .map_err(|e| anyhow::anyhow!("--observations: {e}"))?;
    Ok(drone.planes())
}

/// Depth (metres) as grey: near is bright, on a log scale to [`DEPTH_FAR`] (black, the sky).
pub fn depth_grey(depth: f32) -> [u8; 3] {
    let k = (1.0 + depth.clamp(0.0, DEPTH_FAR)).ln() / (1.0 + DEPTH_FAR).ln();
    let v = ((1.0 - k) * 255.0 + 0.5) as u8;
    [v, v, v]
}

/// A segmentation class as a colour of its own (magenta for a class not in the table).
pub fn class_colour(id: u8) -> [u8; 3] {
    match id {
        class::SKY => [150, 190, 235],
        class::GROUND => [140, 110, 70],
        class::TRUNK => [90, 50, 20],
        class::CANOPY => [40, 150, 50],
        class::WORKER => [230, 20, 20],
        class::SIGNAL_PANEL => [255, 160, 0],
        class::UNDERGROWTH => [170, 200, 60],
        _ => [255, 0, 255],
    }
}

/// One camera image (of `spec`'s layout) as up to three RGB tiles: the image, then the depth
/// and segmentation planes colour-mapped, those the camera writes.
fn tiles(spec: &ObsSpec, image: &[u8]) -> Vec<Vec<u8>> {
    let mut out = vec![image[..spec.rgb_len()].to_vec()];
    if let Some(r) = spec.depth_bytes() {
        out.push(
            image[r]
                .chunks_exact(4)
                .flat_map(|b| depth_grey(f32::from_le_bytes([b[0], b[1], b[2], b[3]])))
                .collect(),
        );
    }
    if let Some(r) = spec.segmentation_bytes() {
        out.push(image[r].iter().flat_map(|&c| class_colour(c)).collect());
    }
    out
}

/// `out` for the RGB image; `<stem>-depth.png` and `<stem>-segmentation.png` beside it.
fn plane_paths(out: &Path, planes: ImagePlanes) -> Vec<PathBuf> {
    let stem = out.with_extension("");
    let mut paths = vec![out.to_path_buf()];
    for (on, suffix) in [
        (planes.depth, "-depth.png"),
        (planes.segmentation, "-segmentation.png"),
    ] {
        if on {
            let mut p = stem.clone().into_os_string();
            p.push(suffix);
            paths.push(p.into());
        }
    }
    paths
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
    let (_, render) = load_scenario(None, path)?;
    Ok(render)
}

/// The drone and render configs of scenario preset `scenario` (defaults without one), with the
/// `[render]` table of the TOML file `path` merged over the render config.
pub fn load_scenario(
    scenario: Option<&str>,
    path: Option<&Path>,
) -> anyhow::Result<(DroneConfig, RenderConfig)> {
    let mut tables = match scenario {
        Some(name) => ficl_drone::presets::preset(name)
            .map_err(|e| anyhow::anyhow!("--scenario: {e}"))?
            .tables(),
        None => toml::Table::new(),
    };
    if let Some(path) = path {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("while reading {}", path.display()))?;
        let mut file: toml::Table =
            toml::from_str(&text).with_context(|| format!("while parsing {}", path.display()))?;
        if let Some(render) = file.remove("render") {
            let mut over = toml::Table::new();
            over.insert("render".into(), render);
            ficl_drone::presets::merge(&mut tables, over);
        }
    }
    let place = path.map_or_else(
        || format!("scenario {}", scenario.unwrap_or("defaults")),
        |p| p.display().to_string(),
    );
    let drone: DroneConfig = match tables.remove("drone") {
        Some(v) => v.try_into().context("in the scenario's [drone] table")?,
        None => DroneConfig::default(),
    };
    let render: RenderConfig = match tables.remove("render") {
        Some(v) => v
            .try_into()
            .with_context(|| format!("in the [render] table of {place}"))?,
        None => RenderConfig::default(),
    };
    render.validate().with_context(|| format!("in {place}"))?;
    Ok((drone, render))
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
    let (drone, render) = load_scenario(args.scenario.as_deref(), args.config.as_deref())?;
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
    let planes = planes(&args.observations)?;
    let spec = ObsSpec {
        vector_len: 0,
        image: Some((n, n)),
        planes,
    };
    let paths = plane_paths(&args.out, planes);

    if let Some(fidelity) = &args.fidelity {
        let mut camera =
            ForestCamera::new(&render, n, n, &[fidelity.as_str()])?.with_planes(planes);
        camera.reset(params.scene_seed, goal, 0)?;
        let [x, y, z, pitch, yaw] = args.pose.unwrap_or([0.0; 5]);
        let mut image = vec![0u8; spec.image_len()];
        camera.render([x, y, z], pitch, yaw, &mut image);
        for (path, tile) in paths.iter().zip(tiles(&spec, &image)) {
            write_png(path, n, n, &tile)?;
            println!(
                "wrote {} ({fidelity}, {n}×{n}, goal {goal:?})",
                path.display()
            );
        }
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
    let mut canvases = vec![vec![255u8; width * height * 3]; paths.len()];
    let mut camera = ForestCamera::new(&render, n, n, &names)?.with_planes(planes);
    let mut image = vec![0u8; spec.image_len()];
    let poses = [
        ([0.0, 0.0, 0.0], 0.0),
        ([goal[0] - 15.0, goal[1], goal[2]], 0.0),
    ];
    for col in 0..names.len() {
        camera.reset(params.scene_seed, goal, col)?;
        for (row, (position, yaw)) in poses.iter().enumerate() {
            camera.render(*position, 0.0, *yaw, &mut image);
            let (x0, y0) = (col * (n + gap), row * (n + gap));
            for (canvas, tile) in canvases.iter_mut().zip(tiles(&spec, &image)) {
                for i in 0..n {
                    let dst = ((y0 + i) * width + x0) * 3;
                    canvas[dst..dst + n * 3].copy_from_slice(&tile[i * n * 3..(i + 1) * n * 3]);
                }
            }
        }
    }
    for (path, canvas) in paths.iter().zip(&canvases) {
        write_png(path, width, height, canvas)?;
        println!(
            "wrote {} (columns LF1, LF2, HF; rows: start pose, 15 m in front of the worker; goal {goal:?})",
            path.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ficl_drone::SEGMENTATION_CLASSES;

    #[test]
    fn parse_floats_checks_count_and_values() {
        assert_eq!(parse_floats::<3>("1, -2.5,3").unwrap(), [1.0, -2.5, 3.0]);
        assert!(parse_floats::<3>("1,2").unwrap_err().contains("expected 3"));
        assert!(parse_floats::<2>("1,x")
            .unwrap_err()
            .contains("not a number"));
        assert!(parse_floats::<1>("inf").unwrap_err().contains("not finite"));
    }

    #[test]
    fn every_class_has_its_own_colour_and_depth_greys_darken_with_distance() {
        let colours: Vec<[u8; 3]> = SEGMENTATION_CLASSES
            .iter()
            .map(|&(id, _)| class_colour(id))
            .collect();
        for (i, c) in colours.iter().enumerate() {
            assert!(!colours[..i].contains(c), "class {i} shares a colour");
            assert_ne!(*c, class_colour(200));
        }
        assert_eq!(depth_grey(0.0), [255; 3]);
        assert_eq!(depth_grey(DEPTH_FAR), [0; 3]);
        let greys: Vec<u8> = [0.5, 2.0, 10.0, 50.0, 300.0]
            .iter()
            .map(|&d| depth_grey(d)[0])
            .collect();
        assert!(greys.windows(2).all(|w| w[0] > w[1]), "{greys:?}");
    }

    #[test]
    fn a_scenario_places_and_draws_the_world_and_a_config_s_render_table_goes_over_it() {
        let (drone, render) = load_scenario(Some("seeing"), None).unwrap();
        assert_eq!((render.fov_deg, render.mount_pitch_deg), (100.0, -30.0));
        assert_eq!(drone.episode.offset_range, 150.0);
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("r.toml");
        std::fs::write(
            &file,
            "[render]\nfov_deg = 80.0\n[drone]\ndecision_interval = 9\n",
        )
        .unwrap();
        let (drone, render) = load_scenario(Some("seeing"), Some(&file)).unwrap();
        assert_eq!((render.fov_deg, render.mount_pitch_deg), (80.0, -30.0));
        assert_eq!(
            drone.decision_interval, 4,
            "only [render] is read from --config"
        );
        assert_eq!(
            load_scenario(None, None).unwrap().1,
            RenderConfig::default()
        );
        let e = load_scenario(Some("x"), None).unwrap_err().to_string();
        assert!(e.contains("scenario must be one of thesis, seeing"), "{e}");
    }

    #[test]
    fn observations_name_the_planes_and_their_files() {
        let names = |s: &[&str]| s.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let p = planes(&names(&["rgb", "segmentation"])).unwrap();
        assert!(!p.depth && p.segmentation);
        let both = planes(&names(&["depth", "segmentation"])).unwrap();
        assert!(both.depth && both.segmentation);
        let e = planes(&names(&["rgb", "normals"])).unwrap_err().to_string();
        assert!(e.contains("normals") && e.contains("allowed"), "{e}");
        let paths = plane_paths(Path::new("out/view.png"), both);
        assert_eq!(
            paths,
            [
                PathBuf::from("out/view.png"),
                "out/view-depth.png".into(),
                "out/view-segmentation.png".into()
            ]
        );
    }
}
