//! Scripted references (docs/method.md §9.1): two policies that learn nothing and bound what a blind and
//! a perfectly seeing agent can do on each task.
//!
//! - [`BlindSearch`] reads the observation vector only (the drone relative to the *told* target,
//!   goal + offset, and its velocity and yaw). It flies to the told target at its start altitude
//!   (every goal lies at z = 0, where the drone starts), then searches the area where the goal
//!   can be in one of two patterns ([`Pattern`]): a square spiral around the told target with
//!   [`SearchConfig::spacing`] between legs out to [`SearchConfig::extent`] (the issue's
//!   policy), or parallel sweeps of the rectangle where the told target's ±offset box meets
//!   the task's goal box (`goal_mean ± goal_spread`, public in the task tables: what a student
//!   trained on the task also learns). It knows its task's difficulty, as a policy tuned per
//!   task does; its type has no way to see an image or the true goal.
//! - [`OracleDetector`] flies the same search, with its camera turned along its path, and from
//!   the first frame it receives with at least [`OracleDetector::min_pixels`] vest-coloured
//!   pixels ([`crate::vest`]) it flies straight to the *true* goal. So what the frame at that
//!   fidelity shows decides — trees, fog and draw distance included — and nothing else: until
//!   then its actions are the blind search's, bit for bit.
//!
//! Both steer with one velocity controller: a desired velocity towards the current waypoint,
//! slowed near it, and the thrust that reaches it in [`TRACK_TIME_S`] with drag compensated.
//! [`run_episode`] plays one episode of a [`DroneEnv`]. Statistics over episodes and the table
//! of every task are ficl-experiment's (`references`); this file knows the drone, not runs.

use ficl_core::env::{Env, EnvError};
use ficl_core::TaskId;
use rand::RngCore;

use crate::config::DroneConfig;
use crate::env::{DroneEnv, ACTION_LEN, OBS_LEN};
use crate::vest::vest_pixels;

/// Which area the search covers, and how.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Pattern {
    /// A square spiral around the told target, out to ±extent.
    #[default]
    Spiral,
    /// Parallel sweeps, `spacing` apart, of the rectangle where the told target's ±extent box
    /// meets the task's goal box, along its longer side.
    Sweep,
}

impl Pattern {
    pub fn name(self) -> &'static str {
        match self {
            Pattern::Spiral => "spiral",
            Pattern::Sweep => "sweep",
        }
    }
}

/// How the search flies: its pattern, geometry and speeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchConfig {
    /// Spiral (default) or sweep of the goal's possible area.
    pub pattern: Pattern,
    /// Distance between parallel legs of the spiral, m (default 14: below 2·ε_g = 16, so the
    /// goal radius of legs on either side overlaps).
    pub spacing: f64,
    /// The spiral covers |Δx|, |Δy| ≤ extent around the told target, m (default 34: the
    /// offsets' ±30 plus margin).
    pub extent: f64,
    /// Speed along the spiral, m/s (default 30; the terminal speed at full thrust is ≈ 39.5).
    pub speed: f64,
    /// Speed of the first leg, from the start to the told target, m/s (default 38).
    pub approach_speed: f64,
    /// The camera pitch the search holds, rad (> 0 looks up; default 0: level). Pitch only turns
    /// the camera, so it changes what the oracle sees and nothing of the flight: a search that
    /// looks down from above the canopy sees the ground ahead of it.
    pub camera_pitch: f64,
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self {
            pattern: Pattern::Spiral,
            spacing: 14.0,
            extent: 34.0,
            speed: 30.0,
            approach_speed: 38.0,
            camera_pitch: 0.0,
        }
    }
}

/// The controller reaches its desired velocity in about this long, s.
pub const TRACK_TIME_S: f64 = 0.15;
/// Braking deceleration the controller plans with near a waypoint, m/s² (full thrust gives
/// 30 m/s² plus drag: a margin for the other axes' share of the thrust).
const PLAN_DECEL: f64 = 18.0;
/// A waypoint of the spiral counts as passed within this distance, m (well inside ε_g = 8, so
/// cutting the corner loses no coverage).
const SWITCH_RADIUS: f64 = 3.0;
/// Yaw-rate gain, 1/s: the camera turns towards the direction of travel.
const YAW_GAIN: f64 = 6.0;
/// Pitch-rate gain, 1/s: the camera turns to the search's pitch.
const PITCH_GAIN: f64 = 6.0;

