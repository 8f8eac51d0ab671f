//! Checkpoints as bytes: parameters, optimiser state, normaliser statistics and the RNG.
//!
//! Only ficl-experiment and the cli touch the filesystem (ARCHITECTURE.md), so the agent round-trips
//! through `Vec<u8>`; the caller writes it atomically (temp file + rename). Layout: the magic
//! `FICLAGT1`, then length-prefixed sections — a TOML header (format version, observation and
//! action shapes, update count, the `[network]` and `[ppo]` tables), the parameter shape table
//! (`path [dims]` lines), burn's burnpack bytes for the module and for the optimiser, and the
//! statistics and RNG state as little-endian numbers.
//!
//! [`Agent::from_bytes`] rebuilds an agent from the header alone; [`Agent::load_bytes`] loads
//! into an existing agent and, when the networks differ, says which parameter shapes do.

use burn::module::{Module, ModuleVisitor, Param};
use burn::prelude::*;
use burn::store::ModuleRecord;
use burn::tensor::Bytes;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use ficl_core::env::ObsSpec;

use crate::agent::Agent;
use crate::config::{NetworkConfig, PpoConfig};
use crate::error::AgentError;
use crate::normalize::{RewardScaler, RunningMeanStd};

const MAGIC: &[u8; 8] = b"FICLAGT1";
/// 1: NCHW `Conv2d` weights `[c_out, c_in, k, k]`. 2: `ConvNhwc` weights `[k·k·c_in, c_out]` and
/// the encoder's NHWC flatten order: a format-1 network cannot be loaded into the new layers.
const FORMAT: u32 = 2;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    format: u32,
    vector_len: usize,
    image: Option<[usize; 2]>,
    action_dim: usize,
    updates: u64,
    network: NetworkConfig,
    ppo: PpoConfig,
}

/// `path [dims]` of every float parameter, in visiting order.
struct Shapes {
    path: Vec<String>,
    out: Vec<(String, Vec<usize>)>,
}

impl ModuleVisitor for Shapes {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.out
            .push((self.path.join("."), param.val().dims().to_vec()));
    }
}

fn shapes<M: Module>(m: &M) -> Vec<(String, Vec<usize>)> {
    let mut v = Shapes {
        path: Vec::new(),
        out: Vec::new(),
    };
    m.visit(&mut v);
    v.out
}

fn shapes_text(s: &[(String, Vec<usize>)]) -> String {
    s.iter().map(|(p, d)| format!("{p} {d:?}\n")).collect()
}

fn parse_shapes(text: &str) -> Vec<(String, String)> {
    text.lines()
        .filter_map(|l| {
            l.split_once(' ')
                .map(|(p, d)| (p.to_string(), d.to_string()))
        })
        .collect()
}

/// The differences between a checkpoint's shape table and a network's, one per line.
fn shape_diff(saved: &[(String, String)], here: &[(String, Vec<usize>)]) -> Vec<String> {
    let here: Vec<(String, String)> = here
        .iter()
        .map(|(p, d)| (p.clone(), format!("{d:?}")))
        .collect();
    let mut diffs = Vec::new();
    for (p, d) in saved {
        match here.iter().find(|(q, _)| q == p) {
            None => diffs.push(format!("{p}: checkpoint {d}, absent from this network")),
            Some((_, e)) if e != d => diffs.push(format!("{p}: checkpoint {d}, this network {e}")),
            _ => {}
        }
    }
    for (p, e) in &here {
        if !saved.iter().any(|(q, _)| q == p) {
            diffs.push(format!("{p}: absent from the checkpoint, this network {e}"));
        }
    }
    diffs
}

