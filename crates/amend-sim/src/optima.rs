//! How each random environment's optimum xi* departs from the straight line, seen at the tip:
//! a re-timing (the tip keeps to the straight line's path and only runs ahead or lags behind
//! it, which lowers a cost integrated over evenly timed waypoints by hurrying past an object)
//! or a detour (the tip leaves the path).
//!
//! For every interior waypoint t of xi*, its tip p_t is projected onto the straight line's tip
//! path (the polyline through its waypoints' tips): `sideways` is the distance to the path,
//! `along` the distance along the path between the projection and where the straight line's own
//! waypoint t is. The environment's departure is the largest of each over t; it is a detour when
//! the largest sideways shift is at least the largest along-path one, a re-timing otherwise, and
//! "straight" when both are under a millimetre (xi* is the straight line, or nearly).

use rayon::prelude::*;
use serde::Serialize;

use crate::config::ExperimentConfig;
use crate::error::SimError;
use crate::robot_world::RobotWorld;
use crate::sweep::{World, evaluation_jobs};
use crate::{Reference, Task};

/// Below this (metres) in both directions, xi* counts as the straight line.
pub const STRAIGHT: f64 = 1e-3;

/// The largest along-path and sideways shifts of xi*'s tip from the straight line's path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Departure {
    /// Metres along the straight path.
    pub along: f64,
    /// Metres away from it.
    pub sideways: f64,
}

impl Departure {
    /// "detour", "re-timing" or "straight".
    pub fn kind(&self) -> &'static str {
        if self.along.max(self.sideways) < STRAIGHT {
            "straight"
        } else if self.sideways >= self.along {
            "detour"
        } else {
            "re-timing"
        }
    }
}

