//! Calibrated validation of the default fingerprint model on NIST ma165 and cement141
//! (docs/fingerprints.md §6). Prints Markdown tables.
//!
//! `cargo run --release --example fingerprint_validation -- [DEGREE] [SAMPLES] [SEEDS] [--models]`
//! (defaults 20, 1000, 5). For each family: a fingerprint of the whole population, SAMPLES
//! samples for seeds 1…SEEDS, per descriptor the KS p against the source, the offset of the mean
//! in standard errors of the source mean, the sd ratio and the KS distance to the other family;
//! the energy test on all descriptors; then split halves both ways (odd/even-numbered files).
//! With `--models`, also the model-selection report of every model (one seed). With
//! `--draw-check`, the copula checks its envelope on its own draws (`ModelOptions::draw_check`).

mod fingerprint_common;

use fingerprint_common::{family_dir, median, read_population};
use shtool::math::ShCoeffs;
use shtool::stats::compare::{PopulationDescriptors, describe_population, ks};
use shtool::stats::fingerprint::{BuildOptions, Fingerprint, build};
use shtool::stats::models::Model;
use shtool::stats::report::select_model;
use shtool::stats::sample::{SampleOptions, Source, sample};
use shtool::stats::validate::{test_descriptors, validate};

/// The default build options, with `--draw-check` if given.
fn options() -> BuildOptions {
    let mut o = BuildOptions::default();
    o.fit.draw_check = std::env::args().any(|a| a == "--draw-check");
    o
}

fn read(family: &str, degree: usize) -> Vec<ShCoeffs> {
    read_population(&family_dir(family), Some(degree))
}

fn draw(fp: &Fingerprint, n: usize, seed: u64) -> (PopulationDescriptors, f64) {
    let (d, s) = sample(
        &Source::Fingerprint(fp),
        &SampleOptions {
            count: n,
            seed,
            random_orientation: false,
            max_attempts: 1000,
            threads: 0,
        },
    )
    .unwrap();
    let c: Vec<ShCoeffs> = d.into_iter().map(|d| d.coeffs).collect();
    (describe_population(&c, &[]).unwrap(), s.invalid_rate)
}

fn d_of(a: &PopulationDescriptors, b: &PopulationDescriptors, name: &str) -> f64 {
    ks(a.get(name).unwrap(), b.get(name).unwrap()).unwrap().0
}

fn envelope(fp: &Fingerprint) -> String {
    match &fp.model {
        Model::Copula(m) => format!(
            "β = {:.2?}, calibration shifts {:.2?} se, draw check {:.2?} se",
            m.beta(),
            m.calibration_shift.unwrap_or_default(),
            m.draw_shift.unwrap_or_default()
        ),
        _ => String::new(),
    }
}

