//! The `--norm` and `--matrix` arguments shared by the commands that extrapolate.

use std::path::PathBuf;

use amend_core::{CustomKernel, CustomMetric, Interpretation, Norm};
use anyhow::{Context, Result, bail};

/// Which inner product interprets a correction.
#[derive(Debug, Clone, clap::Args)]
pub struct NormArgs {
    /// The inner product: euclidean, velocity, acceleration, jerk, rbf:SIGMA (sigma in
    /// waypoints, e.g. rbf:3), rbf:PERCENT% (sigma a share of the trajectory, e.g. rbf:15%),
    /// or custom-a / custom-kernel with --matrix; for extrapolate also
    /// adaptive or adaptive:NORM,NORM,... (learned from a history of corrections).
    #[arg(long, value_name = "NORM")]
    pub norm: String,

    /// A JSON file holding an n x n matrix (a list of rows): the metric A for
    /// `--norm custom-a`, or the kernel G = A^-1 for `--norm custom-kernel`.
    #[arg(long, value_name = "FILE")]
    pub matrix: Option<PathBuf>,
}

impl NormArgs {
    /// The interpretation these arguments name: a fixed norm as [`NormArgs::build`] reads it,
    /// or `adaptive[:NORM,NORM,...]`, for the commands that take a history of corrections.
    pub fn build_interpretation(&self) -> Result<Interpretation> {
        if self.norm.trim().starts_with("adaptive") {
            if self.matrix.is_some() {
                bail!(
                    "--matrix is only for --norm custom-a or custom-kernel, not for --norm {}",
                    self.norm
                );
            }
            return Ok(self.norm.parse()?);
        }
        Ok(Interpretation::Fixed(self.build()?))
    }

    /// The norm these arguments name, with its matrix read and checked if it is custom.
    pub fn build(&self) -> Result<Norm> {
        if self.norm.trim().starts_with("adaptive") {
            bail!(
                "--norm {} learns the norm from a history of corrections, which this command does not take: give a fixed norm (euclidean, velocity, acceleration, jerk, rbf:SIGMA), or use amend extrapolate with a \"history\"",
                self.norm
            );
        }
        let custom = matches!(self.norm.as_str(), "custom-a" | "custom-kernel");
        match (&self.matrix, custom) {
            (None, false) => Ok(self.norm.parse()?),
            (Some(path), true) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read the matrix file {}", path.display()))?;
                let rows: Vec<Vec<f64>> = serde_json::from_str(&text).with_context(|| {
                    format!(
                        "{} is not a JSON list of rows of numbers (an n x n matrix)",
                        path.display()
                    )
                })?;
                let norm = if self.norm == "custom-a" {
                    Norm::CustomMetric(CustomMetric::from_rows(rows)?.into())
                } else {
                    Norm::CustomKernel(CustomKernel::from_rows(rows)?.into())
                };
                Ok(norm)
            }
            (None, true) => bail!(
                "--norm {} needs --matrix FILE (a JSON n x n matrix)",
                self.norm
            ),
            (Some(_), false) => bail!(
                "--matrix is only for --norm custom-a or custom-kernel, not for --norm {}",
                self.norm
            ),
        }
    }
}
