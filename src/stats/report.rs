//! Model selection for a population: every model fitted, sampled and validated against the
//! population itself ([`super::validate`]), ranked, with the reasons a model fails.

use super::StatsError;
use super::compare::{PopulationDescriptors, describe_population};
use super::fingerprint::{BuildOptions, build};
use super::models::{MarginalKind, ModelKind, ModelOptions};
use super::sample::{SampleOptions, Source, sample};
use super::validate::{Validation, validate};
use crate::math::ShCoeffs;
use serde::{Deserialize, Serialize};

/// One candidate model's result.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelResult {
    /// Model name ([`super::models::Model::name`]).
    pub model: String,
    /// Samples drawn (0 if the model could not be sampled).
    pub samples: usize,
    /// Fraction of draws rejected as invalid.
    pub invalid_rate: f64,
    /// Validation of the samples against the population.
    pub validation: Validation,
    /// Descriptors whose KS p is below the level, with the direction of the mean offset.
    pub failures: Vec<String>,
    /// One-line verdict.
    pub verdict: String,
    /// Why a failing model fails, from how it is built (empty when it passes).
    #[serde(default)]
    pub reason: String,
}

/// The model-selection report of [`select_model`].
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SelectionReport {
    /// Number of particles in the population.
    pub population: usize,
    /// Degree of the fingerprints.
    pub degree: usize,
    /// Level of the KS tests.
    pub alpha: f64,
    /// One result per candidate model.
    pub results: Vec<ModelResult>,
    /// Which model to use, and why.
    #[serde(default)]
    pub advice: String,
    /// Name of the best model.
    pub best: String,
}

fn what(descriptor: &str) -> &'static str {
    match descriptor {
        "equivalent_radius" => "size",
        "elongation" | "flatness" => "form (principal-axis ratios)",
        "sphericity" => "sphericity (area at given volume: how much roughness and where)",
        d if d.starts_with("power_n") => "roughness spectrum (power per degree)",
        _ => "other",
    }
}

/// KS p of the samples' descriptor `name` against the source's after moving the samples' mean
/// onto the source's: what is left when the bias of the mean is taken out (the spread and shape
/// of the distribution).
fn mean_corrected_p(
    samples: &PopulationDescriptors,
    source: &PopulationDescriptors,
    name: &str,
) -> Option<f64> {
    let (a, b) = (samples.get(name)?, source.get(name)?);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let shift = mean(b) - mean(a);
    let moved: Vec<f64> = a.iter().map(|v| v + shift).collect();
    super::compare::ks(&moved, b).ok().map(|r| r.1)
}

fn explain(
    v: &Validation,
    alpha: f64,
    samples: &PopulationDescriptors,
    source: &PopulationDescriptors,
) -> (Vec<String>, String) {
    let mut fails = Vec::new();
    let mut kinds: Vec<&str> = Vec::new();
    for r in &v.descriptors {
        if r.p_value < alpha {
            let moved =
                mean_corrected_p(samples, source, &r.descriptor).map_or_else(String::new, |p| {
                    format!(
                        "; with its mean moved onto the source's, KS p = {p:.1e}{}",
                        if p < alpha {
                            ": the spread fails, not only the mean"
                        } else {
                            ": the mean alone fails"
                        }
                    )
                });
            fails.push(format!(
                "{} (D = {:.3}, perfect model ≈ {:.3}; mean {} by {:.1} se, sd ratio {:.2}{moved})",
                r.descriptor,
                r.ks_statistic,
                r.perfect_model_d,
                if r.mean_offset_se < 0.0 {
                    "low"
                } else {
                    "high"
                },
                r.mean_offset_se.abs(),
                r.sd_ratio
            ));
            let k = what(&r.descriptor);
            if !kinds.contains(&k) {
                kinds.push(k);
            }
        }
    }
    let verdict = if kinds.is_empty() && v.energy.p_value >= alpha {
        "reproduces every descriptor and their joint distribution".to_string()
    } else if kinds.is_empty() {
        format!(
            "every descriptor alone passes, their joint distribution does not (energy p = {:.2e})",
            v.energy.p_value
        )
    } else {
        format!("fails on {}", kinds.join("; "))
    };
    (fails, verdict)
}

