//! Drone environments inside a `VecEnv`: thread-count independence and episode statistics.

use ficl_core::vec_env::VecEnv;
use ficl_core::{Task, TaskId};
use ficl_drone::{BlackCamera, Camera, DroneConfig, DroneEnv, ACTION_LEN, OBS_LEN};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn tasks() -> Vec<Task> {
    (0..6)
        .map(|id| Task {
            id: TaskId(id),
            difficulty: id % 3,
            fidelity: id / 3,
        })
        .collect()
}

/// A run with a shorter time limit so that many episodes end: returns everything observable.
fn run(threads: usize, camera: bool) -> (Vec<f32>, Vec<u8>, Vec<f32>, String) {
    let mut config = DroneConfig::default();
    config.episode.time_limit_factor = 0.5;
    let factory = |_i: usize| Box::new(BlackCamera::new(3, 4)) as Box<dyn Camera>;
    let n = 9;
    let envs = DroneEnv::many(&config, &tasks(), n, camera.then_some(&factory as _)).unwrap();
    let mut vec = VecEnv::new(envs, threads, 11).unwrap();
    vec.reset_all(TaskId(0)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut obs, mut images, mut rewards) = (Vec::new(), Vec::new(), Vec::new());
    let mut actions = vec![0.0f32; n * ACTION_LEN];
    for step in 0..400 {
        if step == 150 {
            vec.set_task(TaskId(4));
        }
        for a in actions.iter_mut() {
            *a = rng.random_range(-1.2..1.2);
        }
        vec.step(&actions).unwrap();
        obs.extend_from_slice(vec.vectors());
        images.extend_from_slice(vec.images());
        rewards.extend_from_slice(vec.rewards());
    }
    let episodes = format!("{:?}", vec.take_episodes());
    (obs, images, rewards, episodes)
}

#[test]
fn drone_vec_env_is_thread_count_independent() {
    let one = run(1, false);
    assert_eq!(one.0.len(), 400 * 9 * OBS_LEN);
    assert!(one.1.is_empty());
    assert_eq!(one, run(2, false));
    let with_camera = run(2, true);
    assert_eq!(with_camera.1.len(), 400 * 9 * 3 * 4 * 3);
    // The camera changes nothing else: same RNG draws, same physics.
    assert_eq!((&with_camera.0, &with_camera.2), (&one.0, &one.2));
    assert_eq!(with_camera.3, one.3);
}

#[test]
fn drone_episode_statistics_match_the_task() {
    let mut config = DroneConfig::default();
    config.episode.time_limit_factor = 0.5;
    let envs = DroneEnv::many(&config, &tasks(), 4, None).unwrap();
    let mut vec = VecEnv::new(envs, 2, 5).unwrap();
    vec.reset_all(TaskId(1)).unwrap();
    // Hover (no thrust): every episode truncates at Tmax = ceil(0.5·d0), d0 ∈ [105 − 5, √(110² + 30²)].
    let zeros = vec![0.0f32; 4 * ACTION_LEN];
    for _ in 0..300 {
        vec.step(&zeros).unwrap();
    }
    let eps = vec.take_episodes();
    assert!(eps.len() >= 4);
    for e in &eps {
        assert_eq!(e.task, TaskId(1));
        assert!(!e.goal_reached && !e.terminated);
        assert_eq!(e.length, e.time_limit);
        assert!((50..=58).contains(&e.time_limit), "{e:?}");
        assert_eq!(e.episode_return, 0.0);
    }
}
