//! What machine a benchmark ran on, so that its figures are never quoted without it.

use serde::Serialize;

/// The machine, as the operating system describes it.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    /// CPU model name.
    pub cpu: String,
    /// Logical cores available to this process.
    pub cores: usize,
    /// Operating system and architecture.
    pub os: String,
    /// Whether this binary was built with optimisations.
    pub release_build: bool,
}

impl Machine {
    /// Reads the description of this machine.
    pub fn this() -> Self {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|info| {
                info.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|s| s.trim().to_string())
            })
            .unwrap_or_else(|| "unknown CPU".into());
        Self {
            cpu,
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            os: format!("{} {}", std::env::consts::OS, std::env::consts::ARCH),
            release_build: !cfg!(debug_assertions),
        }
    }

    /// One line for text reports.
    pub fn line(&self) -> String {
        format!(
            "machine: {} ({} cores), {}, {} build",
            self.cpu,
            self.cores,
            self.os,
            if self.release_build {
                "release"
            } else {
                "debug (numbers are not representative)"
            }
        )
    }
}
