//! `amend studio`: the local web page where a person corrects the robot and the study runs.

use std::io::Write;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;

use amend_studio::{App, Protocol, StudioConfig};
use anyhow::{Context, Result};

/// Start the studio: a local web page to correct the robot and run the paper's user study.
///
/// Serves the page (embedded in this binary; it needs no network) on 127.0.0.1 and prints its
/// address. Every event is written to the SQLite database --db as it happens; a session
/// interrupted by a crash or a restart resumes where it stopped. docs/STUDIO.md describes the
/// page, study mode and the protocol file.
///
/// Examples:
///   amend studio                                   # http://127.0.0.1:8765/, amend-studio.sqlite
///   amend studio --scene study-conflict --port 9000
///   amend studio --protocol my-study.toml --db my-study.sqlite
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The scene of the exploration page: study-wide, study-conflict, or a scene TOML file.
    #[arg(long, value_name = "FILE", default_value = "study-wide")]
    scene: String,

    /// The port to listen on (0: any free port; the address printed says which).
    #[arg(long, value_name = "N", default_value_t = 8765)]
    port: u16,

    /// The study database (SQLite, created if absent).
    #[arg(long, value_name = "FILE", default_value = "amend-studio.sqlite")]
    db: PathBuf,

    /// Listen on this address instead of 127.0.0.1. Any other than loopback lets every machine
    /// that reaches this one use the studio, without a password.
    #[arg(long, value_name = "ADDR")]
    host: Option<IpAddr>,

    /// The study protocol (TOML; default: the paper's design, protocols/paper.toml).
    #[arg(long, value_name = "FILE")]
    protocol: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<()> {
    let (protocol, protocol_dir) = match &args.protocol {
        Some(path) => (Protocol::from_file(path)?, path.parent().map(PathBuf::from)),
        None => (Protocol::paper(), None),
    };
    let host = args.host.unwrap_or(IpAddr::V4(Ipv4Addr::LOCALHOST));
    let app = App::new(StudioConfig {
        protocol,
        protocol_dir,
        explore_scene: Some(args.scene.clone()),
        db: args.db.clone(),
    })?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(SocketAddr::new(host, args.port))
            .await
            .with_context(|| format!("cannot listen on {host}:{}", args.port))?;
        let address = listener.local_addr()?;
        if !host.is_loopback() {
            eprintln!(
                "warning: listening on {host}, not loopback: anyone who can reach this machine can open the studio and read or change study data (there is no password)"
            );
        }
        let shown = if host.is_unspecified() {
            SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), address.port())
        } else {
            address
        };
        let mut out = std::io::stdout().lock();
        writeln!(out, "amend studio: http://{shown}/")?;
        writeln!(out, "database: {}", args.db.display())?;
        writeln!(out, "stop with Ctrl-C")?;
        out.flush()?;
        drop(out);
        amend_studio::serve(listener, app, shutdown_signal()).await?;
        Ok(())
    })
}

/// Completes on Ctrl-C or SIGTERM.
pub async fn shutdown_signal() {
    let interrupt = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        _ = interrupt => {}
        _ = terminate => {}
    }
}
