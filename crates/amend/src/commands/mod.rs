//! One module per subcommand.

pub mod bench;
pub mod earlier;
pub mod extrapolate;
pub mod features;
pub mod figures;
pub mod fk;
pub mod norm_arg;
pub mod numbers;
pub mod plan;
pub mod propagation;
pub mod robot_arg;
#[cfg(any(feature = "ros1", feature = "ros2"))]
pub mod ros;
#[cfg(not(any(feature = "ros1", feature = "ros2")))]
#[path = "ros_absent.rs"]
pub mod ros;
pub mod scene_arg;
pub mod sim;
pub mod step;
pub mod studio;
pub mod study;
pub mod timed;
pub mod toy_world;

use std::io::Write;

/// Writes `text` to stdout in one piece, after all work is done, so a failure never leaves
/// half an answer on stdout. A reader that has stopped reading (`amend study export | head -1`)
/// ends the output quietly, as command-line tools do: a closed pipe is not an error.
pub fn print_all(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    let written = out
        .write_all(text.as_bytes())
        .and_then(|()| {
            if text.ends_with('\n') {
                Ok(())
            } else {
                out.write_all(b"\n")
            }
        })
        .and_then(|()| out.flush());
    match written {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

/// Adds the hint of the commands that can leave the goal free (`--free-goal`) to a refused
/// correction of the goal; the message of the library, used by every command, names no flag.
pub fn free_goal_hint(error: amend_core::Error) -> anyhow::Error {
    match error {
        amend_core::Error::CorrectionAtGoal { .. } => {
            anyhow::anyhow!("{error}, or leave the goal free (--free-goal)")
        }
        other => other.into(),
    }
}