fn put_section(out: &mut Vec<u8>, bytes: &[u8]) {
    out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    out.extend_from_slice(bytes);
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], AgentError> {
        if self.bytes.len() - self.pos < n {
            return Err(AgentError::Checkpoint(format!(
                "truncated while reading {what}"
            )));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u64(&mut self, what: &str) -> Result<u64, AgentError> {
        let b = self.take(8, what)?;
        Ok(u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
    }
    fn section(&mut self, what: &str) -> Result<&'a [u8], AgentError> {
        let n = self.u64(what)? as usize;
        self.take(n, what)
    }
    fn f64s(&mut self, what: &str) -> Result<Vec<f64>, AgentError> {
        let n = self.u64(what)? as usize;
        let b = self.take(n.saturating_mul(8), what)?;
        Ok(b.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
            .collect())
    }
}

fn put_f64s(out: &mut Vec<u8>, xs: &[f64]) {
    out.extend_from_slice(&(xs.len() as u64).to_le_bytes());
    xs.iter()
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
}

fn record_err(what: &str) -> impl Fn(burn::store::RecordError) -> AgentError + '_ {
    move |e| AgentError::Checkpoint(format!("{what}: {e}"))
}

impl Agent {
    /// Serialise everything needed to resume training: configs, parameters, optimiser state,
    /// normaliser statistics and the sampling RNG.
    pub fn to_bytes(&self) -> Result<Vec<u8>, AgentError> {
        let header = Header {
            format: FORMAT,
            vector_len: self.spec.vector_len,
            image: self.spec.image.map(|(h, w)| [h, w]),
            action_dim: self.action_dim,
            updates: self.updates,
            network: self.network.clone(),
            ppo: self.ppo.clone(),
        };
        let header =
            toml::to_string(&header).map_err(|e| AgentError::Checkpoint(format!("header: {e}")))?;
        let model = self
            .model
            .clone()
            .into_record()
            .into_bytes()
            .map_err(record_err("parameters"))?;
        let optim = self
            .optim
            .into_bytes()
            .map_err(record_err("optimiser state"))?;
        let mut stats = Vec::new();
        put_f64s(&mut stats, &self.obs_rms.mean);
        put_f64s(&mut stats, &self.obs_rms.var);
        put_f64s(&mut stats, &[self.obs_rms.count]);
        let rs = &self.reward_scaler;
        put_f64s(
            &mut stats,
            &[rs.stats.mean[0], rs.stats.var[0], rs.stats.count],
        );
        put_f64s(&mut stats, &rs.returns);
        stats.extend_from_slice(&self.rng.get_seed());
        stats.extend_from_slice(&self.rng.get_stream().to_le_bytes());
        stats.extend_from_slice(&self.rng.get_word_pos().to_le_bytes());

        let mut out = MAGIC.to_vec();
        put_section(&mut out, header.as_bytes());
        put_section(&mut out, shapes_text(&shapes(&self.model)).as_bytes());
        put_section(&mut out, &model);
        put_section(&mut out, &optim);
        put_section(&mut out, &stats);
        Ok(out)
    }

    /// Rebuild an agent (on the CPU) from [`Agent::to_bytes`] output alone.
    pub fn from_bytes(bytes: &[u8]) -> Result<Agent, AgentError> {
        let (header, _) = split(bytes)?;
        let spec = ObsSpec {
            vector_len: header.vector_len,
            image: header.image.map(|[h, w]| (h, w)),
            planes: Default::default(),
        };
        let mut agent = Agent::new(&header.network, &header.ppo, spec, header.action_dim, 0)?;
        agent.load_bytes(bytes)?;
        Ok(agent)
    }

