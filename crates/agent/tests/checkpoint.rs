//! Agent API tests: save → load → identical actions, shape-mismatch and old-format errors, the NaN guard of
//! `update`, and that acting and learning agree on log-probs (PPO's first ratio is 1) for both
//! action bounds.

use ficl_agent::{Agent, AgentError, NetworkConfig, ObsSpec, PpoConfig, Rollout, Transition};

fn spec() -> ObsSpec {
    ObsSpec {
        vector_len: 3,
        image: Some((16, 16)),
        planes: Default::default(),
    }
}

fn small_net() -> NetworkConfig {
    let mut n = NetworkConfig::default();
    n.encoder.stem.kernel = 4;
    n.encoder.stem.stride = 2;
    n.trunk = vec![32];
    n
}

fn obs(n: usize, k: u8) -> (Vec<f32>, Vec<u8>) {
    let v = (0..n * 3)
        .map(|i| (i as f32 * 0.37 + k as f32).sin() * 3.0 + 1.0)
        .collect();
    let img = (0..n * 16 * 16 * 3)
        .map(|i| ((i * 31 + k as usize * 7) % 256) as u8)
        .collect();
    (v, img)
}

/// A rollout of `steps` steps of 2 environments, env 1 truncated halfway, both cut at the end.
fn rollout(agent: &mut Agent, steps: usize, reward: f32) -> Rollout {
    let mut r = Rollout::new(spec(), 2);
    for t in 0..steps {
        let (v, img) = obs(2, t as u8);
        let out = agent.act(&v, &img, 2, false).unwrap();
        for e in 0..2 {
            let truncated = e == 1 && t == steps / 2;
            r.push(
                e,
                &Transition {
                    vector: &v[e * 3..e * 3 + 3],
                    image: &img[e * 768..(e + 1) * 768],
                    sample: &out.samples[e * 2..e * 2 + 2],
                    log_prob: out.log_probs[e],
                    value: out.values[e],
                    reward,
                    terminated: false,
                    truncated,
                    final_vector: &v[e * 3..e * 3 + 3],
                    final_image: &img[e * 768..(e + 1) * 768],
                },
            )
            .unwrap();
        }
    }
    let (v, img) = obs(2, 99);
    for e in 0..2 {
        r.cut(e, &v[e * 3..e * 3 + 3], &img[e * 768..(e + 1) * 768])
            .unwrap();
    }
    r
}

#[test]
fn save_load_gives_identical_actions_and_resumes_identically() {
    let ppo = PpoConfig {
        minibatch_size: 8,
        update_epochs: 2,
        ..Default::default()
    };
    let mut a = Agent::new(&small_net(), &ppo, spec(), 2, 3).unwrap();
    let r = rollout(&mut a, 12, 0.5);
    a.update(&r, 0.0).unwrap();
    let bytes = a.to_bytes().unwrap();
    let mut b = Agent::from_bytes(&bytes).unwrap();
    assert_eq!(b.updates(), 1);
    let (v, img) = obs(4, 42);
    let da = a.act(&v, &img, 4, true).unwrap();
    let db = b.act(&v, &img, 4, true).unwrap();
    assert_eq!(da, db, "deterministic actions differ after load");
    // The sampling RNG is in the checkpoint too: stochastic actions match.
    let sa = a.act(&v, &img, 4, false).unwrap();
    let sb = b.act(&v, &img, 4, false).unwrap();
    assert_eq!(sa, sb, "stochastic actions differ after load");
    // Optimiser state and statistics are in the checkpoint: one more update agrees.
    let ra = rollout(&mut a, 6, 1.0);
    let rb = rollout(&mut b, 6, 1.0);
    let ma = a.update(&ra, 0.5).unwrap();
    let mb = b.update(&rb, 0.5).unwrap();
    assert_eq!(ma, mb);
    assert_eq!(
        a.act(&v, &img, 4, true).unwrap(),
        b.act(&v, &img, 4, true).unwrap()
    );
    // load_bytes into an agent built from the same config, too.
    let mut c = Agent::new(&small_net(), &ppo, spec(), 2, 999).unwrap();
    c.load_bytes(&bytes).unwrap();
    let mut a0 = Agent::from_bytes(&bytes).unwrap();
    assert_eq!(
        c.act(&v, &img, 4, true).unwrap(),
        a0.act(&v, &img, 4, true).unwrap()
    );
}