/// The spiral's waypoints relative to the told target (x, y), starting at the target itself:
/// legs of 1, 1, 2, 2, 3, … spacings turning left (+x, +y, −x, −y), each corner clipped to the
/// outermost ring ≤ `extent`, ending when a leg reaches past it; then the same points back in.
pub fn spiral(spacing: f64, extent: f64) -> Vec<[f64; 2]> {
    let rings = (extent / spacing).floor().max(0.0);
    let limit = rings * spacing;
    let mut points = vec![[0.0, 0.0]];
    let (mut x, mut y) = (0.0f64, 0.0f64);
    let dirs = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
    let mut leg = 1.0;
    let mut turn = 0;
    'outer: loop {
        for _ in 0..2 {
            let d = dirs[turn % 4];
            turn += 1;
            let (nx, ny) = (x + d[0] * leg * spacing, y + d[1] * leg * spacing);
            let clipped = [nx.clamp(-limit, limit), ny.clamp(-limit, limit)];
            let beyond = clipped != [nx, ny];
            if clipped != [x, y] {
                points.push(clipped);
            }
            (x, y) = (clipped[0], clipped[1]);
            if beyond || rings == 0.0 {
                break 'outer;
            }
        }
        leg += 1.0;
    }
    let back: Vec<[f64; 2]> = points.iter().rev().skip(1).copied().collect();
    points.extend(back);
    points
}

/// The sweep's waypoints over the rectangle `[x0, x1] × [y0, y1]` (told-target coordinates):
/// lines along its longer side, `spacing` apart at most and centred in it, flown alternately,
/// starting at the corner nearest `from`; then the same points back.
pub fn sweep(rect: [f64; 4], spacing: f64, from: [f64; 2]) -> Vec<[f64; 2]> {
    let [x0, x1, y0, y1] = rect;
    let along_y = (y1 - y0) >= (x1 - x0);
    // (across-range, along-range) in the rectangle's own axes.
    let (a0, a1, b0, b1) = if along_y {
        (x0, x1, y0, y1)
    } else {
        (y0, y1, x0, x1)
    };
    let lines = ((a1 - a0) / spacing).ceil().max(1.0) as usize;
    let step = (a1 - a0) / lines as f64;
    let f = if along_y { from } else { [from[1], from[0]] };
    let mut across: Vec<f64> = (0..lines).map(|i| a0 + (i as f64 + 0.5) * step).collect();
    if (f[0] - a0).abs() > (f[0] - a1).abs() {
        across.reverse();
    }
    let mut forward = (f[1] - b0).abs() <= (f[1] - b1).abs();
    let mut points = Vec::with_capacity(2 * lines);
    for a in across {
        let (s, e) = if forward { (b0, b1) } else { (b1, b0) };
        points.push([a, s]);
        points.push([a, e]);
        forward = !forward;
    }
    if !along_y {
        points = points.into_iter().map(|[a, b]| [b, a]).collect();
    }
    let back: Vec<[f64; 2]> = points.iter().rev().skip(1).copied().collect();
    points.extend(back);
    points
}

/// The velocity controller shared by both policies: constants of the drone it flies.
#[derive(Clone, Copy, Debug)]
struct Steer {
    /// λ_max / m, m/s² per unit of action.
    thrust_accel: f64,
    /// ½ρC_dA / m, 1/m.
    drag_accel: f64,
    /// r_max, rad/s.
    max_rate: f64,
}

impl Steer {
    fn new(config: &DroneConfig) -> Self {
        let d = &config.dynamics;
        Self {
            thrust_accel: d.max_thrust / d.mass,
            drag_accel: 0.5 * d.air_density * d.drag_coefficient * d.area / d.mass,
            max_rate: d.max_rate,
        }
    }

