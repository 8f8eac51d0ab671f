//! The speed figure each leg of a run starts with (`legs.csv`, the run directory's
//! `ficl_run_dir::legs`): GFLOP/s of a 512³ f32 matrix product on one thread, the same product
//! the student's update is made of.

use ficl_run_dir::legs::Leg;

/// Edge of the square matrices the speed figure multiplies (a few milliseconds a product).
const SGEMM_SIZE: usize = 512;
/// Products timed (the median is kept), after one warm-up.
const SGEMM_REPS: usize = 5;

/// Starts a leg: its clock and the machine's speed figure (NaN when it cannot be measured).
pub fn begin_leg() -> Leg {
    let gflops =
        ficl_agent::bench::sgemm_gflops(SGEMM_SIZE, SGEMM_REPS, 1, ficl_agent::ComputeDevice::Cpu)
            .unwrap_or(f64::NAN);
    Leg::begin(gflops)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_leg_begun_here_records_a_positive_speed_figure() {
        let dir = tempfile::tempdir().unwrap();
        begin_leg().end(dir.path(), "interrupted", 1).unwrap();
        let rows = ficl_run_dir::legs::read_legs(dir.path()).unwrap();
        assert_eq!(rows.len(), 1);
        assert!(rows[0].sgemm_gflops_1t > 0.0, "{:?}", rows[0]);
    }
}
