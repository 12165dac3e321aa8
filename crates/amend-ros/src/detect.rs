//! Telling a person's push from tracking error, and when they let go.
//!
//! A push begins when the arm stays away from where it was commanded (by more than
//! `deviation` on some joint, for `dwell` seconds), or at once when a joint's torque less its
//! bias at rest exceeds `torque`, as Bajcsy et al. (2017) detected interaction on the JACO2.
//! It ends when every joint has been slower than `release_speed` for `release_time` seconds
//! with the torques back under their threshold: the person has let go and the arm rests where
//! they left it.

use crate::config::DetectSettings;

/// What one reading tells the detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// The time (seconds).
    pub time: f64,
    /// The largest |q - q_commanded| over the joints (radians).
    pub deviation: f64,
    /// The largest joint speed (rad/s).
    pub speed: f64,
    /// The largest |torque - bias| (N m), if the arm reports torques.
    pub torque: Option<f64>,
}

/// What changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Detection {
    /// Nothing.
    None,
    /// A push began; `since` is when the arm first left its command (for mapping it to a
    /// waypoint).
    Began {
        /// When the deviation or torque first crossed its threshold.
        since: f64,
    },
    /// The person let go.
    Released,
}

/// The detector's state.
#[derive(Debug, Clone)]
pub struct Detector {
    settings: DetectSettings,
    pushing: bool,
    away_since: Option<f64>,
    still_since: Option<f64>,
}

impl Detector {
    /// A detector with `settings`, not pushed.
    pub fn new(settings: DetectSettings) -> Self {
        Self {
            settings,
            pushing: false,
            away_since: None,
            still_since: None,
        }
    }

    /// Whether a push is under way.
    pub fn pushing(&self) -> bool {
        self.pushing
    }

    /// Forgets any push under way (a new plan, the arm stopped).
    pub fn reset(&mut self) {
        self.pushing = false;
        self.away_since = None;
        self.still_since = None;
    }

    fn torque_over(&self, r: &Reading) -> bool {
        self.settings.torque > 0.0 && r.torque.is_some_and(|t| t > self.settings.torque)
    }

    /// Takes one reading.
    pub fn update(&mut self, r: Reading) -> Detection {
        let torque = self.torque_over(&r);
        if !self.pushing {
            if r.deviation > self.settings.deviation || torque {
                let since = *self.away_since.get_or_insert(r.time);
                if torque || r.time - since >= self.settings.dwell {
                    self.pushing = true;
                    self.still_since = None;
                    return Detection::Began { since };
                }
            } else {
                self.away_since = None;
            }
            return Detection::None;
        }
        if r.speed < self.settings.release_speed && !torque {
            let since = *self.still_since.get_or_insert(r.time);
            if r.time - since >= self.settings.release_time {
                self.reset();
                return Detection::Released;
            }
        } else {
            self.still_since = None;
        }
        Detection::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> DetectSettings {
        DetectSettings {
            deviation: 0.1,
            dwell: 0.2,
            torque: 8.0,
            release_speed: 0.05,
            release_time: 0.5,
        }
    }

    fn reading(time: f64, deviation: f64, speed: f64, torque: Option<f64>) -> Reading {
        Reading {
            time,
            deviation,
            speed,
            torque,
        }
    }

    #[test]
    fn a_deviation_must_dwell_and_a_blip_does_not_count() {
        let mut d = Detector::new(settings());
        assert_eq!(d.update(reading(0.0, 0.15, 0.3, None)), Detection::None);
        assert_eq!(d.update(reading(0.1, 0.05, 0.3, None)), Detection::None);
        // The blip reset the clock: 0.19 s away is not enough ...
        assert_eq!(d.update(reading(0.2, 0.15, 0.3, None)), Detection::None);
        assert_eq!(d.update(reading(0.39, 0.2, 0.3, None)), Detection::None);
        // ... 0.2 s is, and the push dates from when the arm first left.
        assert_eq!(
            d.update(reading(0.4, 0.2, 0.3, None)),
            Detection::Began { since: 0.2 }
        );
        assert!(d.pushing());
    }

    #[test]
    fn a_torque_over_threshold_begins_at_once() {
        let mut d = Detector::new(settings());
        assert_eq!(d.update(reading(1.0, 0.0, 0.0, Some(7.9))), Detection::None);
        assert_eq!(
            d.update(reading(1.01, 0.0, 0.0, Some(8.1))),
            Detection::Began { since: 1.01 }
        );
        // Off when the threshold is 0.
        let mut off = Detector::new(DetectSettings {
            torque: 0.0,
            ..settings()
        });
        assert_eq!(
            off.update(reading(1.0, 0.0, 0.0, Some(100.0))),
            Detection::None
        );
    }

    #[test]
    fn release_needs_stillness_for_its_time_and_no_torque() {
        let mut d = Detector::new(settings());
        d.update(reading(0.0, 0.3, 0.0, None));
        assert_eq!(
            d.update(reading(0.2, 0.3, 0.0, None)),
            Detection::Began { since: 0.0 }
        );
        // Still, but the person still presses.
        assert_eq!(d.update(reading(0.3, 0.3, 0.0, Some(9.0))), Detection::None);
        assert_eq!(d.update(reading(0.4, 0.3, 0.0, Some(1.0))), Detection::None);
        // Moving again resets the clock.
        assert_eq!(d.update(reading(0.8, 0.3, 0.2, None)), Detection::None);
        assert_eq!(d.update(reading(1.0, 0.3, 0.01, None)), Detection::None);
        assert_eq!(d.update(reading(1.49, 0.3, 0.01, None)), Detection::None);
        assert_eq!(d.update(reading(1.5, 0.3, 0.01, None)), Detection::Released);
        assert!(!d.pushing());
    }
}
