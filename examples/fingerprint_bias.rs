//! Where does a fingerprint's sphericity bias come from? Measurements on a real population.
//!
//! `cargo run --release --example fingerprint_bias -- ../shared/data/sh/nist/ma165 [DEGREE]`
//!
//! 1. each real particle with its phases above degree P replaced by isotropic ones (S_n kept):
//!    the shift of mean sphericity, in standard errors of the source mean;
//! 2. 1000 draws of the default model: offset of mean sphericity, of the sphericity of the
//!    form alone (degrees ≤ 8), and of the mean-square gradient Σ n(n+1) S_n.

mod fingerprint_common;

use fingerprint_common::{mean_sd, pose_normalised, read_population};
use shtool::math::{GlGeometry, ShCoeffs, ShtPlan};
use shtool::stats::descriptors::{GridMeasurer, describe};
use shtool::stats::fingerprint::{BuildOptions, build};
use shtool::stats::models::copula::block_norms;
use shtool::stats::models::{from_vec, to_vec};
use shtool::stats::normalise::Rotator;
use shtool::stats::rng::Stream;
use shtool::stats::sample::{SampleOptions, Source, sample};
use std::sync::Arc;

fn psi(m: &GridMeasurer, c: &ShCoeffs) -> f64 {
    describe(m, c).unwrap().get("sphericity").unwrap()
}

fn grad2(c: &ShCoeffs) -> f64 {
    let p = c.power_per_degree();
    p.iter()
        .enumerate()
        .map(|(n, s)| (n * (n + 1)) as f64 * s)
        .sum::<f64>()
        / p[0]
}

fn randomise_above(c: &ShCoeffs, p: usize, st: &mut Stream) -> ShCoeffs {
    let d = c.degree();
    let mut v = to_vec(c);
    let norms = block_norms(&v, p, d);
    for (n, s) in (p..=d).zip(norms) {
        let blk = &mut v[n * n..(n + 1) * (n + 1)];
        let g: Vec<f64> = (0..2 * n + 1).map(|_| st.normal()).collect();
        let gn = g.iter().map(|x| x * x).sum::<f64>().sqrt();
        for (b, g) in blk.iter_mut().zip(&g) {
            *b = g * s / gn;
        }
    }
    from_vec(d, &v).unwrap()
}

