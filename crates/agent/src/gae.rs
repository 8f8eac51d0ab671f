//! Generalised advantage estimation (Schulman et al. 2016) over one environment's segment.
//!
//! The reverse loop of CleanRL, with termination and truncation told apart (Pardo et al. 2018,
//! "Time limits in RL"): on termination the next state's value is 0; on truncation, and where
//! the segment was cut mid-episode, the value of the true next state is bootstrapped; and at
//! every episode end the λ-chain stops, since the next step belongs to another episode.

/// Advantages and returns (`advantages + values`) of one segment.
///
/// For step `t`: `rewards[t]`, `values[t] = V(s_t)`, `next_values[t] = V(s_{t+1})` of the same
/// episode (at a truncation or a cut, the value of the final observation; ignored when
/// `terminated[t]`), `episode_end[t]` = the episode ended or the segment was cut after `t`.
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    next_values: &[f32],
    terminated: &[bool],
    episode_end: &[bool],
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let n = rewards.len();
    let mut adv = vec![0.0f32; n];
    let mut last = 0.0f32;
    for t in (0..n).rev() {
        let next_non_terminal = if terminated[t] { 0.0 } else { 1.0 };
        let delta = rewards[t] + gamma * next_non_terminal * next_values[t] - values[t];
        let chain = if episode_end[t] { 0.0 } else { 1.0 };
        last = delta + gamma * lambda * chain * last;
        adv[t] = last;
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_with_a_termination_and_a_truncation_inside() {
        // Steps 0-1: episode A, terminated after step 1.
        // Steps 2-3: episode B, truncated after step 3; V(final obs) = 5.
        // Steps 4-5: episode C, cut after step 5 with V(next obs) = 2.
        let r = [1.0, 2.0, 0.0, 1.0, 1.0, 0.0];
        let v = [0.5, 1.0, 2.0, 3.0, 1.0, 1.5];
        let nv = [1.0, 99.0, 3.0, 5.0, 1.5, 2.0]; // 99: ignored (terminated)
        let term = [false, true, false, false, false, false];
        let end = [false, true, false, true, false, true];
        let (g, l) = (0.9f32, 0.5f32);
        let (adv, ret) = gae(&r, &v, &nv, &term, &end, g, l);
        // By hand:
        // δ1 = 2 - 1 = 1;                 A1 = 1
        // δ0 = 1 + 0.9·1 - 0.5 = 1.4;     A0 = 1.4 + 0.45·1 = 1.85
        // δ3 = 1 + 0.9·5 - 3 = 2.5;       A3 = 2.5
        // δ2 = 0 + 0.9·3 - 2 = 0.7;       A2 = 0.7 + 0.45·2.5 = 1.825
        // δ5 = 0 + 0.9·2 - 1.5 = 0.3;     A5 = 0.3
        // δ4 = 1 + 0.9·1.5 - 1 = 1.35;    A4 = 1.35 + 0.45·0.3 = 1.485
        let want = [1.85, 1.0, 1.825, 2.5, 1.485, 0.3];
        for (t, (a, w)) in adv.iter().zip(want).enumerate() {
            assert!((a - w).abs() < 1e-5, "A{t} = {a}, want {w}");
        }
        for t in 0..6 {
            assert!((ret[t] - (want[t] + v[t])).abs() < 1e-5);
        }
    }

    #[test]
    fn lambda_one_gives_discounted_monte_carlo_minus_value() {
        let (adv, ret) = gae(
            &[1.0, 1.0, 1.0],
            &[0.0; 3],
            &[0.0; 3],
            &[false, false, true],
            &[false, false, true],
            0.5,
            1.0,
        );
        assert_eq!(ret, vec![1.75, 1.5, 1.0]);
        assert_eq!(adv, ret);
    }
}
