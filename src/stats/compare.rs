//! Comparing two populations: descriptor distributions and two-sample Kolmogorov–Smirnov tests
//! (statistic and p-value from statrs: exact (Schröer & Trenkler 1995) when n·m ≤ 10 000, else
//! Kolmogorov's asymptotic distribution with n·m/(n + m)).

use super::StatsError;
use super::descriptors::{GridMeasurer, describe, descriptor_names};
use crate::math::ShCoeffs;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use statrs::stats_tests::NaNPolicy;
use statrs::stats_tests::ks_test::{KSTwoSampleAlternativeMethod, ks_twosample};
use std::collections::BTreeMap;

/// Descriptor values of a population: `values[k][i]` is descriptor `names[k]` of particle i.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PopulationDescriptors {
    /// Descriptor names, in order.
    pub names: Vec<String>,
    /// `values[k]`: descriptor `names[k]` of every particle.
    pub values: Vec<Vec<f64>>,
}

impl PopulationDescriptors {
    /// Values of the descriptor `name`, if present.
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|k| self.values[k].as_slice())
    }
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.values.first().map_or(0, |v| v.len())
    }
    /// No particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Descriptors of every particle (in parallel; degrees may differ: the names common to all are
/// kept). `labels` name particles in errors.
pub fn describe_population(
    particles: &[ShCoeffs],
    labels: &[String],
) -> Result<PopulationDescriptors, StatsError> {
    if particles.is_empty() {
        return Err(StatsError::EmptyPopulation(
            "no particles to describe".into(),
        ));
    }
    let mut measurers = BTreeMap::new();
    for c in particles {
        if let std::collections::btree_map::Entry::Vacant(e) = measurers.entry(c.degree()) {
            e.insert(GridMeasurer::new(c.degree())?);
        }
    }
    let rows: Vec<Result<_, StatsError>> = particles
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            describe(&measurers[&c.degree()], c).map_err(|e| StatsError::InvalidParticle {
                what: labels
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| format!("particle {}", i + 1)),
                msg: e.to_string(),
            })
        })
        .collect();
    let dmin = *measurers.keys().next().unwrap_or(&0);
    let names = descriptor_names(dmin);
    let mut values = vec![Vec::with_capacity(particles.len()); names.len()];
    for r in rows {
        let d = r?;
        for (k, n) in names.iter().enumerate() {
            values[k].push(d.get(n).unwrap_or(f64::NAN));
        }
    }
    Ok(PopulationDescriptors { names, values })
}

/// One line of a comparison.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct KsRow {
    /// Descriptor name.
    pub descriptor: String,
    /// Size of population A.
    pub n_a: usize,
    /// Size of population B.
    pub n_b: usize,
    /// Mean of A.
    pub mean_a: f64,
    /// Mean of B.
    pub mean_b: f64,
    /// Sample standard deviation of A.
    pub sd_a: f64,
    /// Sample standard deviation of B.
    pub sd_b: f64,
    /// Two-sample Kolmogorov–Smirnov distance D = sup |F_A − F_B|.
    pub ks_statistic: f64,
    /// Two-sided KS p-value (exact for small samples).
    pub p_value: f64,
}

/// Mean and sample standard deviation.
pub(crate) fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (
        m,
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt(),
    )
}

/// Two-sample KS statistic and p-value.
pub fn ks(a: &[f64], b: &[f64]) -> Result<(f64, f64), StatsError> {
    let method = if a.len() * b.len() <= 10_000 {
        KSTwoSampleAlternativeMethod::TwoSidedExact
    } else {
        KSTwoSampleAlternativeMethod::TwoSidedAsymptotic
    };
    ks_twosample(a.to_vec(), b.to_vec(), method, NaNPolicy::Error)
        .map_err(|e| StatsError::Invalid(format!("KS test: {e}")))
}

/// KS test of every descriptor the two populations share.
pub fn compare(
    a: &PopulationDescriptors,
    b: &PopulationDescriptors,
) -> Result<Vec<KsRow>, StatsError> {
    let mut rows = Vec::new();
    for (k, name) in a.names.iter().enumerate() {
        let Some(vb) = b.get(name) else { continue };
        let va = &a.values[k];
        let (ks_statistic, p_value) = ks(va, vb)?;
        let (mean_a, sd_a) = mean_sd(va);
        let (mean_b, sd_b) = mean_sd(vb);
        rows.push(KsRow {
            descriptor: name.clone(),
            n_a: va.len(),
            n_b: vb.len(),
            mean_a,
            mean_b,
            sd_a,
            sd_b,
            ks_statistic,
            p_value,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ks_of_identical_and_shifted_samples() {
        let a: Vec<f64> = (0..300).map(|i| i as f64 / 300.0).collect();
        let b: Vec<f64> = (0..200).map(|i| (i as f64 + 0.5) / 200.0).collect();
        let (d, p) = ks(&a, &b).unwrap();
        assert!(d < 0.02 && p > 0.9, "{d} {p}");
        let c: Vec<f64> = b.iter().map(|v| v + 0.3).collect();
        let (d, p) = ks(&a, &c).unwrap();
        assert!(d > 0.25 && p < 1e-6, "{d} {p}");
    }
}
