//! What machine produced a result: host name, core count, CPU model — stamped on every figure.
//!
//! Read from `/proc` and `/etc` on Linux; elsewhere the fields fall back to `unknown`. docs/method.md §5:
//! costs compare only on equal hardware, so every report says which hardware it is.

use serde::{Deserialize, Serialize};

/// A short description of the machine.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Machine {
    pub hostname: String,
    /// Logical cores available to this process.
    pub cores: usize,
    pub cpu_model: String,
}

impl Machine {
    /// The machine this process runs on.
    pub fn current() -> Machine {
        let hostname = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .or_else(|_| std::fs::read_to_string("/etc/hostname"))
            .map(|s| s.trim().to_string())
            .unwrap_or_else(|_| "unknown".into());
        let cores = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1);
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|text| cpu_model(&text))
            .unwrap_or_else(|| "unknown CPU".into());
        Machine {
            hostname,
            cores,
            cpu_model,
        }
    }

    /// `host (2 cores, AMD EPYC 7B13)`.
    pub fn describe(&self) -> String {
        format!(
            "{} ({} cores, {})",
            self.hostname, self.cores, self.cpu_model
        )
    }
}

fn cpu_model(cpuinfo: &str) -> Option<String> {
    cpuinfo
        .lines()
        .find(|l| {
            l.starts_with("model name") || l.starts_with("Model") || l.starts_with("cpu model")
        })
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.trim().to_string())
        .filter(|s| !s.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_model_name() {
        let text = "processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 7B13\n";
        assert_eq!(cpu_model(text).as_deref(), Some("AMD EPYC 7B13"));
        assert_eq!(cpu_model("processor: 0\n"), None);
        let m = Machine {
            hostname: "h".into(),
            cores: 2,
            cpu_model: "X".into(),
        };
        assert_eq!(m.describe(), "h (2 cores, X)");
    }
}