/// Why a model of this kind fails, from its construction, given the descriptors it fails.
fn reason(model: &str, failures: &[String]) -> String {
    if failures.is_empty() {
        return String::new();
    }
    let fails = |d: &str| failures.iter().any(|f| f.starts_with(d));
    let rough = fails("power_n") || fails("sphericity");
    let mut why = Vec::new();
    if model.starts_with("independent") || model == "pca" {
        if rough {
            why.push(
                "it has no per-particle roughness: the power S_n of a degree is a sum of 2n + 1 \
                 drawn coefficients squared, which concentrates at its mean (relative sd about \
                 √(2/(2n + 1))), so every sample is about equally rough while real grains differ \
                 by a factor ≈ 1.8 (band sd ratios far below 1); and its high-degree phases \
                 spread the roughness evenly over the surface, which has more area than the \
                 patchy roughness of real grains at the same power, so sphericity comes out low \
                 (the copula models ln S_n per particle and modulates the roughness by a \
                 calibrated envelope; neither fits into a per-coefficient or a single Gaussian \
                 model)",
            );
            let spread = |d: &str| {
                failures
                    .iter()
                    .any(|f| f.starts_with(d) && f.contains("the spread fails"))
            };
            if spread("sphericity") {
                why.push(
                    "removing the bias of its mean would not be enough: sphericity still fails \
                     with the samples' mean moved onto the source's, because the samples are all \
                     about equally rough (sd ratio well below 1), which an envelope on the \
                     phases cannot widen",
                );
            }
        }
        if fails("elongation") || fails("flatness") {
            why.push(if model == "pca" {
                "the principal-axis ratios are non-linear in the coefficients, so a Gaussian \
                 with the source's covariance does not carry their spread (the copula draws \
                 them as variables and stretches each draw to them)"
            } else {
                "coefficients drawn independently lose the correlations that make the \
                 principal-axis ratios (flat grains have aligned even-degree terms)"
            });
        }
        if fails("equivalent_radius") {
            why.push("its size is drawn independently of the shape");
        }
    } else if model == "copula" {
        why.push(
            "the default model misses here: see docs/fingerprints.md (Limits) and compare with \
             split halves (examples/fingerprint_validation.rs)",
        );
    }
    why.join("; ")
}

/// Fit the independent (empirical and normal marginals), PCA and copula models with the options
/// of `base`, draw `count` samples of each and validate them against the population.
pub fn select_model(
    particles: &[ShCoeffs],
    names: &[String],
    base: &BuildOptions,
    count: usize,
    seed: u64,
    alpha: f64,
    permutations: usize,
) -> Result<SelectionReport, StatsError> {
    let candidates = [
        (ModelKind::Independent, MarginalKind::Empirical),
        (ModelKind::Independent, MarginalKind::Normal),
        (ModelKind::Pca, MarginalKind::Empirical),
        (ModelKind::Copula, MarginalKind::Empirical),
    ];
    let mut source: Option<PopulationDescriptors> = None;
    let mut results = Vec::new();
    let mut degree = 0;
    for (kind, marginal) in candidates {
        let opts = BuildOptions {
            fit: ModelOptions {
                kind,
                marginal,
                ..base.fit
            },
            ..base.clone()
        };
        let fp = build(particles, names, &opts)?;
        degree = fp.degree;
        if source.is_none() {
            let trunc: Vec<ShCoeffs> = particles
                .iter()
                .map(|c| c.truncated(fp.degree))
                .collect::<Result<_, _>>()?;
            source = Some(describe_population(&trunc, names)?);
        }
        let src = source.as_ref().expect("described above");
        let so = SampleOptions {
            count,
            seed,
            random_orientation: false,
            max_attempts: 1000,
            threads: 0,
        };
        let (drawn, summary) = match sample(&Source::Fingerprint(&fp), &so) {
            Ok(r) => r,
            Err(StatsError::TooManyInvalid { .. }) => {
                results.push(ModelResult {
                    model: fp.model.name(),
                    samples: 0,
                    invalid_rate: 1.0,
                    validation: validate(src, src, 0, seed)?,
                    failures: vec![],
                    verdict: "cannot be sampled: almost every draw has r <= 0 somewhere".into(),
                    reason: "its draws are not star-shaped particles".into(),
                });
                continue;
            }
            Err(e) => return Err(e),
        };
        let samples: Vec<ShCoeffs> = drawn.into_iter().map(|d| d.coeffs).collect();
        let ds = describe_population(&samples, &[])?;
        let v = validate(&ds, src, permutations, seed)?;
        let (failures, verdict) = explain(&v, alpha, &ds, src);
        let reason = reason(&fp.model.name(), &failures);
        results.push(ModelResult {
            reason,
            model: fp.model.name(),
            samples: samples.len(),
            invalid_rate: summary.invalid_rate,
            validation: v,
            failures,
            verdict,
        });
    }
    // Best: fewest failing descriptors, then the larger energy p, then the larger worst KS p.
    let score = |r: &ModelResult| {
        let worst = r
            .validation
            .descriptors
            .iter()
            .map(|d| d.p_value)
            .fold(1.0, f64::min);
        (
            if r.samples == 0 {
                usize::MAX
            } else {
                r.failures.len()
            },
            -r.validation.energy.p_value,
            -worst,
        )
    };
    let best = results
        .iter()
        .min_by(|a, b| {
            let (sa, sb) = (score(a), score(b));
            sa.0.cmp(&sb.0)
                .then(sa.1.total_cmp(&sb.1))
                .then(sa.2.total_cmp(&sb.2))
        })
        .map(|r| r.model.clone())
        .unwrap_or_default();
    let advice = match results.iter().find(|r| r.model == best) {
        Some(r) if r.failures.is_empty() && r.model == "copula" => {
            "use the default model (copula): it is the one that reproduces every descriptor here"
                .to_string()
        }
        Some(r) if r.failures.is_empty() => format!(
            "{} passes here; the default (copula) is the model validated on the NIST families",
            r.model
        ),
        _ => format!("no model reproduces every descriptor of this population; {best} fails least"),
    };
    Ok(SelectionReport {
        population: particles.len(),
        degree,
        alpha,
        results,
        best,
        advice,
    })
}
