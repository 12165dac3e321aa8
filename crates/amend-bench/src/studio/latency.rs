//! Latency summaries, and the drags split by whether another session's correction was in
//! flight at the same time (does one session's replan stall another session's drag?).

use serde::Serialize;

use super::participant::Request;

/// How long one kind of request took, in milliseconds (nearest-rank percentiles; null when
/// there was none).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Latency {
    pub count: usize,
    pub p50_ms: Option<f64>,
    pub p99_ms: Option<f64>,
    pub max_ms: Option<f64>,
}

impl Latency {
    /// The summary of `ms`, in any order.
    pub fn of(mut ms: Vec<f64>) -> Self {
        ms.sort_by(f64::total_cmp);
        Latency {
            count: ms.len(),
            p50_ms: percentile(&ms, 50.0),
            p99_ms: percentile(&ms, 99.0),
            max_ms: ms.last().copied(),
        }
    }
}

/// The nearest-rank percentile of sorted values: the smallest value with at least `p` percent
/// of the values at or below it.
fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = (p / 100.0 * sorted.len() as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, sorted.len()) - 1])
}

/// The drags split into those that overlapped in time with a correction of another session,
/// and the others.
pub fn split_by_overlap<'a>(
    drags: &[&'a Request],
    corrections: &[&Request],
) -> (Vec<&'a Request>, Vec<&'a Request>) {
    let mut corrections: Vec<&Request> = corrections.to_vec();
    corrections.sort_by(|a, b| a.start.total_cmp(&b.start));
    let longest = corrections
        .iter()
        .map(|c| c.end - c.start)
        .fold(0.0, f64::max);
    let (mut during, mut otherwise) = (Vec::new(), Vec::new());
    for d in drags {
        // Corrections that started before the drag ended, and not so long before it started
        // that they must have ended already.
        let before_end = corrections.partition_point(|c| c.start < d.end);
        let overlapped = corrections[..before_end]
            .iter()
            .rev()
            .take_while(|c| c.start >= d.start - longest)
            .any(|c| c.participant != d.participant && c.end > d.start);
        if overlapped {
            during.push(*d);
        } else {
            otherwise.push(*d);
        }
    }
    (during, otherwise)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studio::participant::Kind;

    fn request(participant: usize, kind: Kind, start: f64, end: f64) -> Request {
        Request {
            participant,
            kind,
            start,
            end,
            server_ms: None,
        }
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let l = Latency::of((1..=200).rev().map(f64::from).collect());
        assert_eq!(l.count, 200);
        assert_eq!(l.p50_ms, Some(100.0));
        assert_eq!(l.p99_ms, Some(198.0));
        assert_eq!(l.max_ms, Some(200.0));
        let one = Latency::of(vec![7.0]);
        assert_eq!(
            (one.p50_ms, one.p99_ms, one.max_ms),
            (Some(7.0), Some(7.0), Some(7.0))
        );
        assert_eq!(Latency::of(Vec::new()).p99_ms, None);
    }

    #[test]
    fn a_drag_overlaps_only_another_sessions_correction() {
        let corrections = [
            request(0, Kind::Correct, 1.0, 1.3),
            request(1, Kind::Correct, 5.0, 5.1),
        ];
        let drags = [
            request(1, Kind::Drag, 1.2, 1.21), // inside session 0's correction
            request(1, Kind::Drag, 0.9, 1.01), // across its start
            request(0, Kind::Drag, 5.05, 5.2), // across session 1's end
            request(0, Kind::Drag, 1.1, 1.2),  // its own session's correction
            request(1, Kind::Drag, 1.3, 1.4),  // after it ended
            request(2, Kind::Drag, 3.0, 3.01), // between them
        ];
        let d: Vec<&Request> = drags.iter().collect();
        let c: Vec<&Request> = corrections.iter().collect();
        let (during, otherwise) = split_by_overlap(&d, &c);
        let starts = |r: &[&Request]| r.iter().map(|r| r.start).collect::<Vec<_>>();
        assert_eq!(starts(&during), [1.2, 0.9, 5.05]);
        assert_eq!(starts(&otherwise), [1.1, 1.3, 3.0]);
    }
}
