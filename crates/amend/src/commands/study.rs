//! `amend study export` and `amend study analyze`: the results of a studio study database.

use std::path::PathBuf;

use amend_study::study_data::{load, open_existing};
use amend_study::{analysis, export};
use anyhow::{Context, Result};

/// Export or analyse the results of a user study run with `amend studio`.
#[derive(Debug, clap::Subcommand)]
pub enum Study {
    /// Write the study's results as tidy CSV: one row per participant, norm, iteration and
    /// measure (docs/STUDIO.md lists the columns and measures).
    ///
    /// Example: amend study export --db amend-studio.sqlite --out study.csv
    #[command(verbatim_doc_comment)]
    Export(ExportArgs),
    /// Print per-condition means and the paper's factorial ANOVA for the cost, the two
    /// ratings and the six statements: scene and instruction between subjects, norm (and time,
    /// for the cost) within, every interaction (F, df, p, partial eta squared); Tukey's HSD of
    /// the norms within each scene; the order term; reverse-keyed statements scored reversed.
    ///
    /// Example: amend study analyze --db amend-studio.sqlite
    ///          amend study analyze --db amend-studio.sqlite --json > analysis.json
    #[command(verbatim_doc_comment)]
    Analyze(AnalyzeArgs),
}

/// Arguments of `amend study export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The study database.
    #[arg(long, value_name = "FILE")]
    db: PathBuf,

    /// Write the CSV here instead of to standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

/// Arguments of `amend study analyze`.
#[derive(Debug, clap::Args)]
pub struct AnalyzeArgs {
    /// The study database.
    #[arg(long, value_name = "FILE")]
    db: PathBuf,

    /// Print everything as one JSON object (every effect's sums of squares and error term,
    /// the cells, the comparisons, and why a design was not run) instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(study: Study) -> Result<()> {
    match study {
        Study::Export(args) => {
            let participants = load(&open_existing(&args.db)?)?;
            let mut csv = Vec::new();
            let rows = export::write_csv(&participants, &mut csv)?;
            match &args.out {
                Some(path) => {
                    std::fs::write(path, &csv)
                        .with_context(|| format!("cannot write {}", path.display()))?;
                    eprintln!(
                        "{rows} rows from {} participants written to {}",
                        participants.len(),
                        path.display()
                    );
                    Ok(())
                }
                None => super::print_all(&String::from_utf8(csv)?),
            }
        }
        Study::Analyze(args) => {
            let participants = load(&open_existing(&args.db)?)?;
            let analysis = analysis::analyze(&participants);
            if args.json {
                super::print_all(&serde_json::to_string_pretty(&analysis.to_json())?)
            } else {
                super::print_all(&analysis.to_string())
            }
        }
    }
}
