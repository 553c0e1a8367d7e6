//! Calibrated two-sample validation of a model against its source population.
//!
//! * per descriptor: KS D and p ([`super::compare`]), the offset of the means in standard errors
//!   of the second population's mean, the ratio of the standard deviations, and the **median D a
//!   perfect model would show at the same sizes**: the two populations pooled and split at random
//!   into groups of the same sizes (permutation reference; under exchangeability this is exactly
//!   what a model drawing from the source's own distribution gives);
//! * on the vector of descriptors (each standardised by the pooled sd): the energy distance of
//!   Székely & Rizzo (2004, *InterStat*; 2013, *J. Stat. Plan. Inference* 143:1249),
//!   E = 2 E|X − Y| − E|X − X'| − E|Y − Y'|, with a permutation p-value and the permutation
//!   median as the perfect-model reference.

use super::StatsError;
use super::compare::{PopulationDescriptors, ks, mean_sd};
use super::rng::Stream;
use serde::{Deserialize, Serialize};

/// Descriptors used by the multivariate test: all shared ones except `area_volume_ratio`
/// (exactly 1/sphericity, no extra information).
pub fn test_descriptors(a: &PopulationDescriptors, b: &PopulationDescriptors) -> Vec<String> {
    a.names
        .iter()
        .filter(|n| *n != "area_volume_ratio" && b.get(n).is_some())
        .cloned()
        .collect()
}

/// The check of one descriptor.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DescriptorCheck {
    /// Descriptor name.
    pub descriptor: String,
    /// KS distance D between samples and source.
    pub ks_statistic: f64,
    /// KS p-value.
    pub p_value: f64,
    /// Median KS D over random splits of the pooled populations into the same sizes.
    pub perfect_model_d: f64,
    /// (mean A − mean B) / (sd B / √n_B).
    pub mean_offset_se: f64,
    /// sd A / sd B.
    pub sd_ratio: f64,
}

/// Energy-distance two-sample test on the standardised descriptor vectors (Székely & Rizzo), permutation p-value.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EnergyTest {
    /// Descriptors in the vector.
    pub descriptors: Vec<String>,
    /// Energy statistic E.
    pub statistic: f64,
    /// Permutation p-value.
    pub p_value: f64,
    /// Permutations used.
    pub permutations: usize,
    /// Median of the permutation distribution (what a perfect model shows).
    pub perfect_model_statistic: f64,
}

/// Calibrated validation of samples (A) against a source (B).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Validation {
    /// Size of A.
    pub n_a: usize,
    /// Size of B.
    pub n_b: usize,
    /// One check per descriptor.
    pub descriptors: Vec<DescriptorCheck>,
    /// The multivariate test.
    pub energy: EnergyTest,
}

fn shuffle(idx: &mut [usize], s: &mut Stream) {
    for i in (1..idx.len()).rev() {
        let j = ((s.uniform() * (i + 1) as f64) as usize).min(i);
        idx.swap(i, j);
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Energy distance between the rows `0..na` and `na..` of the pooled distance matrix `d`.
fn energy_of(d: &[f64], n: usize, group_a: &[bool]) -> f64 {
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let row = &d[i * n..(i + 1) * n];
        let gi = group_a[i];
        for (j, &dij) in row.iter().enumerate().skip(i + 1) {
            match (gi, group_a[j]) {
                (true, true) => saa += dij,
                (false, false) => sbb += dij,
                _ => sab += dij,
            }
        }
    }
    let na = group_a.iter().filter(|g| **g).count() as f64;
    let nb = n as f64 - na;
    2.0 * sab / (na * nb) - 2.0 * saa / (na * na) - 2.0 * sbb / (nb * nb)
}

/// Energy two-sample test on the named descriptors, standardised by the pooled sd.
pub fn energy_test(
    a: &PopulationDescriptors,
    b: &PopulationDescriptors,
    names: &[String],
    permutations: usize,
    seed: u64,
) -> Result<EnergyTest, StatsError> {
    let (na, nb) = (a.len(), b.len());
    if na < 2 || nb < 2 {
        return Err(StatsError::TooFew {
            got: na.min(nb),
            need: 2,
            what: "an energy two-sample test".into(),
        });
    }
    let n = na + nb;
    let mut cols = Vec::with_capacity(names.len());
    for nm in names {
        let (Some(va), Some(vb)) = (a.get(nm), b.get(nm)) else {
            return Err(StatsError::Invalid(format!("descriptor {nm} missing")));
        };
        let pooled: Vec<f64> = va.iter().chain(vb).copied().collect();
        if pooled.iter().any(|v| !v.is_finite()) {
            return Err(StatsError::Invalid(format!(
                "descriptor {nm} has non-finite values"
            )));
        }
        let (m, sd) = mean_sd(&pooled);
        let sd = if sd > 0.0 { sd } else { 1.0 };
        cols.push(pooled.iter().map(|v| (v - m) / sd).collect::<Vec<f64>>());
    }
    let mut d = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            let s: f64 = cols.iter().map(|c| (c[i] - c[j]).powi(2)).sum();
            d[i * n + j] = s.sqrt();
            d[j * n + i] = d[i * n + j];
        }
    }
    let mut group: Vec<bool> = (0..n).map(|i| i < na).collect();
    let statistic = energy_of(&d, n, &group);
    let mut st = Stream::new(seed, 0x0e4e_7e57);
    let mut idx: Vec<usize> = (0..n).collect();
    let mut null = Vec::with_capacity(permutations);
    let mut ge = 0usize;
    for _ in 0..permutations {
        shuffle(&mut idx, &mut st);
        for (k, &i) in idx.iter().enumerate() {
            group[i] = k < na;
        }
        let e = energy_of(&d, n, &group);
        if e >= statistic {
            ge += 1;
        }
        null.push(e);
    }
    Ok(EnergyTest {
        descriptors: names.to_vec(),
        statistic,
        p_value: (ge + 1) as f64 / (permutations + 1) as f64,
        permutations,
        perfect_model_statistic: median(null),
    })
}

