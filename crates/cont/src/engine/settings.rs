//! The continuation's settings: steps, tolerances, bounds and scales.

use super::*;

/// Continuation settings (scaled arclength units unless stated).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Settings {
    /// First step length.
    pub ds: f64,
    /// Smallest step length before giving up.
    pub ds_min: f64,
    /// Largest step length.
    pub ds_max: f64,
    /// Lower bound of `lambda` (unscaled).
    #[cfg_attr(feature = "serde", serde(with = "unbounded"))]
    pub lambda_min: f64,
    /// Upper bound of `lambda` (unscaled).
    #[cfg_attr(feature = "serde", serde(with = "unbounded"))]
    pub lambda_max: f64,
    /// Largest number of steps.
    pub max_steps: usize,
    /// Corrector converged when the scaled Newton step's max-norm is below this.
    pub tolerance: f64,
    /// Corrector iterations before a step counts as failed.
    pub max_corrector_iterations: usize,
    /// Largest angle between successive tangents (rad).
    pub max_angle: f64,
    /// Largest change of the scaled `lambda` in one corrector iteration (the whole Newton step
    /// is shortened to respect it); infinite by default. Useful next to a branch point, where
    /// the first bordered system is nearly singular in the `lambda` direction.
    #[cfg_attr(feature = "serde", serde(with = "unbounded"))]
    pub max_lambda_step: f64,
    /// Scale of `u` in the arclength.
    pub u_scale: f64,
    /// Scale of `lambda` in the arclength.
    pub lambda_scale: f64,
}

/// A bound that may be infinite, in JSON: a number, or `"inf"` / `"-inf"` (JSON has no
/// infinity).
#[cfg(feature = "serde")]
mod unbounded {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        match *v {
            f64::INFINITY => s.serialize_str("inf"),
            f64::NEG_INFINITY => s.serialize_str("-inf"),
            x => s.serialize_f64(x),
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Bound {
        Number(f64),
        Text(String),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Bound::deserialize(d)? {
            Bound::Number(x) => Ok(x),
            Bound::Text(t) if t == "inf" => Ok(f64::INFINITY),
            Bound::Text(t) if t == "-inf" => Ok(f64::NEG_INFINITY),
            Bound::Text(t) => Err(serde::de::Error::custom(format!(
                "invalid bound `{t}`: must be a number, \"inf\" or \"-inf\""
            ))),
        }
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            ds: 0.1,
            ds_min: 1e-8,
            ds_max: 1.0,
            lambda_min: f64::NEG_INFINITY,
            lambda_max: f64::INFINITY,
            max_steps: 10_000,
            tolerance: 1e-10,
            max_corrector_iterations: 8,
            max_angle: 0.35,
            max_lambda_step: f64::INFINITY,
            u_scale: 1.0,
            lambda_scale: 1.0,
        }
    }
}

impl Settings {
    /// Scaled coordinates `w = (u / u_scale, lambda / lambda_scale)` of `(u, lambda)`: the
    /// space of the arclength.
    pub fn scaled(&self, u: &[f64], lambda: f64) -> Vec<f64> {
        let mut w: Vec<f64> = u.iter().map(|x| x / self.u_scale).collect();
        w.push(lambda / self.lambda_scale);
        w
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`ContError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<(), ContError> {
        let pos = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ContError::InvalidSetting {
                    field,
                    value: v.to_string(),
                    allowed: "a finite number > 0".into(),
                })
            }
        };
        pos("ds", self.ds)?;
        pos("ds_min", self.ds_min)?;
        pos("ds_max", self.ds_max)?;
        pos("tolerance", self.tolerance)?;
        pos("max_angle", self.max_angle)?;
        pos("u_scale", self.u_scale)?;
        pos("lambda_scale", self.lambda_scale)?;
        if !(self.ds_min <= self.ds && self.ds <= self.ds_max) {
            return Err(ContError::InvalidSetting {
                field: "ds",
                value: self.ds.to_string(),
                allowed: format!(
                    "between ds_min = {} and ds_max = {}",
                    self.ds_min, self.ds_max
                ),
            });
        }
        if self.lambda_min.is_nan()
            || self.lambda_max.is_nan()
            || self.lambda_min >= self.lambda_max
        {
            return Err(ContError::InvalidSetting {
                field: "lambda_min",
                value: self.lambda_min.to_string(),
                allowed: format!("less than lambda_max = {}", self.lambda_max),
            });
        }
        if self.max_corrector_iterations == 0 {
            return Err(ContError::InvalidSetting {
                field: "max_corrector_iterations",
                value: "0".into(),
                allowed: ">= 1".into(),
            });
        }
        Ok(())
    }
}