    /// Load a checkpoint into this agent, which must have the same network; otherwise the error
    /// lists every parameter whose shape differs. The agent keeps its own `[ppo]` table (the
    /// caller's run config). On error the agent is unchanged.
    pub fn load_bytes(&mut self, bytes: &[u8]) -> Result<(), AgentError> {
        let (header, mut r) = split(bytes)?;
        let saved_shapes = parse_shapes(&String::from_utf8_lossy(r.section("shape table")?));
        let here = shapes(&self.model);
        let spec = ObsSpec {
            vector_len: header.vector_len,
            image: header.image.map(|[h, w]| (h, w)),
            planes: Default::default(),
        };
        let diffs = shape_diff(&saved_shapes, &here);
        if !diffs.is_empty() || spec != self.spec || header.action_dim != self.action_dim {
            let mut msg = String::from("the checkpoint's network does not match this agent's:");
            if spec != self.spec || header.action_dim != self.action_dim {
                msg.push_str(&format!(
                    "\n  observation/actions: checkpoint {:?} with {} actions, this agent {:?} with {}",
                    spec, header.action_dim, self.spec, self.action_dim
                ));
            }
            for d in diffs {
                msg.push_str("\n  ");
                msg.push_str(&d);
            }
            return Err(AgentError::Checkpoint(msg));
        }
        if header.network != self.network {
            return Err(AgentError::Checkpoint(format!(
                "the checkpoint's [network] table differs from this agent's with the same shapes \
                 (checkpoint: {:?}; this agent: {:?})",
                header.network, self.network
            )));
        }
        let model_bytes = r.section("parameters")?;
        let optim_bytes = r.section("optimiser state")?;
        let mut s = Reader {
            bytes: r.section("statistics")?,
            pos: 0,
        };
        let mean = s.f64s("observation mean")?;
        let var = s.f64s("observation variance")?;
        let count = s.f64s("observation count")?;
        let rew = s.f64s("reward statistics")?;
        let returns = s.f64s("reward returns")?;
        let seed: [u8; 32] = s.take(32, "rng seed")?.try_into().unwrap_or([0; 32]);
        let stream = s.u64("rng stream")?;
        let word_pos =
            u128::from_le_bytes(s.take(16, "rng position")?.try_into().unwrap_or([0; 16]));
        if mean.len() != self.spec.vector_len
            || var.len() != mean.len()
            || count.len() != 1
            || rew.len() != 3
        {
            return Err(AgentError::Checkpoint(
                "statistics section has the wrong sizes".into(),
            ));
        }

        let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(model_bytes.to_vec()))
            .map_err(record_err("parameters"))?;
        let model = self
            .model
            .clone()
            .try_load_record(record)
            .map_err(record_err("parameters"))?;
        let optim = crate::adam::adam(header.ppo.adam_eps)
            .from_bytes(Bytes::from_bytes_vec(optim_bytes.to_vec()))
            .map_err(record_err("optimiser state"))?;

        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(stream);
        rng.set_word_pos(word_pos);
        self.model = model;
        self.optim = optim;
        self.obs_rms = RunningMeanStd {
            mean,
            var,
            count: count[0],
        };
        self.reward_scaler = RewardScaler {
            stats: RunningMeanStd {
                mean: vec![rew[0]],
                var: vec![rew[1]],
                count: rew[2],
            },
            returns,
        };
        self.rng = rng;
        self.updates = header.updates;
        self.refresh_inference();
        Ok(())
    }
}

/// Check the magic, parse the header; the reader is left at the shape table.
fn split(bytes: &[u8]) -> Result<(Header, Reader<'_>), AgentError> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(AgentError::Checkpoint(
            "not a ficl-agent checkpoint (bad magic)".into(),
        ));
    }
    let mut r = Reader {
        bytes,
        pos: MAGIC.len(),
    };
    let text = std::str::from_utf8(r.section("header")?)
        .map_err(|_| AgentError::Checkpoint("header is not UTF-8".into()))?;
    let header: Header =
        toml::from_str(text).map_err(|e| AgentError::Checkpoint(format!("header: {e}")))?;
    if header.format != FORMAT {
        return Err(AgentError::Checkpoint(format!(
            "format version {} is not supported (expected {FORMAT}{})",
            header.format,
            if header.format == 1 {
                "; version 1 stored NCHW convolution weights, which this build's \
                 channels-last layers cannot use: retrain, or use a build before the change"
            } else {
                ""
            }
        )));
    }
    Ok((header, r))
}
