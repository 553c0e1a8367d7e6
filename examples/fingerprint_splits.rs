//! Split-half validation over several splits (docs/fingerprints.md §6.3).
//!
//! `cargo run --release --example fingerprint_splits -- FAMILY [DEGREE] [SPLITS] [SAMPLES] [--bootstrap]`
//! (defaults 20, 6, 1000). Split 0 is the odd/even-numbered split of the docs; splits 1… are
//! random halves (a seeded shuffle). For every split, both ways (build on A, compare with B;
//! build on B, compare with A), per descriptor the margin
//! D(samples, unseen half) − D(training half, unseen half), which the issue wants ≤ 0.03.
//! `--bootstrap` adds the same margins for a "model" that resamples the training half with
//! replacement (an exact copy of the training half's joint distribution: the noise floor of the
//! criterion at these sizes). Always printed: the same margins for a **perfect model**, with the
//! population itself standing in for its parent distribution: halves and samples drawn from it
//! with replacement (the real descriptors' correlations kept), 400 repetitions.
//! Then, per descriptor, noise or bias: the model's rate of cells > 0.03 and mean margin next to
//! the perfect model's, and the offset of the samples' mean from their own training half's (in
//! standard errors of that half's mean; a model that reproduces its source mean gives 0 with
//! noise ≈ √(h/n) per cell).

mod fingerprint_common;

use fingerprint_common::{family_dir, mean_sd, median, read_population};
use shtool::math::ShCoeffs;
use shtool::stats::compare::{PopulationDescriptors, describe_population, ks};
use shtool::stats::fingerprint::{BuildOptions, build};
use shtool::stats::rng::Stream;
use shtool::stats::sample::{SampleOptions, Source, sample};
use shtool::stats::validate::test_descriptors;

/// The halves of split `k` (0: odd/even-numbered files; otherwise a shuffle seeded by k).
fn halves(pop: &[ShCoeffs], k: u64) -> (Vec<ShCoeffs>, Vec<ShCoeffs>) {
    if k == 0 {
        return (
            pop.iter().step_by(2).cloned().collect(),
            pop.iter().skip(1).step_by(2).cloned().collect(),
        );
    }
    let mut idx: Vec<usize> = (0..pop.len()).collect();
    let mut s = Stream::new(0x5911_0000 + k, k);
    for i in (1..idx.len()).rev() {
        let j = ((s.uniform() * (i + 1) as f64) as usize).min(i);
        idx.swap(i, j);
    }
    let h = pop.len() / 2;
    (
        idx[..h].iter().map(|&i| pop[i].clone()).collect(),
        idx[h..].iter().map(|&i| pop[i].clone()).collect(),
    )
}

/// Build options: the default model; `FP_SHRINK=λ` (or `auto`) sets the copula's correlation
/// shrinkage, `FP_NO_BANDS` drops the band variables, `FP_DRAW_CHECK` turns on the draw check.
fn options() -> BuildOptions {
    let mut o = BuildOptions::default();
    if let Ok(v) = std::env::var("FP_SHRINK") {
        o.fit.shrinkage = if v == "auto" {
            None
        } else {
            Some(v.parse().unwrap())
        };
    }
    if std::env::var("FP_NO_BANDS").is_ok() {
        o.fit.band_variables = false;
    }
    o.fit.draw_check = std::env::var("FP_DRAW_CHECK").is_ok();
    o
}

fn draw(train: &[ShCoeffs], n: usize) -> PopulationDescriptors {
    let fp = build(train, &[], &options()).unwrap();
    if let shtool::stats::models::Model::Copula(m) = &fp.model {
        eprintln!(
            "{} particles: shrinkage {:.3}, β {:.2?}",
            train.len(),
            m.correlation_shrinkage,
            m.beta()
        );
    }
    let (d, _) = sample(
        &Source::Fingerprint(&fp),
        &SampleOptions {
            count: n,
            seed: 1,
            random_orientation: false,
            max_attempts: 1000,
            threads: 0,
        },
    )
    .unwrap();
    let c: Vec<ShCoeffs> = d.into_iter().map(|d| d.coeffs).collect();
    describe_population(&c, &[]).unwrap()
}

/// `n` rows of `d` drawn with replacement.
fn bootstrap(d: &PopulationDescriptors, n: usize, seed: u64) -> PopulationDescriptors {
    resample(d, n, &mut Stream::new(seed, 7))
}

