//! Property-based fuzzing of what a run reads: run and compare configs (random TOML,
//! and the committed configs with one field set to an odd value), the CSV files `ficl report`
//! and resume read, and checkpoint bytes (truncated, bit-flipped, random). Each input must give
//! a result or an error, never a panic: proptest fails a case that panics and shrinks it.
//!
//! Tests only (`#[cfg(test)]`). The case counts are fixed here so the figures in the note are
//! the counts that ran; a case that once broke something stays below as a plain test.

use std::path::{Path, PathBuf};

use ficl_run_dir::metrics::{
    read_evals, read_generalisation, read_iterations, read_teacher, read_vision,
};
use proptest::prelude::*;

use crate::config::load::{load_compare, load_experiment};
use crate::run::checkpoint::{self, RunnerState};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

/// Every leaf of a TOML tree as `a.b.c` (array elements are leaves as a whole).
fn leaf_paths(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
    for (k, v) in t {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => leaf_paths(&path, sub, out),
            _ => out.push(path),
        }
    }
}

/// The leaves of the resolved `configs/ficl.toml`.
fn ficl_leaves() -> Vec<String> {
    let cfg = load_experiment(&configs().join("ficl.toml"), &[]).unwrap();
    let tree: toml::Table = toml::from_str(&toml::to_string(&cfg).unwrap()).unwrap();
    let mut out = Vec::new();
    leaf_paths("", &tree, &mut out);
    out
}

/// Odd values for a field: wrong types, zero, negative, huge, tiny, NaN, infinities, empty.
fn odd_value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("9223372036854775807".to_string()),
        Just("-9223372036854775808".to_string()),
        Just("1e308".to_string()),
        Just("5e-324".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("-0.0".to_string()),
        Just("true".to_string()),
        Just("\"\"".to_string()),
        Just("\"x\"".to_string()),
        Just("[]".to_string()),
        Just("[0]".to_string()),
        Just("[-1, 1e308]".to_string()),
        Just("{}".to_string()),
        Just("{ a = 1 }".to_string()),
        any::<i64>().prop_map(|x| x.to_string()),
        any::<f64>().prop_map(|x| format!("{x:?}")),
        "[a-z_]{0,8}".prop_map(|s| format!("\"{s}\"")),
    ]
}

/// A random TOML document over the config's own section and key names, so that some of it
/// reaches deep into the deserialisers.
fn random_toml() -> impl Strategy<Value = String> {
    let section = prop_oneof![
        Just("run"),
        Just("run.budget"),
        Just("ppo"),
        Just("network"),
        Just("network.encoder"),
        Just("teacher"),
        Just("curriculum"),
        Just("drone"),
        Just("drone.image"),
        Just("render"),
        Just("compare"),
        Just("override.run"),
        Just("bogus"),
    ];
    let key = prop_oneof![
        Just("base"),
        Just("method"),
        Just("seed"),
        Just("iterations"),
        Just("num_envs"),
        Just("schedule"),
        Just("learning_rate"),
        Just("minibatch_size"),
        Just("trunk"),
        Just("difficulties"),
        Just("fidelities"),
        Just("temperature"),
        Just("alpha"),
        Just("height"),
        Just("width"),
        Just("methods"),
        Just("seeds"),
        Just("name"),
        Just("fixed_cost"),
        Just("cost_regime"),
        Just("eval_every"),
    ];
    proptest::collection::vec(
        (section, proptest::collection::vec((key, odd_value()), 0..6)),
        0..6,
    )
    .prop_map(|sections| {
        let mut text = String::new();
        let mut seen = std::collections::BTreeSet::new();
        for (name, kvs) in sections {
            if !seen.insert(name) {
                continue;
            }
            text.push_str(&format!("[{name}]\n"));
            let mut keys = std::collections::BTreeSet::new();
            for (k, v) in kvs {
                if keys.insert(k) {
                    text.push_str(&format!("{k} = {v}\n"));
                }
            }
        }
        text
    })
}