    /// The action flying from `pos` (velocity `vel`, yaw `yaw`) towards `target` at up to
    /// `speed`, slowing to arrive, with the camera turning along the desired velocity and from
    /// `pitch` to `pitch_target`.
    #[allow(clippy::too_many_arguments)]
    fn towards(
        &self,
        pos: [f64; 3],
        vel: [f64; 3],
        yaw: f64,
        target: [f64; 3],
        speed: f64,
        pitch: f64,
        pitch_target: f64,
    ) -> [f32; ACTION_LEN] {
        let d: [f64; 3] = std::array::from_fn(|i| target[i] - pos[i]);
        let dist = norm3(d);
        let v_max = speed.min((2.0 * PLAN_DECEL * dist).sqrt());
        let v_des: [f64; 3] = if dist > 1e-9 {
            d.map(|c| c / dist * v_max)
        } else {
            [0.0; 3]
        };
        let speed_now = norm3(vel);
        // World-frame acceleration: track v_des in TRACK_TIME_S, plus what drag takes away.
        let a: [f64; 3] = std::array::from_fn(|i| {
            (v_des[i] - vel[i]) / TRACK_TIME_S + self.drag_accel * speed_now * vel[i]
        });
        let u = a.map(|c| c / self.thrust_accel);
        // Thrust acts in the yaw-rotated frame: local = R(−q) · world.
        let (s, c) = yaw.sin_cos();
        let mut local = [c * u[0] + s * u[1], -s * u[0] + c * u[1], u[2]];
        let peak = local.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        local = local.map(|v| v / peak); // keep the direction when a component saturates
        let yaw_rate = if v_des[0].hypot(v_des[1]) > 1e-6 {
            let want = v_des[1].atan2(v_des[0]);
            (wrap(want - yaw) * YAW_GAIN / self.max_rate).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        // Exactly 0 at the target, so a level search (the default) never moves the gimbal.
        let pitch_rate = ((pitch_target - pitch) * PITCH_GAIN / self.max_rate).clamp(-1.0, 1.0);
        [
            local[0] as f32,
            local[1] as f32,
            local[2] as f32,
            pitch_rate as f32,
            yaw_rate as f32,
        ]
    }
}

/// The blind search: observation vector in, action out.
#[derive(Clone, Debug)]
pub struct BlindSearch {
    search: SearchConfig,
    steer: Steer,
    /// Goal boxes of the difficulty levels, world x/y: `[x0, x1, y0, y1]`.
    goal_boxes: Vec<[f64; 4]>,
    waypoints: Vec<[f64; 2]>,
    next: usize,
    /// The start altitude relative to the told target (the goal's altitude), m.
    z0: f64,
}

impl BlindSearch {
    pub fn new(config: &DroneConfig, search: SearchConfig) -> Self {
        let goal_boxes = config
            .difficulties
            .iter()
            .map(|d| {
                let (m, s) = (d.goal_mean, d.goal_spread);
                [m[0] - s[0], m[0] + s[0], m[1] - s[1], m[1] + s[1]]
            })
            .collect();
        Self {
            search,
            steer: Steer::new(config),
            goal_boxes,
            waypoints: spiral(search.spacing, search.extent),
            next: 0,
            z0: 0.0,
        }
    }

    /// A new episode of difficulty index `difficulty`, from its first observation vector.
    pub fn reset(&mut self, vector: &[f32], difficulty: usize) {
        self.next = 0;
        self.z0 = vector[2] as f64;
        if self.search.pattern == Pattern::Sweep {
            // The drone starts at the origin, so the told target is at −(first observation).
            let told = [-(vector[0] as f64), -(vector[1] as f64)];
            let e = self.search.extent;
            let g = self.goal_boxes[difficulty.min(self.goal_boxes.len() - 1)];
            // The goal box in told-target coordinates, cut to the ±extent box.
            let mut rect = [
                (g[0] - told[0]).max(-e),
                (g[1] - told[0]).min(e),
                (g[2] - told[1]).max(-e),
                (g[3] - told[1]).min(e),
            ];
            if rect[0] > rect[1] || rect[2] > rect[3] {
                // Disjoint (an extent below the offset range): search the goal box alone.
                rect = [
                    g[0] - told[0],
                    g[1] - told[0],
                    g[2] - told[1],
                    g[3] - told[1],
                ];
            }
            let from = [vector[0] as f64, vector[1] as f64];
            self.waypoints = sweep(rect, self.search.spacing, from);
        }
    }

