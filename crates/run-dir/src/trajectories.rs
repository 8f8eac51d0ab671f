//! `trajectories.csv`: where the drone flew in a run's evaluation episodes, so the report (and
//! `ficl eval --video`) can draw the policy's behaviour from the run directory alone
//! (checkpoints are not committed).
//!
//! One row per episode and step: `episode, step, x, y, z` (the drone's true world position,
//! rounded to 1 cm; step 0 is the start). The step-0 row of each episode also carries the true
//! goal (`goal_*`) and the target the agent is told (`target_*` = goal + observation offset);
//! those columns are empty on the other rows.

use std::path::Path;

use anyhow::Result;

use crate::metrics::{read_derived, write_derived};

/// Evaluation episodes whose trajectories are kept (the first ones of the evaluation).
pub const TRAJECTORY_EPISODES: usize = 8;

/// One row of `trajectories.csv`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrajectoryRow {
    pub episode: u32,
    pub step: u32,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub goal_x: Option<f64>,
    pub goal_y: Option<f64>,
    pub goal_z: Option<f64>,
    pub target_x: Option<f64>,
    pub target_y: Option<f64>,
    pub target_z: Option<f64>,
}

/// Writes `trajectories.csv` (atomically).
pub fn write_trajectories(path: &Path, rows: &[TrajectoryRow]) -> Result<()> {
    write_derived(path, rows)
}

/// Reads `trajectories.csv`.
pub fn read_trajectories(path: &Path) -> Result<Vec<TrajectoryRow>> {
    read_derived(path)
}

/// One episode's path: its start row's goal and target, and its positions in step order.
pub struct EpisodePath {
    pub episode: u32,
    pub goal: [f64; 3],
    pub target: [f64; 3],
    pub points: Vec<[f64; 3]>,
}

/// The rows grouped into episodes (in episode order); an episode without a step-0 row is
/// dropped.
pub fn episode_paths(rows: &[TrajectoryRow]) -> Vec<EpisodePath> {
    let mut paths: Vec<EpisodePath> = Vec::new();
    let mut sorted: Vec<&TrajectoryRow> = rows.iter().collect();
    sorted.sort_by_key(|r| (r.episode, r.step));
    for r in sorted {
        if r.step == 0 {
            let (Some(gx), Some(gy), Some(gz), Some(tx), Some(ty), Some(tz)) = (
                r.goal_x, r.goal_y, r.goal_z, r.target_x, r.target_y, r.target_z,
            ) else {
                continue;
            };
            paths.push(EpisodePath {
                episode: r.episode,
                goal: [gx, gy, gz],
                target: [tx, ty, tz],
                points: vec![[r.x, r.y, r.z]],
            });
        } else if let Some(p) = paths.last_mut().filter(|p| p.episode == r.episode) {
            p.points.push([r.x, r.y, r.z]);
        }
    }
    paths
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(episode: u32, step: u32, x: f64, start: Option<(f64, f64)>) -> TrajectoryRow {
        TrajectoryRow {
            episode,
            step,
            x,
            y: 0.0,
            z: 0.0,
            goal_x: start.map(|s| s.0),
            goal_y: start.map(|_| 0.0),
            goal_z: start.map(|_| 0.0),
            target_x: start.map(|s| s.1),
            target_y: start.map(|_| 0.0),
            target_z: start.map(|_| 0.0),
        }
    }

    #[test]
    fn rows_group_into_paths_in_step_order_and_survive_the_file() {
        // Interleaved as two environments write them; episode 2 lost its start row.
        let rows = vec![
            row(0, 0, 0.0, Some((40.0, 44.0))),
            row(1, 0, 0.0, Some((30.0, 25.0))),
            row(1, 1, 2.0, None),
            row(0, 1, 1.0, None),
            row(0, 2, 3.0, None),
            row(2, 1, 5.0, None),
        ];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trajectories.csv");
        write_trajectories(&path, &rows).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("episode,step,x,y,z,goal_x,goal_y,goal_z,target_x,"));
        assert!(text.contains("\n1,1,2.0,0.0,0.0,,,,,,\n"), "{text}");
        let back = read_trajectories(&path).unwrap();
        assert_eq!(back, rows);
        let paths = episode_paths(&back);
        assert_eq!(paths.len(), 2);
        assert_eq!(paths[0].goal, [40.0, 0.0, 0.0]);
        assert_eq!(paths[0].target, [44.0, 0.0, 0.0]);
        let xs: Vec<f64> = paths[0].points.iter().map(|p| p[0]).collect();
        assert_eq!(xs, [0.0, 1.0, 3.0]);
        assert_eq!(paths[1].points.len(), 2);
    }
}