/// A valid CSV file of each kind the readers take, from the committed v1 fixture run.
fn fixture_csvs() -> Vec<(&'static str, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/v1-run");
    ["iterations.csv", "teacher.csv", "eval.csv"]
        .iter()
        .map(|f| (*f, std::fs::read(dir.join(f)).unwrap()))
        .collect()
}

/// Every reader on `bytes`; only panics matter.
fn read_all(bytes: &[u8]) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.csv");
    std::fs::write(&p, bytes).unwrap();
    let _ = read_iterations(&p);
    let _ = read_teacher(&p);
    let _ = read_evals(&p);
    let _ = read_generalisation(&p);
    let _ = read_vision(&p);
}

fn a_checkpoint() -> Vec<u8> {
    let state = RunnerState {
        iteration: 3,
        cum_steps: 100,
        rng_word_pos: "12".into(),
        best_return: Some((1.5, 2)),
        last_eval: Some(2),
        ..RunnerState::default()
    };
    checkpoint::encode(&state, &[7u8; 64])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn random_toml_run_and_compare_configs_never_panic(text in random_toml()) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.toml");
        std::fs::write(&p, &text).unwrap();
        let _ = load_experiment(&p, &[]);
        let _ = load_compare(&p, &[]);
    }

    #[test]
    fn random_text_as_a_config_never_panics(text in "\\PC{0,200}") {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.toml");
        std::fs::write(&p, &text).unwrap();
        let _ = load_experiment(&p, &[]);
        let _ = load_compare(&p, &[]);
    }

    #[test]
    fn a_valid_config_with_one_field_mutated_loads_or_says_why(
        k in any::<prop::sample::Index>(),
        value in odd_value(),
    ) {
        let leaves = ficl_leaves();
        let key = &leaves[k.index(leaves.len())];
        let set = format!("{key}={value}");
        match load_experiment(&configs().join("ficl.toml"), std::slice::from_ref(&set)) {
            Ok(cfg) => {
                // What loads also builds what needs no drone: curriculum and teacher.
                if let Ok(curriculum) = ficl_core::curriculum::Curriculum::from_config(&cfg.curriculum) {
                    let _ = ficl_core::teacher::build_teacher(&cfg.teacher, &curriculum);
                }
            }
            Err(e) => {
                let msg = format!("{e:#}");
                prop_assert!(!msg.is_empty());
            }
        }
        let _ = load_compare(&configs().join("smoke.toml"), std::slice::from_ref(&set));
    }

    #[test]
    fn csv_readers_never_panic_on_random_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        read_all(&bytes);
    }

    #[test]
    fn csv_readers_never_panic_on_damaged_files(
        which in 0usize..3,
        at in any::<prop::sample::Index>(),
        byte in any::<u8>(),
        how in 0usize..3,
    ) {
        let (_, mut bytes) = fixture_csvs().swap_remove(which);
        let i = at.index(bytes.len());
        match how {
            0 => bytes[i] = byte,
            1 => bytes.truncate(i),
            _ => bytes.insert(i, byte),
        }
        read_all(&bytes);
    }

    #[test]
    fn a_truncated_or_bit_flipped_checkpoint_is_an_error(
        cut in any::<prop::sample::Index>(),
        flips in proptest::collection::vec(any::<prop::sample::Index>(), 1..4),
    ) {
        let bytes = a_checkpoint();
        let n = cut.index(bytes.len());
        prop_assert!(checkpoint::decode(&bytes[..n]).is_err());
        let mut flipped = bytes.clone();
        for f in &flips {
            let bit = f.index(bytes.len() * 8);
            flipped[bit / 8] ^= 1 << (bit % 8);
        }
        if flipped != bytes {
            prop_assert!(checkpoint::decode(&flipped).is_err());
        }
    }

    #[test]
    fn random_bytes_as_a_checkpoint_never_panic(
        tail in proptest::collection::vec(any::<u8>(), 0..200),
        version in 0u32..4,
    ) {
        // With the magic and a plausible version, so the parser gets past its first check.
        let mut bytes = b"FICLCKPT".to_vec();
        bytes.extend_from_slice(&version.to_le_bytes());
        bytes.extend_from_slice(&tail);
        let _ = checkpoint::decode(&bytes);
        let _ = checkpoint::decode(&tail);
    }
}