fn family(name: &str, other: &str, degree: usize, n: usize, seeds: u64, models: bool) {
    let pop = read(name, degree);
    let oth = read(other, degree);
    let src = describe_population(&pop, &[]).unwrap();
    let od = describe_population(&oth, &[]).unwrap();
    let t = std::time::Instant::now();
    let fp = build(&pop, &[], &options()).unwrap();
    println!(
        "\n### {name} ({} particles, degree {degree}): default model, {n} samples, seeds 1–{seeds}\n",
        pop.len()
    );
    println!(
        "fingerprint built in {:.1} s (roughness envelope {})\n",
        t.elapsed().as_secs_f64(),
        envelope(&fp)
    );
    let names = test_descriptors(&src, &src);
    let mut p = vec![Vec::new(); names.len()];
    let mut off = vec![Vec::new(); names.len()];
    let mut sdr = vec![Vec::new(); names.len()];
    let mut dd = vec![Vec::new(); names.len()];
    let mut ideal = vec![Vec::new(); names.len()];
    let mut dother = vec![Vec::new(); names.len()];
    let mut energy = Vec::new();
    let mut invalid = Vec::new();
    for seed in 1..=seeds {
        let (ds, inv) = draw(&fp, n, seed);
        invalid.push(inv);
        let v = validate(&ds, &src, 200, seed).unwrap();
        for (k, r) in v.descriptors.iter().enumerate() {
            p[k].push(r.p_value);
            off[k].push(r.mean_offset_se);
            sdr[k].push(r.sd_ratio);
            dd[k].push(r.ks_statistic);
            ideal[k].push(r.perfect_model_d);
            dother[k].push(d_of(&ds, &od, &r.descriptor));
        }
        energy.push((
            v.energy.p_value,
            v.energy.statistic,
            v.energy.perfect_model_statistic,
        ));
    }
    println!(
        "| descriptor | KS p, seeds 1–{seeds} | median p | median Δmean / se | median sd ratio | median D | perfect-model D | D(samples, {other}) | D({name}, {other}) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (k, nm) in names.iter().enumerate() {
        let ps: Vec<String> = p[k].iter().map(|v| format!("{v:.2}")).collect();
        println!(
            "| {nm} | {} | {:.2} | {:+.2} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} |",
            ps.join(", "),
            median(p[k].clone()),
            median(off[k].clone()),
            median(sdr[k].clone()),
            median(dd[k].clone()),
            median(ideal[k].clone()),
            median(dother[k].clone()),
            d_of(&src, &od, nm)
        );
    }
    let ep: Vec<String> = energy.iter().map(|e| format!("{:.3}", e.0)).collect();
    println!(
        "\nenergy test on {} descriptors: p = {} (median {:.3}); E median {:.4} vs perfect-model median {:.4}; invalid draws {}\n",
        names.len(),
        ep.join(", "),
        median(energy.iter().map(|e| e.0).collect()),
        median(energy.iter().map(|e| e.1).collect()),
        median(energy.iter().map(|e| e.2).collect()),
        invalid
            .iter()
            .map(|v| format!("{:.2} %", 100.0 * v))
            .collect::<Vec<_>>()
            .join(", ")
    );
    // Split halves, both ways.
    let a: Vec<ShCoeffs> = pop.iter().step_by(2).cloned().collect();
    let b: Vec<ShCoeffs> = pop.iter().skip(1).step_by(2).cloned().collect();
    let (da, db) = (
        describe_population(&a, &[]).unwrap(),
        describe_population(&b, &[]).unwrap(),
    );
    let fa = build(&a, &[], &options()).unwrap();
    let fb = build(&b, &[], &options()).unwrap();
    let (sa, _) = draw(&fa, n, 1);
    let (sb, _) = draw(&fb, n, 1);
    println!(
        "split halves ({} odd-numbered files = A, {} even-numbered = B); margin = D(samples, unseen half) − D(A, B), must be ≤ 0.03\n",
        a.len(),
        b.len()
    );
    println!(
        "| descriptor | D(A, B) | D(samples of A, B) | margin | D(samples of B, A) | margin |"
    );
    println!("|---|---|---|---|---|---|");
    let mut worst: f64 = f64::NEG_INFINITY;
    for nm in &names {
        let dab = d_of(&da, &db, nm);
        let (x, y) = (d_of(&sa, &db, nm), d_of(&sb, &da, nm));
        worst = worst.max(x - dab).max(y - dab);
        println!(
            "| {nm} | {dab:.3} | {x:.3} | {:+.3} | {y:.3} | {:+.3} |",
            x - dab,
            y - dab
        );
    }
    println!(
        "\nworst split margin {worst:+.3}; envelope: A {}, B {}",
        envelope(&fa),
        envelope(&fb)
    );
    if models {
        let rep = select_model(&pop, &[], &BuildOptions::default(), n, 1, 0.01, 200).unwrap();
        println!("\nmodel selection ({n} samples, seed 1):\n");
        println!("| model | invalid draws | energy p | failing descriptors (KS p < 0.01) | why |");
        println!("|---|---|---|---|---|");
        for r in &rep.results {
            println!(
                "| {} | {:.2} % | {:.3} | {} | {} |",
                r.model,
                100.0 * r.invalid_rate,
                r.validation.energy.p_value,
                if r.failures.is_empty() {
                    "none".to_string()
                } else {
                    r.failures.join("; ")
                },
                r.reason
            );
        }
        println!("\nbest: {}; {}", rep.best, rep.advice);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let models = args.iter().any(|a| a == "--models");
    let num: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let degree = num.first().map_or(20, |s| s.parse().unwrap());
    let n = num.get(1).map_or(1000, |s| s.parse().unwrap());
    let seeds = num.get(2).map_or(5, |s| s.parse().unwrap());
    family("ma165", "cement141", degree, n, seeds, models);
    family("cement141", "ma165", degree, n, seeds, models);
}
