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
//! assignment ([`assignment`]), the optimal trajectory first, at most five corrections per norm,
//! two ratings per correction and six statements per norm. Every event goes to SQLite as it
//! happens ([`store`]); [`export`] writes tidy CSV and [`analysis`] the per-condition means and
//! a repeated-measures ANOVA on the norm.
//!
//! The server ([`routes::router`]) validates every request, caps bodies, serves only the page's
//! embedded files and, by default, listens on loopback only.
#![warn(missing_docs)]

pub mod analysis;
mod app;
pub mod assets;
pub mod assignment;
mod error;
pub mod export;
mod extract;
pub mod protocol;
pub mod routes;
pub mod session;
pub mod store;
pub mod study_data;
pub mod world;

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;

pub use app::{App, StudioConfig, resolve_scene};
pub use error::{Result, StudioError};
pub use protocol::{Instruction, PAPER_PROTOCOL, Protocol};
pub use routes::{HostCheck, router};

/// Serves the studio on `listener` until `shutdown` completes. Loopback listeners accept only
/// the loopback host names.
pub async fn serve(
    listener: tokio::net::TcpListener,
    app: App,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<()> {
    let address: SocketAddr = listener.local_addr().map_err(|source| StudioError::Io {
        context: "cannot read the listening address".into(),
        source,
    })?;
    let hosts = if address.ip().is_loopback() {
        HostCheck::loopback(address.port())
    } else {
        HostCheck::Any
    };
    axum::serve(listener, router(Arc::new(app), hosts))
        .with_graceful_shutdown(shutdown)
        .await
        .map_err(|source| StudioError::Io {
            context: "the server stopped".into(),
            source,
        })
}