/// Median KS D of random splits of the pooled `a ∪ b` into groups of sizes |a| and |b|.
pub fn perfect_model_ks(a: &[f64], b: &[f64], reps: usize, seed: u64) -> Result<f64, StatsError> {
    let pooled: Vec<f64> = a.iter().chain(b).copied().collect();
    let mut st = Stream::new(seed, 0x0005_d5d5);
    let mut idx: Vec<usize> = (0..pooled.len()).collect();
    let mut ds = Vec::with_capacity(reps);
    for _ in 0..reps {
        shuffle(&mut idx, &mut st);
        let x: Vec<f64> = idx[..a.len()].iter().map(|&i| pooled[i]).collect();
        let y: Vec<f64> = idx[a.len()..].iter().map(|&i| pooled[i]).collect();
        ds.push(ks(&x, &y)?.0);
    }
    Ok(median(ds))
}

/// Full validation of population `a` (e.g. samples) against `b` (e.g. the source).
pub fn validate(
    a: &PopulationDescriptors,
    b: &PopulationDescriptors,
    permutations: usize,
    seed: u64,
) -> Result<Validation, StatsError> {
    let names = test_descriptors(a, b);
    let mut descriptors = Vec::with_capacity(names.len());
    for nm in &names {
        let (va, vb) = (a.get(nm).unwrap_or(&[]), b.get(nm).unwrap_or(&[]));
        let (d, p) = ks(va, vb)?;
        let (ma, sa) = mean_sd(va);
        let (mb, sb) = mean_sd(vb);
        descriptors.push(DescriptorCheck {
            descriptor: nm.clone(),
            ks_statistic: d,
            p_value: p,
            perfect_model_d: perfect_model_ks(va, vb, permutations.clamp(20, 200), seed)?,
            mean_offset_se: if sb > 0.0 {
                (ma - mb) / (sb / (vb.len() as f64).sqrt())
            } else {
                0.0
            },
            sd_ratio: if sb > 0.0 { sa / sb } else { f64::NAN },
        });
    }
    let energy = energy_test(a, b, &names, permutations, seed)?;
    Ok(Validation {
        n_a: a.len(),
        n_b: b.len(),
        descriptors,
        energy,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pop(rows: Vec<[f64; 2]>) -> PopulationDescriptors {
        PopulationDescriptors {
            names: vec!["x".into(), "y".into()],
            values: vec![
                rows.iter().map(|r| r[0]).collect(),
                rows.iter().map(|r| r[1]).collect(),
            ],
        }
    }

    #[test]
    fn energy_test_is_calibrated_and_has_power() {
        // Same distribution: p-values of repeated tests spread over (0, 1); a correlation change
        // that leaves both marginals alone is detected.
        let mut st = Stream::new(11, 0);
        let mut draw = |n: usize, rho: f64| {
            pop((0..n)
                .map(|_| {
                    let (u, v) = (st.normal(), st.normal());
                    [u, rho * u + (1.0 - rho * rho).sqrt() * v]
                })
                .collect())
        };
        let names = vec!["x".to_string(), "y".to_string()];
        let mut small = 0;
        for k in 0..20 {
            let (a, b) = (draw(60, 0.8), draw(40, 0.8));
            let t = energy_test(&a, &b, &names, 99, k).unwrap();
            if t.p_value < 0.05 {
                small += 1;
            }
        }
        assert!(small <= 4, "{small} of 20 null tests had p < 0.05");
        let (a, b) = (draw(200, 0.8), draw(200, -0.8));
        let t = energy_test(&a, &b, &names, 199, 1).unwrap();
        assert!(t.p_value < 0.01, "p = {}", t.p_value);
        let v = validate(&a, &b, 49, 1).unwrap();
        // Marginals equal: KS does not see it; the perfect-model D is ≈ 0.83·√(2/200).
        assert!(v.descriptors.iter().all(|r| r.p_value > 0.001));
        let ref_d = 0.83 * (2.0f64 / 200.0).sqrt();
        for r in &v.descriptors {
            assert!((r.perfect_model_d - ref_d).abs() < 0.3 * ref_d, "{r:?}");
        }
    }
}
