//! Torque classes, wire status codes, thresholds and the per-bolt light state.
//!
//! Classes are ordered by severity (green < yellow < red), so "the worse class" is `max`.
#![forbid(unsafe_code)]

use std::fmt;

use serde::{Deserialize, Serialize};

use super::calibration::TorqueInterval;

/// Torque class. Its discriminant is an index (confusion matrices), not the wire code: that is
/// [`BoltStatusCode`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BoltClass {
    /// Torque above the green threshold.
    Green = 0,
    /// Between the thresholds.
    Yellow = 1,
    /// Below the red threshold.
    Red = 2,
}

/// Status code on the wire (`hubwatch.BoltStatus.v2`): 1 green, 2 yellow, 3 red, 4 invalid.
/// 0 is "unknown" (no reading), which the classifier never sends, so a zeroed message is never
/// green; the codes are `contract::bolt_status`'s (a test checks they agree).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BoltStatusCode {
    /// Green.
    Green = 1,
    /// Yellow.
    Yellow = 2,
    /// Red.
    Red = 3,
    /// No usable reading; see the reason.
    Invalid = 4,
}

impl BoltStatusCode {
    /// Numeric wire code.
    #[must_use]
    pub fn code(self) -> u32 {
        self as u32
    }

    /// The class, `None` for invalid.
    #[must_use]
    pub fn class(self) -> Option<BoltClass> {
        match self {
            Self::Green => Some(BoltClass::Green),
            Self::Yellow => Some(BoltClass::Yellow),
            Self::Red => Some(BoltClass::Red),
            Self::Invalid => None,
        }
    }
}

impl From<BoltClass> for BoltStatusCode {
    fn from(c: BoltClass) -> Self {
        match c {
            BoltClass::Green => Self::Green,
            BoltClass::Yellow => Self::Yellow,
            BoltClass::Red => Self::Red,
        }
    }
}

impl fmt::Display for BoltStatusCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Green => "green",
            Self::Yellow => "yellow",
            Self::Red => "red",
            Self::Invalid => "invalid",
        })
    }
}

impl fmt::Display for BoltClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        BoltStatusCode::from(*self).fmt(f)
    }
}

/// Torque thresholds, ft-lb (the paper's unit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Thresholds {
    /// Red below this torque, ft-lb (paper: 6).
    pub red_below_ftlb: f64,
    /// Green above this torque, ft-lb (paper: 14).
    pub green_above_ftlb: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            red_below_ftlb: 6.0,
            green_above_ftlb: 14.0,
        }
    }
}

impl Thresholds {
    /// Class of a torque.
    #[must_use]
    pub fn class(&self, torque_ftlb: f64) -> BoltClass {
        if torque_ftlb < self.red_below_ftlb {
            BoltClass::Red
        } else if torque_ftlb > self.green_above_ftlb {
            BoltClass::Green
        } else {
            BoltClass::Yellow
        }
    }

    /// `(nominal, status)` of a torque interval: nominal from T̂, status the worse class over
    /// the interval (the class of its lower end).
    #[must_use]
    pub fn nominal_and_status(&self, t: &TorqueInterval) -> (BoltClass, BoltClass) {
        let nominal = self.class(t.torque_ftlb);
        (nominal, nominal.max(self.class(t.lo_ftlb)))
    }
}

/// Per-bolt state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoltState {
    /// Bolt id.
    pub bolt_id: u32,
    /// Status currently shown (`None` before the first valid reading).
    pub shown: Option<BoltClass>,
    candidate: Option<BoltClass>,
    candidate_count: u32,
    /// Valid readings so far.
    pub n_valid: u64,
    /// Invalid readings so far.
    pub n_invalid: u64,
    /// Reason code of the last invalid reading.
    pub last_reason: u32,
    /// The install-reference factor on this bolt's damping (`None`: not referenced).
    pub reference_factor: Option<f64>,
}

impl BoltState {
    pub(crate) fn new(bolt_id: u32) -> Self {
        Self {
            bolt_id,
            shown: None,
            candidate: None,
            candidate_count: 0,
            n_valid: 0,
            n_invalid: 0,
            last_reason: 0,
            reference_factor: None,
        }
    }

    pub(crate) fn update(&mut self, raw: BoltClass, hysteresis: u32) -> BoltClass {
        match self.shown {
            None => self.shown = Some(raw),
            Some(s) if raw >= s => {
                // Same or worse: show at once, forget any pending improvement.
                self.shown = Some(raw);
                self.candidate = None;
                self.candidate_count = 0;
            }
            Some(_) => {
                if self.candidate == Some(raw) {
                    self.candidate_count += 1;
                } else {
                    self.candidate = Some(raw);
                    self.candidate_count = 1;
                }
                if self.candidate_count > hysteresis {
                    self.shown = Some(raw);
                    self.candidate = None;
                    self.candidate_count = 0;
                }
            }
        }
        self.shown.unwrap_or(raw)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn interval(t: f64, half: f64) -> TorqueInterval {
        TorqueInterval {
            torque_ftlb: t,
            lo_ftlb: t - half,
            hi_ftlb: t + half,
            extrapolated: false,
        }
    }

    #[test]
    fn wire_codes_are_the_contracts_and_zero_is_never_green() {
        use crate::contract::bolt_status as c;
        assert_eq!(BoltStatusCode::Green.code(), c::GREEN);
        assert_eq!(BoltStatusCode::Yellow.code(), c::YELLOW);
        assert_eq!(BoltStatusCode::Red.code(), c::RED);
        assert_eq!(BoltStatusCode::Invalid.code(), c::INVALID);
        assert_eq!(c::UNKNOWN, 0);
        assert_eq!(c::name(0), "unknown");
        let zeroed = crate::contract::BoltStatus::default();
        assert!(!c::is_class(zeroed.status));
        for code in [
            BoltStatusCode::Green,
            BoltStatusCode::Yellow,
            BoltStatusCode::Red,
            BoltStatusCode::Invalid,
        ] {
            assert_eq!(c::name(code.code()), code.to_string());
        }
    }

    #[test]
    fn worse_class_when_straddling() {
        let th = Thresholds::default();
        assert_eq!(
            th.nominal_and_status(&interval(20.0, 2.0)),
            (BoltClass::Green, BoltClass::Green)
        );
        assert_eq!(
            th.nominal_and_status(&interval(15.0, 2.0)),
            (BoltClass::Green, BoltClass::Yellow)
        );
        assert_eq!(
            th.nominal_and_status(&interval(7.0, 2.0)),
            (BoltClass::Yellow, BoltClass::Red)
        );
        assert_eq!(
            th.nominal_and_status(&interval(2.0, 2.0)),
            (BoltClass::Red, BoltClass::Red)
        );
        assert_eq!(th.class(6.0), BoltClass::Yellow);
        assert_eq!(th.class(14.0), BoltClass::Yellow);
    }

    #[test]
    fn hysteresis_escalates_at_once_and_recovers_slowly() {
        let mut s = BoltState::new(1);
        assert_eq!(s.update(BoltClass::Green, 2), BoltClass::Green);
        assert_eq!(s.update(BoltClass::Red, 2), BoltClass::Red);
        assert_eq!(s.update(BoltClass::Green, 2), BoltClass::Red);
        assert_eq!(s.update(BoltClass::Green, 2), BoltClass::Red);
        assert_eq!(s.update(BoltClass::Green, 2), BoltClass::Green);
        let mut s = BoltState::new(1);
        s.update(BoltClass::Red, 0);
        assert_eq!(s.update(BoltClass::Yellow, 0), BoltClass::Yellow);
    }
}