    /// The action for observation `vector` (eq. 4.1: drone − told target, velocity, pitch, yaw).
    pub fn act(&mut self, vector: &[f32]) -> [f32; ACTION_LEN] {
        let pos = [vector[0] as f64, vector[1] as f64, vector[2] as f64];
        let vel = [vector[3] as f64, vector[4] as f64, vector[5] as f64];
        let yaw = vector[7] as f64;
        let n = self.waypoints.len();
        // Skip the waypoints already reached, at most one lap (a one-point search just hovers).
        for _ in 0..n {
            let w = self.waypoints[self.next % n];
            if (pos[0] - w[0]).hypot(pos[1] - w[1]) > SWITCH_RADIUS {
                break;
            }
            self.next += 1;
        }
        let w = self.waypoints[self.next % n];
        let speed = if self.next == 0 {
            self.search.approach_speed
        } else {
            self.search.speed
        };
        self.steer.towards(
            pos,
            vel,
            yaw,
            [w[0], w[1], self.z0],
            speed,
            vector[6] as f64,
            self.search.camera_pitch,
        )
    }
}

/// The oracle detector: the blind search until a frame shows the vest, then the true goal.
#[derive(Clone, Debug)]
pub struct OracleDetector {
    blind: BlindSearch,
    /// Vest pixels a frame must show to count as a detection (≥ 2 at 64 × 64: one pixel could be
    /// a single mixed edge sample).
    pub min_pixels: usize,
    /// True goal relative to the told target, m (the oracle's privilege once it has seen).
    goal_rel: [f64; 3],
    detected_at: Option<u32>,
    t: u32,
}

impl OracleDetector {
    pub fn new(config: &DroneConfig, search: SearchConfig, min_pixels: usize) -> Self {
        Self {
            blind: BlindSearch::new(config, search),
            min_pixels: min_pixels.max(1),
            goal_rel: [0.0; 3],
            detected_at: None,
            t: 0,
        }
    }

    /// A new episode: its first observation vector and the true goal relative to the told
    /// target (−offset), which it uses only after a detection.
    pub fn reset(&mut self, vector: &[f32], difficulty: usize, goal_rel: [f64; 3]) {
        self.blind.reset(vector, difficulty);
        self.goal_rel = goal_rel;
        self.detected_at = None;
        self.t = 0;
    }

    /// The step at which the current episode's frame first showed the vest (0: the first frame).
    pub fn detected_at(&self) -> Option<u32> {
        self.detected_at
    }

    /// The action for the observation (`vector`, the RGB frame `image` the agent receives).
    pub fn act(&mut self, vector: &[f32], image: &[u8]) -> [f32; ACTION_LEN] {
        if self.detected_at.is_none() && vest_pixels(image) >= self.min_pixels {
            self.detected_at = Some(self.t);
        }
        self.t += 1;
        if self.detected_at.is_none() {
            return self.blind.act(vector);
        }
        let pos = [vector[0] as f64, vector[1] as f64, vector[2] as f64];
        let vel = [vector[3] as f64, vector[4] as f64, vector[5] as f64];
        let b = &self.blind;
        b.steer.towards(
            pos,
            vel,
            vector[7] as f64,
            self.goal_rel,
            b.search.approach_speed,
            vector[6] as f64,
            b.search.camera_pitch,
        )
    }
}

/// Which scripted policy plays an episode.
#[derive(Clone, Debug)]
pub enum Scripted {
    Blind(BlindSearch),
    Oracle(OracleDetector),
}

/// How one scripted episode ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScriptedEpisode {
    pub episode_return: f64,
    pub length: u32,
    pub time_limit: u32,
    pub reached: bool,
    /// The oracle's first detection step, if any (always `None` for the blind search).
    pub detected_at: Option<u32>,
}

/// Why a scripted episode could not be played.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error("the oracle detector needs an environment with a camera (it is given none)")]
    NoCamera,
    #[error(transparent)]
    Env(#[from] EnvError),
}

