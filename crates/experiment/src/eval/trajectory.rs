//! Recording where the drone flew in an evaluation's first episodes, as the rows of
//! `trajectories.csv` (the row type and its reader are the run directory's:
//! `ficl_run_dir::trajectories`).

use ficl_core::vec_env::VecEnv;
use ficl_drone::DroneEnv;
use ficl_run_dir::trajectories::TrajectoryRow;

/// Collects the rows of the first `keep` episodes of an evaluation, as its watcher
/// ([`crate::run::rollout::evaluate_watched`]).
pub struct TrajectoryRecorder {
    keep: usize,
    pub rows: Vec<TrajectoryRow>,
}

/// Metres rounded to 1 cm (prints as at most two decimals).
fn cm(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

impl TrajectoryRecorder {
    pub fn new(keep: usize) -> TrajectoryRecorder {
        TrajectoryRecorder {
            keep,
            rows: Vec::new(),
        }
    }

    /// The watcher: a row for every kept environment that moved (all of them after a reset).
    pub fn watch(&mut self, round: usize, vec: &VecEnv<DroneEnv>, moved: &[bool]) {
        let n = vec.len();
        for (i, env) in vec.envs().enumerate() {
            let episode = round * n + i;
            if episode >= self.keep || !moved[i] {
                continue;
            }
            let step = env.elapsed();
            let p = env.state().position;
            let params = env.episode();
            let at_start = |v: f64| (step == 0).then_some(cm(v));
            self.rows.push(TrajectoryRow {
                episode: episode as u32,
                step,
                x: cm(p[0]),
                y: cm(p[1]),
                z: cm(p[2]),
                goal_x: at_start(params.goal[0]),
                goal_y: at_start(params.goal[1]),
                goal_z: at_start(params.goal[2]),
                target_x: at_start(params.goal[0] + params.offset[0]),
                target_y: at_start(params.goal[1] + params.offset[1]),
                target_z: at_start(params.goal[2] + params.offset[2]),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_round_to_centimetres() {
        assert_eq!(cm(12.3449), 12.34);
        assert_eq!(cm(-0.005), -0.01);
        assert_eq!(format!("{}", cm(40.123456)), "40.12");
    }
}
