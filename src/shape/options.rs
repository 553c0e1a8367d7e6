//! Validation of the numeric options of the shape layer ([`CertifyOptions`],
//! [`MeasureOptions`], [`AbrasionOptions`]). Every entry point (`measure`, `hierarchy`,
//! `abrasion_curve`, `abrasion_scales`) calls `validate()` first, so a NaN, zero or absurd value
//! is refused with an [`InvalidOption`] naming the field instead of running for hours or
//! returning NaN.

use super::abrasion::AbrasionOptions;
use super::certify::CertifyOptions;
use super::mass_properties::MeasureOptions;

/// An option value outside its valid range. `field` is the Rust field path (e.g.
/// `certify.rel_tol`); front ends map it to their own option names.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} must be {expected}, got {value}")]
pub struct InvalidOption {
    /// Field path in the options struct.
    pub field: String,
    /// The refused value, as written by `Display`.
    pub value: String,
    /// The valid range in words.
    pub expected: String,
}

impl InvalidOption {
    /// A refusal of `value` for `field`.
    pub fn new(field: &str, value: impl std::fmt::Display, expected: impl Into<String>) -> Self {
        InvalidOption {
            field: field.to_string(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// The same error with `prefix.` in front of the field path.
    pub fn within(mut self, prefix: &str) -> Self {
        self.field = format!("{prefix}.{}", self.field);
        self
    }
}

/// `v` finite and in `[lo, hi]`.
pub fn check_f64(field: &str, v: f64, lo: f64, hi: f64) -> Result<(), InvalidOption> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(InvalidOption::new(
            field,
            v,
            format!("a finite number in [{}, {}]", num(lo), num(hi)),
        ))
    }
}

/// A bound as people write it: `16`, `0`, `1e-12`.
fn num(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e6 {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` in `[lo, hi]`.
pub fn check_usize(field: &str, v: usize, lo: usize, hi: usize) -> Result<(), InvalidOption> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(InvalidOption::new(field, v, format!("in {lo}..={hi}")))
    }
}

/// Smallest relative tolerance accepted anywhere (1000 × the f64 machine epsilon, about 2e-13):
/// below it rounding in the evaluation dominates and refinement cannot terminate.
pub const MIN_REL_TOL: f64 = 1e-12;

/// Largest number of quadrature rings accepted for `max_nlat`.
pub const MAX_NLAT: usize = 1 << 16;

impl CertifyOptions {
    /// `rel_tol` in [1e-12, `max_rel_tol`], `max_rel_tol` ≤ 0.1, `min_delta` in (0, 1],
    /// `init_per_face` ≤ 1024, `max_cells` in 1..=10⁹.
    pub fn validate(&self) -> Result<(), InvalidOption> {
        check_f64("max_rel_tol", self.max_rel_tol, MIN_REL_TOL, 0.1)?;
        check_f64("rel_tol", self.rel_tol, MIN_REL_TOL, self.max_rel_tol)?;
        if !(self.min_delta.is_finite() && self.min_delta > 0.0 && self.min_delta <= 1.0) {
            return Err(InvalidOption::new(
                "min_delta",
                self.min_delta,
                "a finite number in (0, 1] (radians)",
            ));
        }
        check_usize("init_per_face", self.init_per_face, 0, 1024)?;
        check_usize("max_cells", self.max_cells, 1, 1_000_000_000)?;
        Ok(())
    }
}

impl MeasureOptions {
    /// `area_rel_tol` and `mean_curvature_rel_tol` in [1e-12, 1e-2], `curvature_abs_tol` (when set) in [1e-12, 1],
    /// `max_nlat` in 8..=65536.
    pub fn validate(&self) -> Result<(), InvalidOption> {
        check_f64("area_rel_tol", self.area_rel_tol, MIN_REL_TOL, 1e-2)?;
        check_f64(
            "mean_curvature_rel_tol",
            self.mean_curvature_rel_tol,
            MIN_REL_TOL,
            1e-2,
        )?;
        if let Some(t) = self.curvature_abs_tol {
            check_f64("curvature_abs_tol", t, MIN_REL_TOL, 1.0)?;
        }
        check_usize("max_nlat", self.max_nlat, 8, MAX_NLAT)?;
        Ok(())
    }
}

impl AbrasionOptions {
    /// `certify` as [`CertifyOptions::validate`], `area_rel_tol` in [1e-12, 1e-2], `max_nlat`
    /// in 8..=65536.
    pub fn validate(&self) -> Result<(), InvalidOption> {
        self.certify.validate().map_err(|e| e.within("certify"))?;
        check_f64("area_rel_tol", self.area_rel_tol, MIN_REL_TOL, 1e-2)?;
        check_usize("max_nlat", self.max_nlat, 8, MAX_NLAT)?;
        Ok(())
    }
}

/// The wear coefficient k of Eq. 13: finite and positive.
pub fn check_wear_coefficient(k: f64) -> Result<(), InvalidOption> {
    if k.is_finite() && k > 0.0 {
        Ok(())
    } else {
        Err(InvalidOption::new(
            "k",
            k,
            "a finite positive number (1/length)",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_name_their_field() {
        assert!(CertifyOptions::default().validate().is_ok());
        assert!(MeasureOptions::default().validate().is_ok());
        assert!(AbrasionOptions::default().validate().is_ok());
        for bad in [f64::NAN, 0.0, -1e-6, f64::INFINITY, 1e-13, 0.5] {
            let mut a = AbrasionOptions::default();
            a.certify.rel_tol = bad;
            let e = a.validate().unwrap_err();
            assert_eq!(e.field, "certify.rel_tol", "{bad}");
            let m = MeasureOptions {
                area_rel_tol: bad,
                ..Default::default()
            };
            assert_eq!(m.validate().unwrap_err().field, "area_rel_tol", "{bad}");
        }
        let c = CertifyOptions {
            max_cells: 0,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().field, "max_cells");
        assert!(check_wear_coefficient(f64::NAN).is_err());
        assert!(check_wear_coefficient(0.05).is_ok());
    }
}
