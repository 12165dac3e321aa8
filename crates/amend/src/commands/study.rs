//! `amend study export` and `amend study analyze`: the results of a studio study database.

use std::path::PathBuf;

use amend_study::study_data::{load, load_with_voided, open_existing};
use amend_study::{analysis, export};
use anyhow::{Context, Result};

/// Export or analyse the results of a user study run with `amend studio`.
#[derive(Debug, clap::Subcommand)]
pub enum Study {
    /// Write the study's results as tidy CSV: one row per participant, norm, iteration and
    /// measure, each with where the participant's session and the part ended
    /// (participant_status, part_status: finished, stopped-early, interrupted, not-started,
    /// voided) and, on the statements, their keying (forward or reverse); voided sessions are
    /// in it, marked (docs/STUDIO.md lists the columns and measures). The database is only
    /// read, never changed.
    ///
    /// Example: amend study export --db amend-studio.sqlite --out study.csv
    #[command(verbatim_doc_comment)]
    Export(ExportArgs),
    /// Print per-condition means and the paper's factorial ANOVA for the cost, the two
    /// ratings and the six statements: scene and instruction between subjects, norm (and time,
    /// for the cost) within, every interaction (F, df, p, partial eta squared), as a split-plot
    /// (each effect against its stratum's error); Tukey's HSD of the norms within each scene;
    /// the order term; reverse-keyed statements scored reversed. Voided sessions are left out.
    /// The database is only read, never changed.
    ///
    /// Example: amend study analyze --db amend-studio.sqlite
    ///          amend study analyze --db amend-studio.sqlite --json > analysis.json
    ///          amend study analyze --db amend-studio.sqlite --model paper   # + the paper's model
    ///          amend study analyze --db amend-studio.sqlite --protocol paper --exclude P03,P11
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

    /// The factorial design's model: `split-plot` (each effect against the variation of
    /// participants within groups in its stratum: right for this design), or `paper`, which
    /// adds the paper's single pooled residual over every observation, time a main effect, to
    /// put beside the paper's table (docs/STUDIO.md, "Which model").
    #[arg(long, value_enum, default_value_t = ModelArg::SplitPlot)]
    model: ModelArg,

    /// Analyse only the sessions of this protocol (its name, as stored with each session).
    #[arg(long, value_name = "NAME")]
    protocol: Option<String>,

    /// Leave these participants out (labels, comma-separated), e.g. the sessions that ran
    /// with another max_corrections.
    #[arg(long, value_name = "LABELS", value_delimiter = ',')]
    exclude: Vec<String>,
}

/// `--model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModelArg {
    /// The split-plot alone.
    SplitPlot,
    /// The split-plot and the paper's pooled model.
    Paper,
}

/// The distinct names of `names`, sorted, for a message.
fn list_of(mut names: Vec<String>) -> String {
    names.sort();
    names.dedup();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

/// Runs the command.
pub fn run(study: Study) -> Result<()> {
    match study {
        Study::Export(args) => {
            let participants = load_with_voided(&open_existing(&args.db)?)?;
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
            let mut participants = load(&open_existing(&args.db)?)?;
            if let Some(protocol) = &args.protocol {
                let known: Vec<String> = participants.iter().map(|p| p.protocol.clone()).collect();
                participants.retain(|p| &p.protocol == protocol);
                anyhow::ensure!(
                    !participants.is_empty(),
                    "--protocol {protocol}: no study session ran it (the database has {})",
                    list_of(known)
                );
            }
            for label in &args.exclude {
                let before = participants.len();
                participants.retain(|p| &p.participant != label);
                anyhow::ensure!(
                    participants.len() < before,
                    "--exclude {label}: no such participant among the sessions analysed ({})",
                    list_of(participants.iter().map(|p| p.participant.clone()).collect())
                );
            }
            let model = match args.model {
                ModelArg::SplitPlot => analysis::Model::SplitPlot,
                ModelArg::Paper => analysis::Model::Paper,
            };
            let analysis = analysis::analyze_with(&participants, model);
            if args.json {
                super::print_all(&serde_json::to_string_pretty(&analysis.to_json())?)
            } else {
                super::print_all(&analysis.to_string())
            }
        }
    }
}
