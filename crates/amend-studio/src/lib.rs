//! The studio: a local web page where a person corrects the robot, and the paper's user study
//! run on it.
//!
//! A person picks a waypoint of the planned trajectory and drags the cup in 3D (the server
//! solves IK) or moves the joints; while dragging, the page draws the trajectory the robot
//! would infer under the norm, xibar = extrapolate(xi, correction). "Correct" applies the
//! paper's update w <- w - beta (phi(xibar) - phi(xi)), replans, and animates the new plan.
//!
//! Wherever a norm is taken, `adaptive` may be too: a belief over candidate norms learned from
//! the person's corrections (`amend_core::Belief`), kept beside the session's learner, stored
//! after every correction and replayed on resume; optionally, after a correction, the person
//! is asked which of the belief's two most probable interpretations they meant, and the answer
//! moves the belief (`amend_core::Belief::prefer`).
//!
//! In study mode a protocol ([`Protocol`], TOML) sets the paper's design: norms within subjects
//! in counterbalanced order, location instruction and scene between subjects by balanced
//! assignment, the optimal trajectory first, at most five corrections per norm, two ratings
//! per correction and six statements per norm. Every event goes to SQLite as it happens. The
//! study itself (protocol, assignment, store, export, analysis) is `amend-study`, below this
//! crate: the studio is the page, its server and its live sessions on top.
//!
//! The server ([`routes::router`]) validates every request, caps bodies, serves only the page's
//! embedded files and, by default, listens on loopback only; beyond loopback every request
//! needs the studio's access token and new sessions are rate-limited per client ([`access`]).
#![warn(missing_docs)]

pub mod access;
mod app;
pub mod assets;
mod error;
mod extract;
pub mod routes;
pub mod session;
pub mod world;

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;

pub use access::{Access, AccessToken, HostCheck};
pub use amend_study::{Instruction, PAPER_PROTOCOL, Protocol, resolve_scene};
pub use app::{App, StudioConfig};
pub use error::{Result, StudioError};

// The study below the page (its protocol, assignment, intake and store: `amend-study`), under the
// names the studio's modules use for them.
use amend_study::{assignment, intake, protocol, store};
pub use routes::router;

/// Serves the studio on a loopback `listener` until `shutdown` completes, accepting only the
/// loopback host names and needing no token, as [`Access::for_address`] gives for loopback. A
/// listener beyond loopback is refused ([`StudioError::Unprotected`]): it needs a token, which
/// [`serve_with`] takes.
pub async fn serve(
    listener: tokio::net::TcpListener,
    app: App,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<()> {
    let address = local_address(&listener)?;
    if !address.ip().is_loopback() {
        return Err(StudioError::Unprotected(address));
    }
    serve_with(listener, app, Access::for_address(address, None)?, shutdown).await
}

/// Serves the studio on `listener` under `access` until `shutdown` completes. Each request
/// knows its client's address (the limit on new sessions counts per address).
pub async fn serve_with(
    listener: tokio::net::TcpListener,
    app: App,
    access: Access,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<()> {
    let service = router(Arc::new(app), access).into_make_service_with_connect_info::<SocketAddr>();
    axum::serve(listener, service)
        .with_graceful_shutdown(shutdown)
        .await
        .map_err(|source| StudioError::Io {
            context: "the server stopped".into(),
            source,
        })
}

fn local_address(listener: &tokio::net::TcpListener) -> Result<SocketAddr> {
    listener.local_addr().map_err(|source| StudioError::Io {
        context: "cannot read the listening address".into(),
        source,
    })
}
