//! Checking numeric options before anything runs: every time, length, speed and ratio must be
//! finite and inside a stated range, so that nothing later (`Duration::from_secs_f64`, a
//! `clamp` bound, a grid size) can panic or run forever on what the user typed.

use std::time::Duration;

use super::CliError;

/// One year, the longest run or wait any option allows, s.
pub const MAX_SECONDS: f64 = 365.0 * 24.0 * 3600.0;

/// The allowed values of one option.
#[derive(Debug, Clone, Copy)]
pub struct Bound {
    /// The option, as the user types it (`--duration`).
    pub option: &'static str,
    /// Lower end.
    pub min: f64,
    /// Whether `min` itself is allowed.
    pub min_inclusive: bool,
    /// Upper end.
    pub max: f64,
    /// Whether `max` itself is allowed.
    pub max_inclusive: bool,
    /// Unit for the message (" s", " mm"), or "".
    pub unit: &'static str,
}

impl Bound {
    /// More than `min` and at most `max`.
    pub const fn positive(option: &'static str, max: f64, unit: &'static str) -> Self {
        Self {
            option,
            min: 0.0,
            min_inclusive: false,
            max,
            max_inclusive: true,
            unit,
        }
    }

    /// From `min` to `max`, both allowed.
    pub const fn closed(option: &'static str, min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            option,
            min,
            min_inclusive: true,
            max,
            max_inclusive: true,
            unit,
        }
    }

    /// `v` if it is allowed, else a sentence saying what is.
    pub fn check(&self, v: f64) -> Result<f64, CliError> {
        let above = if self.min_inclusive {
            v >= self.min
        } else {
            v > self.min
        };
        let below = if self.max_inclusive {
            v <= self.max
        } else {
            v < self.max
        };
        if v.is_finite() && above && below {
            return Ok(v);
        }
        let lower = if self.min_inclusive {
            "at least"
        } else {
            "more than"
        };
        let upper = if self.max_inclusive {
            "at most"
        } else {
            "less than"
        };
        Err(CliError::Other(format!(
            "{} must be {lower} {}{u} and {upper} {}{u}, got {v}",
            self.option,
            self.min,
            self.max,
            u = self.unit,
        )))
    }

    /// [`Bound::check`] for a number of seconds.
    pub fn seconds(&self, v: f64) -> Result<Duration, CliError> {
        self.check(v).map(Duration::from_secs_f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_non_finite_or_outside_value_is_a_sentence() {
        let b = Bound::positive("--duration", MAX_SECONDS, " s");
        for bad in [
            0.0,
            -1.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e20,
            1e300,
        ] {
            let e = b.seconds(bad).unwrap_err().to_string();
            assert!(
                e.starts_with("--duration must be more than 0 s and at most 31536000 s, got"),
                "{e}"
            );
        }
        assert_eq!(b.seconds(2.5).unwrap(), Duration::from_millis(2500));
        assert_eq!(b.seconds(MAX_SECONDS).unwrap().as_secs(), 31_536_000);
        let r = Bound {
            max_inclusive: false,
            ..Bound::positive("--thesis-threshold", 1.0, "")
        };
        assert!(r.check(1.0).is_err() && r.check(0.95).is_ok());
        assert!(r
            .check(1.0)
            .unwrap_err()
            .to_string()
            .contains("less than 1"));
    }
}
