//! What each correction and rating took, derived from the rows the study database already
//! has (every row carries `created_at`, UTC with milliseconds):
//!
//! - a correction's **duration**: from when the plan it corrects could be corrected to the
//!   correction's commit. For the first correction of a part that is the part's start (the
//!   participant left the goal: `blocks.started_at`); for correction k > 1 it is the latest of
//!   plan k - 1 shown (its `plans` row, written with correction k - 1), correction k - 1's
//!   ratings and the answer to its query, if any: the time spent rating or answering is not
//!   counted twice;
//! - its **drags**: the `previews` rows since the previous correction (one per move the server
//!   answered while the cup or a joint slider was dragged);
//! - the **distance dragged**: the sum of the moves between successive previews at the same
//!   waypoint: for cup drags the Euclidean distance of the cup's targets, in metres; for
//!   joint-slider drags the Euclidean distance of the configurations, in radians. A preview at
//!   another waypoint than the one before, or from the other source, starts a new path (the
//!   first move, from the plan's waypoint to the first preview, has no preview before it and
//!   is not counted);
//! - a rating's **duration**: from the commit of the correction it rates to the `ratings` row;
//! - the **frame time** of its drags: the median over its previews of the time the page
//!   measured from the move to the browser presenting the frame that drew its answer (the
//!   first animation frame after the drawn one: `timings.presented_ms`, schema version 5;
//!   None when the page reported none, as from older databases or scripts).

use rusqlite::{Connection, params};

use crate::error::{Result, StudyError};
use crate::store::from_json;

/// One correction's effort.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CorrectionEffort {
    /// Milliseconds from when the plan could be corrected to the commit (None if a time is
    /// missing).
    pub ms: Option<f64>,
    /// Previews since the previous correction.
    pub drags: usize,
    /// The cup's path over cup drags, metres.
    pub cup_m: f64,
    /// The configuration's path over joint-slider drags, radians.
    pub joints_rad: f64,
    /// The median over its previews of move-to-presented-frame milliseconds, as the page
    /// measured them.
    pub frame_ms: Option<f64>,
}

/// The median of `values` (None if empty).
fn median(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    })
}

/// The effort of one part of a session.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BlockEffort {
    /// Per correction 1, 2, ...
    pub corrections: Vec<CorrectionEffort>,
    /// Per rating 1, 2, ...: milliseconds from the correction's commit to the rating.
    pub rating_ms: Vec<Option<f64>>,
}

/// SQL for a `created_at`-style time as milliseconds since 1970, exactly (seconds from
/// `strftime('%s')`, the three digits after the point).
fn ms(column: &str) -> String {
    format!(
        "(CAST(strftime('%s', {column}) AS INTEGER) * 1000 + CAST(substr({column}, 21, 3) AS INTEGER))"
    )
}

fn db(e: rusqlite::Error) -> StudyError {
    StudyError::db("read the times and drags")(e)
}

