//! Range checks of numeric parameters, shared by every parameter type (the
//! sampler, the material, the solver, the experiment), so that every input
//! follows one rule: NaN and infinity are refused everywhere, and a refusal
//! names the parameter, its value and the valid range in the same words.

use crate::error::{Error, Result};
use std::fmt;

/// One end of a [`Range`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// The end value belongs to the range.
    Closed(f64),
    /// The end value does not; `Open(f64::INFINITY)` leaves the range unbounded.
    Open(f64),
}

/// An interval of finite values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub lo: End,
    pub hi: End,
}

impl Range {
    /// `(0, inf)`.
    pub const POSITIVE: Range = Range {
        lo: End::Open(0.0),
        hi: End::Open(f64::INFINITY),
    };
    /// `[0, inf)`.
    pub const NON_NEGATIVE: Range = Range {
        lo: End::Closed(0.0),
        hi: End::Open(f64::INFINITY),
    };

    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Range {
            lo: End::Closed(lo),
            hi: End::Closed(hi),
        }
    }
    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Self {
        Range {
            lo: End::Open(lo),
            hi: End::Open(hi),
        }
    }
    /// `(lo, hi]`.
    pub const fn open_closed(lo: f64, hi: f64) -> Self {
        Range {
            lo: End::Open(lo),
            hi: End::Closed(hi),
        }
    }
    /// `[lo, hi)`.
    pub const fn closed_open(lo: f64, hi: f64) -> Self {
        Range {
            lo: End::Closed(lo),
            hi: End::Open(hi),
        }
    }
    /// `[lo, inf)`.
    pub const fn at_least(lo: f64) -> Self {
        Range::closed_open(lo, f64::INFINITY)
    }

    /// Whether `v` is finite and inside the range.
    pub fn contains(&self, v: f64) -> bool {
        let above = match self.lo {
            End::Closed(a) => v >= a,
            End::Open(a) => v > a,
        };
        let below = match self.hi {
            End::Closed(b) => v <= b,
            End::Open(b) => v < b,
        };
        v.is_finite() && above && below
    }
}

/// A number as a person writes it, exact (the shortest form that reads back
/// as the same `f64`): `0.5`, `1e-6`, `1e9`, `inf`, `NaN`.
pub fn number(v: f64) -> String {
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (open, a) = match self.lo {
            End::Closed(a) => ('[', a),
            End::Open(a) => ('(', a),
        };
        let (close, b) = match self.hi {
            End::Closed(b) => (']', b),
            End::Open(b) => (')', b),
        };
        write!(f, "{open}{}, {}{close}", number(a), number(b))
    }
}

/// Refuse `v` unless it is finite and in `range`; the error names `name`.
pub fn check(name: &'static str, v: f64, range: Range) -> Result<()> {
    check_noted(name, v, range, "")
}

/// [`check`] with a note after the range (a unit, a reason).
pub fn check_noted(name: &'static str, v: f64, range: Range, note: &str) -> Result<()> {
    if range.contains(v) {
        Ok(())
    } else if note.is_empty() {
        Err(Error::invalid(name, number(v), range.to_string()))
    } else {
        Err(Error::invalid(name, number(v), format!("{range} {note}")))
    }
}

/// [`check`] for an optional value: `None` passes.
pub fn check_opt(name: &'static str, v: Option<f64>, range: Range) -> Result<()> {
    v.map_or(Ok(()), |v| check(name, v, range))
}

/// [`check`] for every entry of a list; the error gives the entry's index.
pub fn check_each(name: &'static str, values: &[f64], range: Range, note: &str) -> Result<()> {
    for (k, &v) in values.iter().enumerate() {
        if !range.contains(v) {
            return Err(Error::invalid(
                name,
                format!("{} (entry {k})", number(v)),
                format!("{range}{}{note}", if note.is_empty() { "" } else { " " }),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_values_are_refused_by_every_range() {
        for r in [
            Range::POSITIVE,
            Range::NON_NEGATIVE,
            Range::at_least(1.0),
            Range::closed(-1.0, 1.0),
            Range::open(f64::NEG_INFINITY, f64::INFINITY),
        ] {
            for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                assert!(!r.contains(v), "{r} contains {v}");
                assert!(check("x", v, r).is_err());
            }
        }
    }

    #[test]
    fn ends_and_messages() {
        let r = Range::open_closed(0.0, 0.5);
        assert!(!r.contains(0.0) && r.contains(0.5) && !r.contains(0.5000001));
        assert!(Range::closed_open(0.0, 1.0).contains(0.0));
        assert!(!Range::closed_open(0.0, 1.0).contains(1.0));
        assert_eq!(r.to_string(), "(0, 0.5]");
        assert_eq!(Range::closed(1e-9, 1e9).to_string(), "[1e-9, 1e9]");
        assert_eq!(Range::POSITIVE.to_string(), "(0, inf)");
        let e = check_noted("wall_speed", -1.0, Range::POSITIVE, "m/s")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "invalid parameter `wall_speed` = -1: must be in (0, inf) m/s"
        );
        let e = check_each("s", &[0.1, -0.2], Range::NON_NEGATIVE, "")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`s` = -0.2 (entry 1)") && e.ends_with("[0, inf)"),
            "{e}"
        );
    }
}