/// `n` rows of `d` drawn with replacement from stream (seed, index).
fn resample(d: &PopulationDescriptors, n: usize, s: &mut Stream) -> PopulationDescriptors {
    let idx: Vec<usize> = (0..n)
        .map(|_| ((s.uniform() * d.len() as f64) as usize).min(d.len() - 1))
        .collect();
    let mut out = d.clone();
    for v in out.values.iter_mut() {
        *v = idx.iter().map(|&i| v[i]).collect();
    }
    out
}

/// Margins of a perfect model: halves of `h` and `n` samples all drawn from `pop` with
/// replacement; per repetition the 2·|names| cells (both ways).
fn perfect(
    pop: &PopulationDescriptors,
    names: &[String],
    h: usize,
    n: usize,
    reps: u64,
) -> Vec<Vec<f64>> {
    (0..reps)
        .map(|r| {
            let mut s = Stream::new(0x9e7f_ec75, r);
            let (a, b) = (resample(pop, h, &mut s), resample(pop, h, &mut s));
            let (sa, sb) = (resample(pop, n, &mut s), resample(pop, n, &mut s));
            names
                .iter()
                .flat_map(|nm| {
                    let dab = dks(&a, &b, nm);
                    [
                        dks(&sa, &b, nm) - dab,
                        dks(&sb, &a, nm) - dab,
                        dks(&sa, &a, nm),
                    ]
                })
                .collect()
        })
        .collect()
}

fn dks(a: &PopulationDescriptors, b: &PopulationDescriptors, name: &str) -> f64 {
    ks(a.get(name).unwrap(), b.get(name).unwrap()).unwrap().0
}

/// (mean of `a` − mean of `b`) in standard errors of `b`'s mean.
fn offset_se(a: &PopulationDescriptors, b: &PopulationDescriptors, name: &str) -> f64 {
    let (ma, _) = mean_sd(a.get(name).unwrap());
    let x = b.get(name).unwrap();
    let (mb, sb) = mean_sd(x);
    (ma - mb) / (sb / (x.len() as f64).sqrt())
}

fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let boot = args.iter().any(|a| a == "--bootstrap");
    let num: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let family = num.first().map_or("cement141", |s| s.as_str());
    let degree = num.get(1).map_or(20, |s| s.parse().unwrap());
    let splits: u64 = num.get(2).map_or(6, |s| s.parse().unwrap());
    let n = num.get(3).map_or(1000, |s| s.parse().unwrap());
    let pop = read_population(&family_dir(family), Some(degree));
    let full = describe_population(&pop, &[]).unwrap();
    let names = test_descriptors(&full, &full);
    println!(
        "\n### {family} (degree {degree}): split halves, {n} samples (seed 1); split 0 = odd/even files, 1…{} random\n",
        splits - 1
    );
    println!(
        "margin = D(samples of the training half, unseen half) − D(training half, unseen half); A→B: trained on A\n"
    );
    let mut head = "| descriptor |".to_string();
    for k in 0..splits {
        head += &format!(" split {k} A→B | B→A |");
    }
    println!("{head}");
    println!("|---|{}", "---|---|".repeat(splits as usize));
    let mut cells: Vec<Vec<[f64; 2]>> = vec![Vec::new(); names.len()];
    let mut bcells: Vec<Vec<[f64; 2]>> = vec![Vec::new(); names.len()];
    let mut own: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut own_off: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for k in 0..splits {
        let (a, b) = halves(&pop, k);
        let (da, db) = (
            describe_population(&a, &[]).unwrap(),
            describe_population(&b, &[]).unwrap(),
        );
        let (sa, sb) = (draw(&a, n), draw(&b, n));
        let (ba, bb) = (bootstrap(&da, n, k + 1), bootstrap(&db, n, k + 101));
        for (j, nm) in names.iter().enumerate() {
            let dab = dks(&da, &db, nm);
            cells[j].push([dks(&sa, &db, nm) - dab, dks(&sb, &da, nm) - dab]);
            bcells[j].push([dks(&ba, &db, nm) - dab, dks(&bb, &da, nm) - dab]);
            own[j].push(dks(&sa, &da, nm));
            own[j].push(dks(&sb, &db, nm));
            own_off[j].push(offset_se(&sa, &da, nm));
            own_off[j].push(offset_se(&sb, &db, nm));
        }
    }
    for (j, nm) in names.iter().enumerate() {
        let row: Vec<String> = cells[j]
            .iter()
            .map(|c| format!("{:+.3} | {:+.3}", c[0], c[1]))
            .collect();
        println!("| {nm} | {} |", row.join(" | "));
    }
    let summary = |c: &[Vec<[f64; 2]>], what: &str| {
        let all: Vec<f64> = c.iter().flatten().flat_map(|v| v.to_vec()).collect();
        let per_split: Vec<f64> = (0..splits as usize)
            .map(|k| {
                c.iter()
                    .flat_map(|r| r[k].to_vec())
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect();
        let over = all.iter().filter(|m| **m > 0.03).count();
        println!(
            "\n{what}: {} cells; margin median {:+.3}, 90 % {:+.3}, max {:+.3}; cells > 0.03: {over} ({:.1} %); worst per split {}; splits with every cell ≤ 0.03: {} of {splits}",
            all.len(),
            median(all.clone()),
            quantile(all.clone(), 0.9),
            all.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            100.0 * over as f64 / all.len() as f64,
            per_split
                .iter()
                .map(|v| format!("{v:+.3}"))
                .collect::<Vec<_>>()
                .join(", "),
            per_split.iter().filter(|v| **v <= 0.03).count()
        );
    };
    summary(&cells, "model");
    println!(
        "\nmedian D(samples, their own training half), per descriptor (a perfect model: ≈ the reference below; an exact copy of the half: ≈ 0.03): {}",
        names
            .iter()
            .zip(&own)
            .map(|(nm, v)| format!("{nm} {:.3}", median(v.clone())))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let pm = perfect(&full, &names, pop.len() / 2, n, 400);
    let own_ref: Vec<f64> = pm
        .iter()
        .flat_map(|r| r.iter().skip(2).step_by(3).copied())
        .collect();
    let pm: Vec<Vec<f64>> = pm
        .iter()
        .map(|r| r.chunks(3).flat_map(|c| [c[0], c[1]]).collect())
        .collect();
    let all: Vec<f64> = pm.iter().flatten().copied().collect();
    let pass = pm.iter().filter(|r| r.iter().all(|m| *m <= 0.03)).count();
    println!(
        "\nperfect model (halves of {} and {n} samples drawn from the {} particles, 400 repetitions): margin median {:+.3}, 90 % {:+.3}; cells > 0.03: {:.1} %; repetitions with every one of the {} cells ≤ 0.03: {:.0} %; D(samples, own half) median {:.3}",
        pop.len() / 2,
        pop.len(),
        median(all.clone()),
        quantile(all.clone(), 0.9),
        100.0 * all.iter().filter(|m| **m > 0.03).count() as f64 / all.len() as f64,
        2 * names.len(),
        100.0 * pass as f64 / pm.len() as f64,
        median(own_ref)
    );
    if boot {
        summary(&bcells, "bootstrap of the training half (reference)");
    }
    // Noise or bias, per descriptor.
    let k = names.len();
    println!(
        "\nper descriptor ({} model cells each; perfect model: {} cells each): noise or bias\n",
        2 * splits,
        2 * pm.len()
    );
    println!(
        "| descriptor | model cells > 0.03 | perfect model cells > 0.03 | model margin mean | perfect-model margin mean | samples − own half, mean ± se (se of the half's mean) | max |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (j, nm) in names.iter().enumerate() {
        let m: Vec<f64> = cells[j].iter().flat_map(|c| c.to_vec()).collect();
        let p: Vec<f64> = pm.iter().flat_map(|r| [r[2 * j], r[2 * j + 1]]).collect();
        debug_assert_eq!(pm[0].len(), 2 * k);
        let over =
            |v: &[f64]| 100.0 * v.iter().filter(|x| **x > 0.03).count() as f64 / v.len() as f64;
        let (oo, os) = mean_sd(&own_off[j]);
        let mx = own_off[j]
            .iter()
            .copied()
            .fold(0.0_f64, |a, b| if b.abs() > a.abs() { b } else { a });
        println!(
            "| {nm} | {} ({:.1} %) | {:.1} % | {:+.3} | {:+.3} | {oo:+.2} ± {:.2} | {mx:+.2} |",
            m.iter().filter(|x| **x > 0.03).count(),
            over(&m),
            over(&p),
            mean_sd(&m).0,
            mean_sd(&p).0,
            os / (own_off[j].len() as f64).sqrt()
        );
    }
}