/// The departure of the tip path `optimal` from the tip path `straight` (one point per
/// waypoint each, the same count; the ends are shared and not examined).
pub fn departure(straight: &[[f64; 3]], optimal: &[[f64; 3]]) -> Departure {
    assert_eq!(straight.len(), optimal.len(), "one tip per waypoint each");
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    // Arc length of the straight path at each of its waypoints.
    let mut at = vec![0.0; straight.len()];
    for t in 1..straight.len() {
        let d = sub(straight[t], straight[t - 1]);
        at[t] = at[t - 1] + dot(d, d).sqrt();
    }
    let mut worst = Departure {
        along: 0.0,
        sideways: 0.0,
    };
    for t in 1..optimal.len().saturating_sub(1) {
        let p = optimal[t];
        let (mut sideways, mut position) = (f64::INFINITY, 0.0);
        for i in 0..straight.len() - 1 {
            let segment = sub(straight[i + 1], straight[i]);
            let length2 = dot(segment, segment);
            let u = if length2 > 0.0 {
                (dot(sub(p, straight[i]), segment) / length2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let foot = [
                straight[i][0] + u * segment[0],
                straight[i][1] + u * segment[1],
                straight[i][2] + u * segment[2],
            ];
            let d = sub(p, foot);
            let distance = dot(d, d).sqrt();
            if distance < sideways {
                sideways = distance;
                position = at[i] + u * length2.sqrt();
            }
        }
        worst.sideways = worst.sideways.max(sideways);
        worst.along = worst.along.max((position - at[t]).abs());
    }
    worst
}

/// One evaluation environment's optimum.
#[derive(Debug, Clone, Serialize)]
pub struct EnvironmentOptimum {
    /// Object types K.
    pub types: usize,
    /// Instances M.
    pub instances: usize,
    /// Hidden types H.
    pub hidden: usize,
    /// The environment's index in its cell (as in results.csv).
    pub environment: usize,
    /// How xi* departs from the straight line.
    pub departure: Departure,
    /// `departure.kind()`.
    pub kind: &'static str,
}

/// The optimum of every random evaluation environment of `config`, planned as the sweep plans
/// it (the same seeds, [`Reference::new`]), in the sweep's order.
pub fn optima(
    world: &RobotWorld,
    config: &ExperimentConfig,
) -> Result<Vec<EnvironmentOptimum>, SimError> {
    let jobs: Vec<_> = evaluation_jobs(config, &[])
        .into_iter()
        .filter(|j| j.experiment == "sim")
        .collect();
    jobs.par_iter()
        .map(|job| {
            let (task, truth) = world.random(job.types, job.instances, job.hidden, job.seed)?;
            let reference = Reference::new(&task, &truth);
            let tips = |xi: &amend_core::Trajectory| -> Result<Vec<[f64; 3]>, SimError> {
                (0..xi.len())
                    .map(|t| {
                        let v = world.robot().tip_pose(xi.waypoint(t))?.translation.vector;
                        Ok([v.x, v.y, v.z])
                    })
                    .collect()
            };
            let departure = departure(&tips(&task.initial())?, &tips(&reference.optimal)?);
            Ok(EnvironmentOptimum {
                types: job.types,
                instances: job.instances,
                hidden: job.hidden,
                environment: job.environment,
                kind: departure.kind(),
                departure,
            })
        })
        .collect()
}

/// A cell's optima counted by kind.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellShares {
    /// Object types K.
    pub types: usize,
    /// Instances M.
    pub instances: usize,
    /// Hidden types H.
    pub hidden: usize,
    /// Environments in the cell.
    pub environments: usize,
    /// Those whose xi* is a detour.
    pub detours: usize,
    /// Those whose xi* is a re-timing.
    pub retimings: usize,
    /// Those whose xi* is the straight line.
    pub straight: usize,
    /// The median over the cell of the largest sideways shift, metres.
    pub median_sideways: f64,
    /// The median over the cell of the largest along-path shift, metres.
    pub median_along: f64,
}

/// The optima counted per cell, cells in the order they first appear.
pub fn shares(optima: &[EnvironmentOptimum]) -> Vec<CellShares> {
    let mut cells: Vec<(usize, usize, usize)> = Vec::new();
    for o in optima {
        let key = (o.types, o.instances, o.hidden);
        if !cells.contains(&key) {
            cells.push(key);
        }
    }
    cells
        .into_iter()
        .map(|(types, instances, hidden)| {
            let here: Vec<&EnvironmentOptimum> = optima
                .iter()
                .filter(|o| (o.types, o.instances, o.hidden) == (types, instances, hidden))
                .collect();
            let count = |kind: &str| here.iter().filter(|o| o.kind == kind).count();
            let median = |f: fn(&Departure) -> f64| {
                let mut values: Vec<f64> = here.iter().map(|o| f(&o.departure)).collect();
                crate::median::median(&mut values)
            };
            CellShares {
                types,
                instances,
                hidden,
                environments: here.len(),
                detours: count("detour"),
                retimings: count("re-timing"),
                straight: count("straight"),
                median_sideways: median(|d| d.sideways),
                median_along: median(|d| d.along),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight path along x, 0.1 m between waypoints.
    fn line(n: usize) -> Vec<[f64; 3]> {
        (0..n).map(|t| [0.1 * t as f64, 0.0, 0.0]).collect()
    }

    #[test]
    fn a_path_run_ahead_is_a_re_timing() {
        let mut optimal = line(6);
        optimal[2][0] += 0.04; // ahead by 4 cm, on the path
        optimal[3][0] -= 0.01; // behind by 1 cm
        let d = departure(&line(6), &optimal);
        assert!((d.along - 0.04).abs() < 1e-12, "{d:?}");
        assert!(d.sideways < 1e-12, "{d:?}");
        assert_eq!(d.kind(), "re-timing");
    }

    #[test]
    fn a_path_moved_off_is_a_detour() {
        let mut optimal = line(6);
        optimal[2] = [0.2, 0.05, 0.0]; // 5 cm to the side
        optimal[3] = [0.31, 0.0, 0.03]; // 3 cm up and 1 cm ahead
        let d = departure(&line(6), &optimal);
        assert!((d.sideways - 0.05).abs() < 1e-12, "{d:?}");
        assert!((d.along - 0.01).abs() < 1e-12, "{d:?}");
        assert_eq!(d.kind(), "detour");
    }

    #[test]
    fn the_projection_finds_the_nearest_segment_of_a_bent_path() {
        // An L-shaped path: along x, then along y. A tip 2 cm beside the second leg's middle
        // is 2 cm sideways, and its projection is 0.1 m further along than waypoint 1.
        let straight = [
            [0.0, 0.0, 0.0],
            [0.1, 0.0, 0.0],
            [0.1, 0.2, 0.0],
            [0.1, 0.3, 0.0],
        ];
        let optimal = [
            [0.0, 0.0, 0.0],
            [0.12, 0.1, 0.0],
            [0.1, 0.2, 0.0],
            [0.1, 0.3, 0.0],
        ];
        let d = departure(&straight, &optimal);
        assert!((d.sideways - 0.02).abs() < 1e-12, "{d:?}");
        assert!((d.along - 0.1).abs() < 1e-12, "{d:?}");
        assert_eq!(d.kind(), "re-timing");
    }

    #[test]
    fn shares_count_each_kind_per_cell() {
        let at = |types, along, sideways| EnvironmentOptimum {
            types,
            instances: 1,
            hidden: 0,
            environment: 0,
            departure: Departure { along, sideways },
            kind: Departure { along, sideways }.kind(),
        };
        let cells = shares(&[
            at(1, 0.05, 0.01),
            at(1, 0.01, 0.2),
            at(1, 0.03, 0.02),
            at(3, 0.0, 0.0),
        ]);
        assert_eq!(cells.len(), 2);
        let first = &cells[0];
        assert_eq!(
            (
                first.environments,
                first.detours,
                first.retimings,
                first.straight
            ),
            (3, 1, 2, 0)
        );
        assert_eq!((first.median_along, first.median_sideways), (0.03, 0.02));
        assert_eq!((cells[1].types, cells[1].straight), (3, 1));
    }

    #[test]
    fn the_straight_line_itself_is_straight() {
        let d = departure(&line(5), &line(5));
        assert_eq!((d.along, d.sideways), (0.0, 0.0));
        assert_eq!(d.kind(), "straight");
    }
}