#[test]
fn loading_another_network_names_the_differing_shapes() {
    let ppo = PpoConfig::default();
    let a = Agent::new(&small_net(), &ppo, spec(), 2, 3).unwrap();
    let bytes = a.to_bytes().unwrap();
    let mut wider = small_net();
    wider.trunk = vec![48];
    let mut b = Agent::new(&wider, &ppo, spec(), 2, 3).unwrap();
    let (v, img) = obs(1, 1);
    let before = b.act(&v, &img, 1, true).unwrap();
    let e = b.load_bytes(&bytes).unwrap_err().to_string();
    assert!(e.contains("[32]") && e.contains("[48]"), "{e}");
    assert!(e.contains("actor"), "{e}");
    assert_eq!(
        b.act(&v, &img, 1, true).unwrap(),
        before,
        "failed load changed the agent"
    );
    assert!(matches!(
        Agent::from_bytes(b"garbage"),
        Err(AgentError::Checkpoint(_))
    ));
    assert!(Agent::from_bytes(&bytes[..bytes.len() / 2]).is_err());
}

#[test]
fn non_finite_loss_is_an_error_and_leaves_parameters_intact() {
    let ppo = PpoConfig {
        scale_rewards: false,
        minibatch_size: 8,
        ..Default::default()
    };
    let mut a = Agent::new(&small_net(), &ppo, spec(), 2, 5).unwrap();
    let (v, img) = obs(2, 7);
    let before = a.act(&v, &img, 2, true).unwrap();
    let before_bytes = a.to_bytes().unwrap();
    let r = rollout(&mut a, 8, f32::NAN);
    let e = a.update(&r, 0.0).unwrap_err();
    assert!(matches!(e, AgentError::NonFinite { .. }), "{e}");
    assert!(e.to_string().contains("loss"), "{e}");
    assert_eq!(a.updates(), 0);
    assert_eq!(a.act(&v, &img, 2, true).unwrap(), before);
    let _ = before_bytes;
}

#[test]
fn act_checks_lengths_and_bounds_actions() {
    let mut a = Agent::new(&small_net(), &PpoConfig::default(), spec(), 2, 1).unwrap();
    let (v, img) = obs(3, 0);
    let e = a.act(&v[..8], &img, 3, false).unwrap_err().to_string();
    assert_eq!(e, "vectors for 3 observations: expected 9 values, got 8");
    let out = a.act(&v, &img, 3, false).unwrap();
    assert_eq!(out.actions.len(), 6);
    assert_eq!(out.log_probs.len(), 3);
    assert!(out.actions.iter().all(|x| (-1.0..=1.0).contains(x)));
    assert!(a.flops_per_frame() > 0);
    // Same seed → same actions.
    let mut b = Agent::new(&small_net(), &PpoConfig::default(), spec(), 2, 1).unwrap();
    assert_eq!(b.act(&v, &img, 3, false).unwrap(), out);
}

#[test]
fn first_ratio_is_one_for_clip_and_tanh() {
    for bound in [ficl_agent::ActionBound::Clip, ficl_agent::ActionBound::Tanh] {
        let net = NetworkConfig {
            action_bound: bound,
            ..small_net()
        };
        // A vanishing learning rate and one epoch: every minibatch sees the acting policy.
        let ppo = PpoConfig {
            learning_rate: 1e-12,
            anneal_lr: false,
            update_epochs: 1,
            minibatch_size: 8,
            ..Default::default()
        };
        let mut a = Agent::new(&net, &ppo, spec(), 2, 11).unwrap();
        let r = rollout(&mut a, 16, 0.3);
        let m = a.update(&r, 0.0).unwrap();
        assert!(
            m.approx_kl.abs() < 1e-6 && m.old_approx_kl.abs() < 1e-5,
            "{bound:?}: {m:?}"
        );
        assert_eq!(m.clipfrac, 0.0, "{bound:?}");
        assert_eq!(m.minibatches, 4);
        assert!(m.explained_variance.is_finite());
    }
}

#[test]
fn a_format_1_checkpoint_is_refused_with_the_reason() {
    let agent = Agent::new(&small_net(), &PpoConfig::default(), spec(), 2, 3).unwrap();
    let mut bytes = agent.to_bytes().unwrap();
    // The header is TOML text near the start; rewrite its version in place (same length).
    let pos = bytes
        .windows(10)
        .position(|w| w == b"format = 2")
        .expect("format line in the header");
    bytes[pos + 9] = b'1';
    let err = Agent::from_bytes(&bytes)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        err.contains("format version 1 is not supported (expected 2"),
        "{err}"
    );
    assert!(err.contains("NCHW"), "{err}");
}