fn column<T: rusqlite::types::FromSql>(
    conn: &Connection,
    sql: &str,
    session: i64,
    block: i64,
) -> Result<Vec<(i64, T)>> {
    let mut stmt = conn.prepare(sql).map_err(db)?;
    let rows = stmt
        .query_map(params![session, block], |r| Ok((r.get(0)?, r.get(1)?)))
        .map_err(db)?;
    rows.collect::<rusqlite::Result<Vec<_>>>().map_err(db)
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// A preview as read back.
struct Preview {
    iteration: i64,
    waypoint: i64,
    cup: Option<Vec<f64>>,
    q: Vec<f64>,
}

/// The effort of the part at `block` of the session with row id `session`.
pub fn load(conn: &Connection, session: i64, block: i64) -> Result<BlockEffort> {
    let started: Option<i64> = conn
        .query_row(
            &format!(
                "SELECT {} FROM blocks WHERE session_id = ?1 AND position = ?2",
                ms("started_at")
            ),
            params![session, block],
            |r| r.get(0),
        )
        .map_err(db)?;
    let commits: Vec<(i64, i64)> = column(
        conn,
        &format!(
            "SELECT iteration, {} FROM corrections WHERE session_id = ?1 AND block = ?2 ORDER BY iteration",
            ms("created_at")
        ),
        session,
        block,
    )?;
    // Plan k (k >= 1) is written with correction k - 1 (0-based), in the same transaction.
    let plans: Vec<(i64, i64)> = column(
        conn,
        &format!(
            "SELECT iteration, {} FROM plans WHERE session_id = ?1 AND block = ?2 AND iteration > 0",
            ms("created_at")
        ),
        session,
        block,
    )?;
    let ratings: Vec<(i64, i64)> = column(
        conn,
        &format!(
            "SELECT iteration, {} FROM ratings WHERE session_id = ?1 AND block = ?2",
            ms("created_at")
        ),
        session,
        block,
    )?;
    let answers: Vec<(i64, i64)> = column(
        conn,
        &format!(
            "SELECT iteration, {} FROM queries WHERE session_id = ?1 AND block = ?2 AND answered_at IS NOT NULL",
            ms("answered_at")
        ),
        session,
        block,
    )?;
    let frames: Vec<(i64, f64)> = column(
        conn,
        "SELECT p.iteration, t.presented_ms FROM timings t JOIN previews p ON p.id = t.preview_id
         WHERE p.session_id = ?1 AND p.block = ?2 AND t.presented_ms IS NOT NULL",
        session,
        block,
    )?;
    let at = |rows: &[(i64, i64)], iteration: i64| {
        rows.iter().find(|(i, _)| *i == iteration).map(|(_, t)| *t)
    };
    let mut stmt = conn
        .prepare(
            "SELECT iteration, waypoint, cup, q FROM previews
             WHERE session_id = ?1 AND block = ?2 ORDER BY id",
        )
        .map_err(db)?;
    let raw: Vec<(i64, i64, Option<String>, String)> = stmt
        .query_map(params![session, block], |r| {
            Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?))
        })
        .map_err(db)?
        .collect::<rusqlite::Result<Vec<_>>>()
        .map_err(db)?;
    let previews: Vec<Preview> = raw
        .into_iter()
        .map(|(iteration, waypoint, cup, q)| {
            Ok(Preview {
                iteration,
                waypoint,
                cup: cup
                    .map(|c| from_json::<Vec<f64>>(&c, "previews.cup"))
                    .transpose()?,
                q: from_json(&q, "previews.q")?,
            })
        })
        .collect::<Result<_>>()?;
    let mut effort = BlockEffort::default();
    for &(iteration, commit) in &commits {
        let ready = if iteration == 0 {
            started
        } else {
            [
                at(&plans, iteration),
                at(&ratings, iteration - 1),
                at(&answers, iteration - 1),
            ]
            .into_iter()
            .flatten()
            .max()
        };
        let mine: Vec<&Preview> = previews
            .iter()
            .filter(|p| p.iteration == iteration)
            .collect();
        let mut e = CorrectionEffort {
            ms: ready.map(|r| (commit - r) as f64),
            drags: mine.len(),
            frame_ms: median(
                frames
                    .iter()
                    .filter(|(i, _)| *i == iteration)
                    .map(|(_, ms)| *ms)
                    .collect(),
            ),
            ..CorrectionEffort::default()
        };
        for pair in mine.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            if a.waypoint != b.waypoint {
                continue;
            }
            match (&a.cup, &b.cup) {
                (Some(x), Some(y)) => e.cup_m += distance(x, y),
                (None, None) => e.joints_rad += distance(&a.q, &b.q),
                _ => {}
            }
        }
        effort.corrections.push(e);
        if let Some(rated) = at(&ratings, iteration) {
            effort.rating_ms.push(Some((rated - commit) as f64));
        }
    }
    Ok(effort)
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn the_median_of_odd_and_even_counts() {
        assert_eq!(median(vec![]), None);
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }
}
