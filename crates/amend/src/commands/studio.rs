//! `amend studio`: the local web page where a person corrects the robot and the study runs.

use std::io::Write;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::num::NonZeroU32;
use std::path::PathBuf;

use amend_studio::{Access, AccessToken, App, Protocol, StudioConfig};
use anyhow::{Context, Result};

/// Start the studio: a local web page to correct the robot and run the paper's user study.
///
/// Serves the page (embedded in this binary; it needs no network) on 127.0.0.1 and prints its
/// address. Every event is written to the SQLite database --db as it happens; a session
/// interrupted by a crash or a restart resumes where it stopped. docs/STUDIO.md describes the
/// page, study mode and the protocol file.
///
/// For a browser on another machine of a lab network: --host with this machine's address (or
/// 0.0.0.0). The studio then asks every request for an access code and prints the link that
/// carries it (http://ADDR:PORT/?token=...): open that link in the participant's browser.
/// Without the code nothing is served, not even the page. The connection is plain HTTP, not
/// encrypted: anyone who can watch the network's traffic can read the code and the study data,
/// so use it on a trusted lab network only, or reach a loopback studio through an SSH tunnel
/// instead (docs/STUDIO.md, "Across a lab network").
///
/// Examples:
///   amend studio                                   # http://127.0.0.1:8765/, amend-studio.sqlite
///   amend studio --scene study-conflict --port 9000
///   amend studio --protocol my-study.toml --db my-study.sqlite
///   amend studio --host 0.0.0.0                    # prints http://...:8765/?token=...
///   AMEND_STUDIO_TOKEN=$(openssl rand -hex 16) amend studio --host 192.168.1.20
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The scene of the exploration page: a built-in scene (study-wide, study-conflict,
    /// study-wide-taught, study-conflict-taught, practice, prior-art) or a scene TOML file.
    #[arg(long, value_name = "FILE", default_value = "study-wide")]
    scene: String,

    /// The port to listen on (0: any free port; the address printed says which).
    #[arg(long, value_name = "N", default_value_t = 8765)]
    port: u16,

    /// The study database (SQLite, created if absent).
    #[arg(long, value_name = "FILE", default_value = "amend-studio.sqlite")]
    db: PathBuf,

    /// Listen on this address instead of 127.0.0.1. Any other than loopback needs an access
    /// token in every request (one is made and printed in the link unless --token gives it),
    /// and limits new sessions per client (--sessions-per-minute). Plain HTTP: for a trusted
    /// lab network only.
    #[arg(long, value_name = "ADDR")]
    host: Option<IpAddr>,

    /// The access token, instead of a fresh one at every start (so a restart keeps the
    /// participant's link working); on loopback, asks for it too. 32 to 128 letters, digits,
    /// '-', '_', '.' or '~', e.g. from `openssl rand -hex 16`. The environment variable
    /// AMEND_STUDIO_TOKEN gives it without showing it in the process list.
    #[arg(long, value_name = "TOKEN")]
    token: Option<String>,

    /// At most N new sessions a minute from one client address; beyond it 429 (default 10
    /// beyond loopback; no limit on loopback unless given).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    sessions_per_minute: Option<u32>,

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
    let token = match (&args.token, std::env::var("AMEND_STUDIO_TOKEN")) {
        (Some(text), _) => Some(AccessToken::parse(text).context("--token")?),
        (None, Ok(text)) if !text.is_empty() => {
            Some(AccessToken::parse(&text).context("AMEND_STUDIO_TOKEN")?)
        }
        _ => None,
    };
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
        let mut access = Access::for_address(address, token)?;
        if let Some(n) = args.sessions_per_minute.and_then(NonZeroU32::new) {
            access = access.with_sessions_per_minute(n);
        }
        if !host.is_loopback() {
            eprintln!(
                "note: listening on {host}, beyond loopback: every request needs the access code in the link below, and each client may start at most {} sessions a minute. The connection is plain HTTP (not encrypted): use it on a trusted lab network only (or an SSH tunnel to a loopback studio: docs/STUDIO.md)",
                access.sessions_per_minute().map_or(0, NonZeroU32::get)
            );
        }
        let shown = if host.is_unspecified() {
            SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), address.port())
        } else {
            address
        };
        let mut out = std::io::stdout().lock();
        writeln!(out, "amend studio: {}", access.url(shown))?;
        if host.is_unspecified() {
            writeln!(
                out,
                "listening on every address of this machine: from another one, put this machine's address in place of {}",
                shown.ip()
            )?;
        }
        writeln!(out, "database: {}", args.db.display())?;
        writeln!(out, "stop with Ctrl-C")?;
        out.flush()?;
        drop(out);
        amend_studio::serve_with(listener, app, access, shutdown_signal()).await?;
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