/// Isotropic phases at n ≥ p (power S_n of `c` kept), modulated by the envelope
/// exp(beta · (r_form/mean − 1)/sd) (form: degrees < p), then each block rescaled to √S_n.
fn modulated(
    c: &ShCoeffs,
    p: usize,
    beta: f64,
    random_env: bool,
    plan: &ShtPlan,
    st: &mut Stream,
) -> ShCoeffs {
    let d = c.degree();
    let v = to_vec(c);
    let mut form = v.clone();
    let mut eta = vec![0.0; v.len()];
    let mut env = vec![0.0; v.len()];
    let norms = block_norms(&v, p, d);
    for (n, &s) in (p..=d).zip(&norms) {
        let g: Vec<f64> = (0..2 * n + 1).map(|_| st.normal()).collect();
        let gn = g.iter().map(|x| x * x).sum::<f64>().sqrt();
        for k in 0..2 * n + 1 {
            eta[n * n + k] = g[k] * s / gn;
            form[n * n + k] = 0.0;
        }
    }
    if random_env {
        for n in 1..=4.min(d) {
            for k in 0..2 * n + 1 {
                env[n * n + k] = st.normal();
            }
        }
    } else {
        env = form.clone();
    }
    let fc = from_vec(d, &form).unwrap();
    let rf = plan.synthesis(&from_vec(d, &env).unwrap()).unwrap();
    let e = plan.synthesis(&from_vec(d, &eta).unwrap()).unwrap();
    let nv = rf.values.len() as f64;
    let mu = rf.values.iter().sum::<f64>() / nv;
    let sd = (rf.values.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / nv)
        .sqrt()
        .max(1e-12);
    let mut h = e.clone();
    for (hv, r) in h.values.iter_mut().zip(&rf.values) {
        *hv *= (beta * (r - mu) / sd).exp();
    }
    let hc = to_vec(&plan.analysis(&h).unwrap());
    let mut out = to_vec(&fc);
    for (n, &s) in (p..=d).zip(&norms) {
        let blk = &hc[n * n..(n + 1) * (n + 1)];
        let bn = blk.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-300);
        for k in 0..2 * n + 1 {
            out[n * n + k] = blk[k] * s / bn;
        }
    }
    from_vec(d, &out).unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = args
        .get(1)
        .cloned()
        .unwrap_or("../shared/data/sh/nist/ma165".into());
    let degree: Option<usize> = args.get(2).map(|s| s.parse().unwrap());
    let pop = read_population(std::path::Path::new(&dir), degree);
    let deg = pop[0].degree();
    let m = GridMeasurer::new(deg).unwrap();
    let m8 = GridMeasurer::new(8).unwrap();
    let rot = Rotator::new(deg).unwrap();
    let src_psi: Vec<f64> = pop.iter().map(|c| psi(&m, c)).collect();
    let (ms, sds) = mean_sd(&src_psi);
    let se = sds / (pop.len() as f64).sqrt();
    println!(
        "{dir}: {} particles of degree {deg}; mean sphericity {ms:.4} (sd {sds:.4}, se {se:.4})",
        pop.len()
    );
    let nz = pose_normalised(&pop, &m, &rot);
    let form_src: Vec<f64> = nz
        .iter()
        .map(|c| psi(&m8, &c.truncated(8).unwrap()))
        .collect();
    let g_src: Vec<f64> = nz.iter().map(grad2).collect();
    println!("1. isotropic phases above degree P, power per degree kept (per particle):");
    for p in [3usize, 5, 9, 13, 17, 21] {
        if p > deg {
            continue;
        }
        let mut st = Stream::new(99, p as u64);
        let mut v = Vec::new();
        let mut v0 = Vec::new();
        for (c, &p0) in nz.iter().zip(&src_psi) {
            if let Ok(d) = describe(&m, &randomise_above(c, p, &mut st)) {
                v.push(d.get("sphericity").unwrap());
                v0.push(p0);
            }
        }
        let (mv, _) = mean_sd(&v);
        let (mv0, _) = mean_sd(&v0);
        println!(
            "   P = {p:>2}: mean ψ {mv:.4} vs {mv0:.4} for the same particles, shift {:+.2} se ({} of {} still star-shaped)",
            (mv - mv0) / se,
            v.len(),
            nz.len()
        );
    }
    let plan =
        ShtPlan::with_geometry(deg, Arc::new(GlGeometry::for_band_limit(2 * deg)), 1).unwrap();
    println!(
        "1b. same at P = 9 with the roughness modulated by an envelope exp(β z), z the standardised form radius (form) or a random degree-4 field (random):"
    );
    for random_env in [false, true] {
        for beta in [-2.0, -1.5, -1.0, -0.75, 1.25] {
            let mut st = Stream::new(7, 0);
            let v: Vec<f64> = nz
                .iter()
                .filter_map(|c| {
                    describe(&m, &modulated(c, 9, beta, random_env, &plan, &mut st)).ok()
                })
                .map(|d| d.get("sphericity").unwrap())
                .collect();
            let (mv, _) = mean_sd(&v);
            println!(
                "   {} β = {beta:+.2}: mean ψ {mv:.4}, shift {:+.2} se ({} valid)",
                if random_env { "random" } else { "form  " },
                (mv - ms) / se,
                v.len()
            );
        }
    }
    println!("2. draws of the default model (1000, seeds 1..3):");
    let fp = build(&pop, &[], &BuildOptions::default()).unwrap();
    for seed in 1..=3u64 {
        let (drawn, _) = sample(
            &Source::Fingerprint(&fp),
            &SampleOptions {
                count: 1000,
                seed,
                random_orientation: false,
                max_attempts: 1000,
                threads: 0,
            },
        )
        .unwrap();
        let d: Vec<ShCoeffs> = drawn.into_iter().map(|d| d.coeffs).collect();
        let v: Vec<f64> = d.iter().map(|c| psi(&m, c)).collect();
        let f: Vec<f64> = d
            .iter()
            .map(|c| psi(&m8, &c.truncated(8).unwrap()))
            .collect();
        let g: Vec<f64> = d.iter().map(grad2).collect();
        let (mv, sv) = mean_sd(&v);
        let (mf, _) = mean_sd(&f);
        let (mf0, sf0) = mean_sd(&form_src);
        let (mg, _) = mean_sd(&g);
        let (mg0, sg0) = mean_sd(&g_src);
        let rn = (pop.len() as f64).sqrt();
        println!(
            "   seed {seed}: ψ {mv:.4} ({:+.2} se, sd ratio {:.2}); form ψ (n ≤ 8) {mf:.4} vs {mf0:.4} ({:+.2} se); Σn(n+1)S_n/S_0 {mg:.4} vs {mg0:.4} ({:+.2} se)",
            (mv - ms) / se,
            sv / sds,
            (mf - mf0) / (sf0 / rn),
            (mg - mg0) / (sg0 / rn)
        );
    }
}
