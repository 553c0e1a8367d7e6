//! Fingerprint fidelity, fast version of `examples/fingerprint_validation.rs` (full numbers in
//! docs/fingerprints.md §6): the default model of ma165 and cement141 at degree 20, 600 samples,
//! checked against its source with the calibrated tests of `stats::validate` — KS per descriptor,
//! mean offset in standard errors of the source mean, the energy test on all descriptors — and
//! against the other family (samples must stay as far from it as the source is). The
//! isotropic-phase variant (envelope 0, no axis-ratio variables) must show the sphericity bias the
//! envelope removes, and the default must keep the spread of elongation and flatness.

mod common;
use shtool::io::{CoeffFile, ReadOptions};
use shtool::math::ShCoeffs;
use shtool::stats::compare::{PopulationDescriptors, describe_population, ks};
use shtool::stats::fingerprint::{BuildOptions, Fingerprint, build};
use shtool::stats::models::ModelOptions;
use shtool::stats::sample::{SampleOptions, Source, sample};
use shtool::stats::validate::validate;

fn family(name: &str) -> Vec<ShCoeffs> {
    let files = common::ma165_files(&common::nist_dir(name));
    assert!(!files.is_empty(), "no particle files in the {name} folder");
    let opts = ReadOptions {
        max_degree: Some(20),
        format: None,
    };
    files
        .iter()
        .map(|p| {
            CoeffFile::read(p, opts)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
                .coeffs
                .truncated(20)
                .unwrap()
        })
        .collect()
}

fn draw(fp: &Fingerprint, n: usize, seed: u64) -> (PopulationDescriptors, f64) {
    let opts = SampleOptions {
        count: n,
        seed,
        random_orientation: false,
        max_attempts: 1000,
        threads: 0,
    };
    let (d, s) = sample(&Source::Fingerprint(fp), &opts).unwrap();
    let c: Vec<ShCoeffs> = d.into_iter().map(|d| d.coeffs).collect();
    (describe_population(&c, &[]).unwrap(), s.invalid_rate)
}

fn check(name: &str, other: &str) {
    let pop = family(name);
    let src = describe_population(&pop, &[]).unwrap();
    let od = describe_population(&family(other), &[]).unwrap();
    let fp = build(&pop, &[], &BuildOptions::default()).unwrap();
    let (ds, invalid) = draw(&fp, 600, 1);
    assert!(invalid < 0.03, "{name}: invalid-draw rate {invalid}");
    let v = validate(&ds, &src, 199, 1).unwrap();
    for r in &v.descriptors {
        eprintln!(
            "{name} {:<18} D = {:.3} (perfect model {:.3}) p = {:.3} Δmean = {:+.2} se sd ratio {:.2}",
            r.descriptor,
            r.ks_statistic,
            r.perfect_model_d,
            r.p_value,
            r.mean_offset_se,
            r.sd_ratio
        );
    }
    eprintln!("{name} energy p = {:.3}", v.energy.p_value);
    for r in &v.descriptors {
        // One seed: a calibrated test passes at α = 0.01 in 99 % of runs of a perfect model;
        // the 5-seed medians (≥ 0.1) are in the docs.
        assert!(r.p_value >= 0.01, "{name} {}: {r:?}", r.descriptor);
        assert!(
            r.mean_offset_se.abs() <= 2.0,
            "{name} {}: {r:?}",
            r.descriptor
        );
        // Far from the other family as the source is.
        let (a, b, o) = (
            ds.get(&r.descriptor).unwrap(),
            src.get(&r.descriptor).unwrap(),
            od.get(&r.descriptor).unwrap(),
        );
        let (d_s, d_src) = (ks(a, o).unwrap().0, ks(b, o).unwrap().0);
        assert!(
            d_s >= d_src - 0.05,
            "{name} {}: D(samples, {other}) = {d_s} but D(source, {other}) = {d_src}",
            r.descriptor
        );
    }
    assert!(v.energy.p_value >= 0.01, "{name}: {:?}", v.energy);
    // The roughness bands n ≥ 5 are copula variables: their samples follow the source's own
    // distribution (D of 600 draws from it: median ≈ 0.036, 99.5 % below ≈ 0.07), closer than a
    // fresh draw from its parent would (without the band variables, 1000 samples: D =
    // 0.043–0.085 against a perfect-model D of 0.062–0.072).
    for r in v
        .descriptors
        .iter()
        .filter(|r| ["power_n5-8", "power_n9-16", "power_n17-32"].contains(&r.descriptor.as_str()))
    {
        assert!(
            r.ks_statistic < r.perfect_model_d,
            "{name} {}: D = {:.3}, perfect model {:.3}",
            r.descriptor,
            r.ks_statistic,
            r.perfect_model_d
        );
    }
    // The principal-axis ratios keep their spread (0.83–0.88 without the axis-ratio variables).
    for d in ["elongation", "flatness"] {
        let r = v.descriptors.iter().find(|r| r.descriptor == d).unwrap();
        assert!(r.sd_ratio >= 0.92, "{name} {d}: sd ratio {:.3}", r.sd_ratio);
    }

    // Isotropic phases (the former model): the same power per degree gives too much area.
    let iso = BuildOptions {
        fit: ModelOptions {
            envelope: Some([0.0; 3]),
            axis_ratios: false,
            ..Default::default()
        },
        ..Default::default()
    };
    let (di, _) = draw(&build(&pop, &[], &iso).unwrap(), 600, 1);
    let vi = validate(&di, &src, 0, 1).unwrap();
    let s = vi
        .descriptors
        .iter()
        .find(|r| r.descriptor == "sphericity")
        .unwrap();
    eprintln!(
        "{name} isotropic phases: sphericity Δmean = {:+.2} se",
        s.mean_offset_se
    );
    assert!(
        s.mean_offset_se < -1.0,
        "{name}: isotropic phases should bias sphericity: {s:?}"
    );
}

#[test]
fn ma165_default_model_matches_its_source() {
    check("ma165", "cement141");
}

#[test]
fn cement141_default_model_matches_its_source() {
    check("cement141", "ma165");
}

/// `draw_check` (off by default): the envelope is checked on the model's own certified draws and
/// β_random corrected once. The step must not make the check's mean sphericity worse and must
/// bring it within 0.5 se of the source's; 600 samples (other streams) must then have their
/// mean sphericity within 1 se (the default model: −0.5 se over five seeds, docs §6.3).
#[test]
fn draw_check_moves_sphericity_onto_the_source() {
    let pop = family("cement141");
    let src = describe_population(&pop, &[]).unwrap();
    let opts = BuildOptions {
        fit: ModelOptions {
            draw_check: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let fp = build(&pop, &[], &opts).unwrap();
    let shtool::stats::models::Model::Copula(m) = &fp.model else {
        panic!("the default model is the copula");
    };
    let [s0, s1] = m.draw_shift.expect("draw check recorded");
    eprintln!(
        "cement141 draw check: sphericity {s0:+.2} se → {s1:+.2} se, β {:?}",
        m.beta()
    );
    assert!(s1.abs() <= s0.abs() && s1.abs() <= 0.5, "{s0} → {s1}");
    let (ds, invalid) = draw(&fp, 600, 1);
    assert!(invalid < 0.04, "invalid-draw rate {invalid}");
    let v = validate(&ds, &src, 0, 1).unwrap();
    let r = v
        .descriptors
        .iter()
        .find(|r| r.descriptor == "sphericity")
        .unwrap();
    assert!(r.mean_offset_se.abs() <= 1.0 && r.p_value >= 0.01, "{r:?}");
}
