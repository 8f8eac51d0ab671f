//! Snapshots of every shipped config's resolved tree: what `ficl train` would write into a run
//! directory's `config.toml` for each file under `configs/` (run configs as they are, compare
//! configs once per method with their overrides). A change to a base file, an override or a
//! struct default shows here as a diff of every config it moves, and fails until the snapshots
//! are rewritten on purpose: `FICL_BLESS=1 cargo test --release -p ficl-experiment --test
//! config_snapshots` (say why in the commit).
//!
//! Files that are only bases of others (`base.toml`, `paper/base.toml`) are covered through the
//! configs built on them; the teacher lab's configs (`configs/teacher/`) are not run configs and
//! are loaded by the `ficl teacher` tests (crates/cli/tests/teacher.rs).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use ficl_experiment::campaign::compare::{plan, CompareOptions};
use ficl_experiment::config::load::{load_compare, load_experiment, load_tree};

fn configs_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn snapshots_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/configs")
}

fn toml_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            toml_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "toml") {
            out.push(p);
        }
    }
}

/// Files named as `base` by another config (they may be partial).
fn bases(files: &[PathBuf]) -> BTreeSet<PathBuf> {
    let mut found = BTreeSet::new();
    for f in files {
        let doc: toml::Table = toml::from_str(&std::fs::read_to_string(f).unwrap()).unwrap();
        let names: Vec<String> = match doc.get("base") {
            Some(toml::Value::String(s)) => vec![s.clone()],
            Some(toml::Value::Array(a)) => a
                .iter()
                .filter_map(|v| v.as_str().map(String::from))
                .collect(),
            _ => Vec::new(),
        };
        for n in names {
            found.insert(f.parent().unwrap().join(n).canonicalize().unwrap());
        }
    }
    found
}

/// (snapshot path relative to the snapshots root, resolved text) for every shipped config.
fn resolved_snapshots() -> Vec<(PathBuf, String)> {
    let root = configs_root();
    let mut files = Vec::new();
    toml_files(&root, &mut files);
    let bases = bases(&files);
    let mut out = Vec::new();
    for file in &files {
        let rel = file.strip_prefix(&root).unwrap().to_path_buf();
        if rel.starts_with("teacher") {
            continue;
        }
        let tree = load_tree(file).unwrap();
        if tree.contains_key("compare") {
            let setup = load_compare(file, &[]).unwrap_or_else(|e| panic!("{rel:?}: {e:#}"));
            // Planned as `ficl compare` would: what needs the methods' labels (the primary
            // analysis' reference) is checked there.
            let options = CompareOptions {
                out: std::env::temp_dir(),
                ..Default::default()
            };
            plan(file, &options).unwrap_or_else(|e| panic!("{rel:?}: {e:#}"));
            for (_, cfg) in &setup.methods {
                let name = format!("{}.methods/{}.toml", rel.display(), cfg.run.method);
                out.push((PathBuf::from(name), cfg.resolved_toml().unwrap()));
            }
        } else {
            match load_experiment(file, &[]) {
                Ok(cfg) => out.push((rel, cfg.resolved_toml().unwrap())),
                // configs/scenario/ holds environment fragments: bases of configs, and the
                // layers ficl_drone::presets compiles into the scenario presets.
                Err(e) => assert!(
                    bases.contains(&file.canonicalize().unwrap()) || rel.starts_with("scenario"),
                    "{rel:?} is neither a run config, a compare config nor a base of one: {e:#}"
                ),
            }
        }
    }
    out
}

#[test]
fn every_shipped_config_resolves_to_its_snapshot() {
    let snapshots = resolved_snapshots();
    let root = snapshots_root();
    if std::env::var_os("FICL_BLESS").is_some() {
        let _ = std::fs::remove_dir_all(&root);
        for (rel, text) in &snapshots {
            let p = root.join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
    }
    let mut stale = Vec::new();
    toml_files(&root, &mut stale);
    let expected: BTreeSet<PathBuf> = snapshots.iter().map(|(r, _)| root.join(r)).collect();
    for s in &stale {
        assert!(
            expected.contains(s),
            "{} has no config any more (FICL_BLESS=1 rewrites the snapshots)",
            s.display()
        );
    }
    for (rel, text) in &snapshots {
        let want = std::fs::read_to_string(root.join(rel)).unwrap_or_else(|_| {
            panic!(
                "no snapshot {} (FICL_BLESS=1 writes it)",
                root.join(rel).display()
            )
        });
        assert_eq!(
            text,
            &want,
            "the resolved config moved from tests/golden/configs/{} (FICL_BLESS=1 rewrites it)",
            rel.display()
        );
    }
}

#[test]
fn snapshots_cover_the_main_job_and_the_campaign() {
    let names: BTreeSet<String> = resolved_snapshots()
        .into_iter()
        .map(|(r, _)| r.display().to_string())
        .collect();
    for n in [
        "ficl.toml",
        "paper/ficl.toml",
        "compare.toml.methods/hf-noncl.toml",
        "campaign.toml.methods/ficl-improved-thesis.toml",
        "smoke.toml.methods/ficl.toml",
    ] {
        assert!(names.contains(n), "{n} missing from {names:?}");
    }
}