/// Plays one episode of `task` on `env`, drawn from `rng`, with `policy`. The oracle needs an
/// environment with a camera; the blind search runs on any (a physics-only one draws the same
/// episodes for the same RNG, and renders nothing).
pub fn run_episode(
    env: &mut DroneEnv,
    task: TaskId,
    policy: &mut Scripted,
    rng: &mut dyn RngCore,
) -> Result<ScriptedEpisode, ReferenceError> {
    let image_len = env.obs_spec().image_len();
    if matches!(policy, Scripted::Oracle(_)) && image_len == 0 {
        return Err(ReferenceError::NoCamera);
    }
    let mut vector = [0.0f32; OBS_LEN];
    let mut image = vec![0u8; image_len];
    env.reset(task, rng, &mut vector, &mut image)?;
    let e = env.episode();
    match policy {
        Scripted::Blind(b) => b.reset(&vector, e.difficulty),
        Scripted::Oracle(o) => o.reset(&vector, e.difficulty, e.offset.map(|s| -s)),
    }
    let mut episode_return = 0.0;
    loop {
        let action = match policy {
            Scripted::Blind(b) => b.act(&vector),
            Scripted::Oracle(o) => o.act(&vector, &image),
        };
        let step = env.step(&action, &mut vector, &mut image)?;
        episode_return += step.reward as f64;
        if step.terminated || step.truncated {
            return Ok(ScriptedEpisode {
                episode_return,
                length: env.elapsed(),
                time_limit: env.physics_time_limit(),
                reached: step.terminated,
                detected_at: match policy {
                    Scripted::Blind(_) => None,
                    Scripted::Oracle(o) => o.detected_at(),
                },
            });
        }
    }
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// An angle wrapped to (−π, π].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI {
        r - t
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forest_camera::RenderConfig;
    use crate::scenario::{full_curriculum, Scenario};
    use crate::scene::Worker;
    use ficl_core::Task;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_spiral_is_the_documented_square_spiral() {
        let s = 14.0;
        let want: Vec<[f64; 2]> = vec![
            [0.0, 0.0],
            [s, 0.0],
            [s, s],
            [-s, s],
            [-s, -s],
            [2.0 * s, -s],
            [2.0 * s, 2.0 * s],
            [-2.0 * s, 2.0 * s],
            [-2.0 * s, -2.0 * s],
            [2.0 * s, -2.0 * s],
        ];
        let got = spiral(14.0, 34.0);
        assert_eq!(&got[..want.len()], &want[..]);
        // Then back in, ending where it started.
        assert_eq!(got.len(), 2 * want.len() - 1);
        assert_eq!(got.last(), Some(&[0.0, 0.0]));
        assert_eq!(spiral(14.0, 5.0), vec![[0.0, 0.0]]);
    }

    /// Distance from `p` to the segment a–b.
    fn to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
    }

    #[test]
    fn the_default_spiral_passes_within_the_goal_radius_of_every_possible_goal() {
        // Goals lie within ±30 m (the offset range) of the told target on x and y.
        let config = DroneConfig::default();
        let pts = spiral(
            SearchConfig::default().spacing,
            SearchConfig::default().extent,
        );
        let r = config.episode.offset_range;
        let mut worst = 0.0f64;
        for i in 0..=60 {
            for j in 0..=60 {
                let p = [-r + i as f64, -r + j as f64];
                let d = pts
                    .windows(2)
                    .map(|w| to_segment(p, w[0], w[1]))
                    .fold(f64::INFINITY, f64::min);
                worst = worst.max(d);
            }
        }
        // Half the spacing (7 m) between parallel legs, but a square spiral's inner ring ends
        // a leg short of the outer one: at (20, 20) the nearest path is the 28 m ring, 8 m
        // away — exactly ε_g, so every possible goal is just within reach of the path.
        assert!((worst - 8.0).abs() < 1e-9, "{worst}");
        assert!(worst <= config.reward.goal_radius + 1e-9);
    }

    #[test]
    fn the_sweep_covers_its_rectangle_from_the_nearest_corner() {
        // 10 × 60 m: one line along y at x = 5, entered from the end nearer the drone.
        let pts = sweep([0.0, 10.0, -30.0, 30.0], 14.0, [-200.0, -5.0]);
        assert_eq!(&pts[..2], &[[5.0, -30.0], [5.0, 30.0]]);
        // 40 × 20 m with 12 m spacing: lines along x at y = 5, 15 (ceil(20 / 12) = 2 lines).
        let pts = sweep([0.0, 40.0, 0.0, 20.0], 12.0, [50.0, 30.0]);
        assert_eq!(
            &pts[..4],
            &[[40.0, 15.0], [0.0, 15.0], [0.0, 5.0], [40.0, 5.0]]
        );
        assert_eq!(pts.len(), 7, "and back");
        for i in 0..=40 {
            for j in 0..=20 {
                let p = [i as f64, j as f64];
                let d = pts
                    .windows(2)
                    .map(|w| to_segment(p, w[0], w[1]))
                    .fold(f64::INFINITY, f64::min);
                assert!(d <= 5.0 + 1e-9, "{p:?}: {d}");
            }
        }
    }

    fn far_task(config: &DroneConfig) -> Vec<Task> {
        let far = config.difficulty_index("far").unwrap();
        vec![Task {
            id: TaskId(0),
            difficulty: far,
            fidelity: 0,
        }]
    }

    #[test]
    fn the_blind_search_reaches_the_far_goal_in_most_episodes() {
        let config = DroneConfig::default();
        let mut env = DroneEnv::new(&config, &far_task(&config)).unwrap();
        let mut reached = 0;
        let mut lengths = 0;
        let n = 60;
        for k in 0..n {
            let mut policy = Scripted::Blind(BlindSearch::new(&config, SearchConfig::default()));
            let mut rng = ChaCha8Rng::seed_from_u64(1000 + k);
            let e = run_episode(&mut env, TaskId(0), &mut policy, &mut rng).unwrap();
            assert_eq!(e.detected_at, None);
            reached += e.reached as u32;
            lengths += e.length;
        }
        assert!(
            reached >= 57,
            "blind search reached {reached} of {n} far goals"
        );
        // It searches: longer than a straight flight (~235 m at 38 m/s ≈ 190 steps), within Tmax.
        let mean = lengths as f64 / n as f64;
        assert!(mean > 200.0 && mean < 1504.0, "{mean}");
        // Without a spiral (extent 0: fly to the told target and hover) most episodes fail.
        let mut straight = 0;
        for k in 0..n {
            let search = SearchConfig {
                extent: 0.0,
                ..SearchConfig::default()
            };
            let mut policy = Scripted::Blind(BlindSearch::new(&config, search));
            let mut rng = ChaCha8Rng::seed_from_u64(1000 + k);
            straight += run_episode(&mut env, TaskId(0), &mut policy, &mut rng)
                .unwrap()
                .reached as u32;
        }
        assert!(
            straight < reached / 2,
            "{straight} of {n} without the spiral"
        );
    }

    /// A pitched search turns only its camera: the drone flies the level search's path step for
    /// step, and the camera settles on the pitch it was told.
    #[test]
    fn a_pitched_search_flies_the_level_path_with_its_camera_at_the_pitch() {
        let config = DroneConfig::default();
        let far = far_task(&config);
        let (mut level_env, mut pitched_env) = (
            DroneEnv::new(&config, &far).unwrap(),
            DroneEnv::new(&config, &far).unwrap(),
        );
        let pitch = -0.5;
        let mut level = BlindSearch::new(&config, SearchConfig::default());
        let mut pitched = BlindSearch::new(
            &config,
            SearchConfig {
                camera_pitch: pitch,
                ..SearchConfig::default()
            },
        );
        let (mut a, mut b) = ([0.0f32; OBS_LEN], [0.0f32; OBS_LEN]);
        level_env
            .reset(
                TaskId(0),
                &mut ChaCha8Rng::seed_from_u64(5),
                &mut a,
                &mut [],
            )
            .unwrap();
        pitched_env
            .reset(
                TaskId(0),
                &mut ChaCha8Rng::seed_from_u64(5),
                &mut b,
                &mut [],
            )
            .unwrap();
        let d = level_env.episode().difficulty;
        level.reset(&a, d);
        pitched.reset(&b, d);
        for t in 0.. {
            let (x, y) = (level.act(&a), pitched.act(&b));
            assert_eq!(x[3], 0.0, "a level search never moves the gimbal");
            let sa = level_env.step(&x, &mut a, &mut []).unwrap();
            let sb = pitched_env.step(&y, &mut b, &mut []).unwrap();
            for i in (0..OBS_LEN).filter(|&i| i != 6) {
                assert_eq!(a[i], b[i], "step {t}: observation {i} differs");
            }
            assert_eq!(a[6], 0.0);
            if t >= 100 {
                assert!(
                    (b[6] as f64 - pitch).abs() < 1e-3,
                    "step {t}: pitch {}",
                    b[6]
                );
            }
            assert_eq!((sa.terminated, sa.truncated), (sb.terminated, sb.truncated));
            if sa.terminated || sa.truncated {
                assert!(t > 100, "the far search ended after {t} steps");
                break;
            }
        }
    }

    /// The near tasks at every fidelity, with a camera, the worker drawn or removed.
    fn near_envs(worker: Worker) -> (DroneConfig, Vec<(TaskId, DroneEnv)>) {
        let mut config = DroneConfig::default();
        (config.image.height, config.image.width) = (64, 64);
        let render = RenderConfig::default();
        let curriculum = full_curriculum(&config, &render).unwrap();
        let scenario = Scenario::new(&config, &render, &curriculum)
            .unwrap()
            .with_worker(worker);
        let near = config.difficulty_index("near").unwrap();
        let envs = scenario
            .tasks()
            .iter()
            .filter(|t| t.difficulty == near)
            .map(|t| (t.id, scenario.envs(1).unwrap().remove(0)))
            .collect();
        (config, envs)
    }

    #[test]
    fn the_oracle_flies_the_blind_search_until_a_frame_shows_the_vest() {
        let (config, mut envs) = near_envs(Worker::Drawn);
        let search = SearchConfig::default();
        let min_pixels = 2;
        let mut detections = 0;
        for (task, env) in envs.iter_mut() {
            for k in 0..4u64 {
                let mut rng = ChaCha8Rng::seed_from_u64(77 + k);
                let mut vector = [0.0f32; OBS_LEN];
                let mut image = vec![0u8; env.obs_spec().image_len()];
                env.reset(*task, &mut rng, &mut vector, &mut image).unwrap();
                let mut oracle = OracleDetector::new(&config, search, min_pixels);
                let d = env.episode().difficulty;
                oracle.reset(&vector, d, env.episode().offset.map(|s| -s));
                let mut shadow = BlindSearch::new(&config, search);
                shadow.reset(&vector, d);
                let mut t = 0u32;
                loop {
                    let visible = vest_pixels(&image) >= min_pixels;
                    let seen_before = oracle.detected_at().is_some();
                    let a = oracle.act(&vector, &image);
                    let b = shadow.act(&vector);
                    if seen_before || visible {
                        // Detected on exactly the first frame with enough vest pixels.
                        let at = oracle.detected_at().expect("a visible vest is a detection");
                        assert!(at <= t);
                        if !seen_before {
                            assert_eq!(at, t);
                            detections += 1;
                        }
                    } else {
                        assert_eq!(oracle.detected_at(), None);
                        assert_eq!(
                            a, b,
                            "step {t}: the oracle left the search without a vest pixel"
                        );
                    }
                    let step = env.step(&a, &mut vector, &mut image).unwrap();
                    t += 1;
                    if step.terminated || step.truncated {
                        break;
                    }
                }
            }
        }
        assert!(detections > 0, "no episode showed the vest");
    }

    #[test]
    fn without_the_worker_the_oracle_never_turns_and_plays_the_blind_search() {
        let (config, mut envs) = near_envs(Worker::Removed);
        let mut blind_env = DroneEnv::new(
            &config,
            &envs
                .iter()
                .map(|(id, e)| Task {
                    id: *id,
                    difficulty: e.task_levels(*id).unwrap().0,
                    fidelity: e.task_levels(*id).unwrap().1,
                })
                .collect::<Vec<_>>(),
        )
        .unwrap();
        for (task, env) in envs.iter_mut() {
            for k in 0..3u64 {
                let search = SearchConfig::default();
                let mut oracle = Scripted::Oracle(OracleDetector::new(&config, search, 2));
                let mut blind = Scripted::Blind(BlindSearch::new(&config, search));
                let o = run_episode(env, *task, &mut oracle, &mut ChaCha8Rng::seed_from_u64(k))
                    .unwrap();
                let b = run_episode(
                    &mut blind_env,
                    *task,
                    &mut blind,
                    &mut ChaCha8Rng::seed_from_u64(k),
                )
                .unwrap();
                assert_eq!(o.detected_at, None);
                assert_eq!(
                    (o.episode_return, o.length, o.reached),
                    (b.episode_return, b.length, b.reached)
                );
            }
        }
        // And the oracle refuses an environment without a camera.
        let mut oracle = Scripted::Oracle(OracleDetector::new(&config, SearchConfig::default(), 2));
        let e = run_episode(
            &mut blind_env,
            envs[0].0,
            &mut oracle,
            &mut ChaCha8Rng::seed_from_u64(0),
        );
        assert!(matches!(e, Err(ReferenceError::NoCamera)));
    }
}
