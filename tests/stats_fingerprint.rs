//! Fingerprints: building, the file format, bad input.

mod common;
use shtool::stats::StatsError;
use shtool::stats::fingerprint::{BuildOptions, Fingerprint, build};
use shtool::stats::models::{MarginalKind, ModelKind, ModelOptions};

#[test]
fn every_model_builds_roundtrips_and_validates() {
    let pop = common::ma165(Some(30), Some(10));
    let names: Vec<String> = (0..pop.len()).map(|i| format!("p{i}")).collect();
    for (kind, marginal) in [
        (ModelKind::Independent, MarginalKind::Uniform),
        (ModelKind::Independent, MarginalKind::Normal),
        (ModelKind::Independent, MarginalKind::Empirical),
        (ModelKind::Pca, MarginalKind::Empirical),
        (ModelKind::Copula, MarginalKind::Empirical),
    ] {
        let opts = BuildOptions {
            fit: ModelOptions {
                kind,
                marginal,
                ..Default::default()
            },
            ..Default::default()
        };
        let fp = build(&pop, &names, &opts).unwrap();
        assert_eq!(fp.degree, 10);
        assert_eq!(fp.count, 30);
        assert_eq!(fp.model.dimension(), 121);
        let text = fp.to_json();
        let back = Fingerprint::from_json(&text).unwrap();
        assert_eq!(back, fp, "{kind:?} round trip");
        // Self-describing: format, version, normalisation, source summary.
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["format"], "shtool-fingerprint");
        assert_eq!(v["version"], 1);
        assert_eq!(v["normalisation"]["size"], "equivalent-radius");
        assert_eq!(v["normalisation"]["pose"], "principal-axes");
        assert!(
            v["source"]["descriptors"]
                .as_array()
                .unwrap()
                .iter()
                .any(|d| d["name"] == "sphericity")
        );
    }
}

#[test]
fn wrong_version_and_foreign_files_are_refused() {
    let pop = common::ma165(Some(10), Some(6));
    let fp = build(&pop, &[], &BuildOptions::default()).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&fp.to_json()).unwrap();
    v["version"] = serde_json::json!(2);
    let e = Fingerprint::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("version 2") && e.contains("reads version 1"),
        "{e}"
    );
    v["version"] = serde_json::json!(1);
    v["format"] = serde_json::json!("shtool-coefficients");
    let e = Fingerprint::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a shtool fingerprint"), "{e}");
    assert!(
        Fingerprint::from_json("{")
            .unwrap_err()
            .to_string()
            .contains("not valid JSON")
    );
    // Damaged parameters are caught by validation, not by a panic later.
    v["format"] = serde_json::json!("shtool-fingerprint");
    v["degree"] = serde_json::json!(7);
    assert!(Fingerprint::from_json(&v.to_string()).is_err());
}

#[test]
fn empty_and_mixed_degree_populations() {
    let e = build(&[], &[], &BuildOptions::default()).unwrap_err();
    assert!(matches!(e, StatsError::EmptyPopulation(_)), "{e}");
    let mut pop = common::ma165(Some(12), Some(8));
    pop[3] = pop[3].truncated(6).unwrap();
    let names: Vec<String> = (0..pop.len()).map(|i| format!("p{i}")).collect();
    let fp = build(&pop, &names, &BuildOptions::default()).unwrap();
    assert_eq!(fp.degree, 6);
    assert!(
        fp.notes.iter().any(|n| n.contains("mixed degrees")),
        "{:?}",
        fp.notes
    );
    let e = build(
        &pop,
        &names,
        &BuildOptions {
            degree: Some(8),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, StatsError::MixedDegrees(_)) && e.to_string().contains("p3"),
        "{e}"
    );
    // Too few particles for a model.
    let e = build(&pop[..2], &names, &BuildOptions::default()).unwrap_err();
    assert!(matches!(e, StatsError::TooFew { .. }), "{e}");
}
