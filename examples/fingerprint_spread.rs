//! Where is the spread of the principal-axis ratios lost? (docs/fingerprints.md §6.2)
//!
//! `cargo run --release --example fingerprint_spread -- [FAMILY] [DEGREE]` (ma165, 20): the sd of
//! elongation and flatness of the real particles, of their truncations, of real forms with
//! regenerated roughness, of 1000 default-model samples and of their truncations, and of a plain
//! Gaussian with the source covariance of the degrees < 9; and how exactly
//! `stretch_to_axis_ratios` reaches a target (real particles stretched by ±10 %).
mod fingerprint_common;

use fingerprint_common::{family_dir, pose_normalised, read_population};
use shtool::math::ShCoeffs;
use shtool::stats::descriptors::{GridMeasurer, describe};
use shtool::stats::fingerprint::{BuildOptions, build};
use shtool::stats::models::copula::{EnvelopePlan, block_norms, roughness, stretch_to_axis_ratios};
use shtool::stats::models::{Model, from_vec, to_vec};
use shtool::stats::normalise::Rotator;
use shtool::stats::rng::Stream;
use shtool::stats::sample::{SampleOptions, Source, sample};

fn read(family: &str, degree: usize) -> Vec<ShCoeffs> {
    read_population(&family_dir(family), Some(degree))
}

fn msd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (
        m,
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

fn ef(m: &GridMeasurer, c: &[ShCoeffs]) -> (Vec<f64>, Vec<f64>) {
    let d: Vec<_> = c.iter().filter_map(|c| describe(m, c).ok()).collect();
    (
        d.iter().map(|d| d.get("elongation").unwrap()).collect(),
        d.iter().map(|d| d.get("flatness").unwrap()).collect(),
    )
}

fn line(label: &str, a: &(Vec<f64>, Vec<f64>), r: &(Vec<f64>, Vec<f64>)) {
    let (ea, sa) = msd(&a.0);
    let (er, sr) = msd(&r.0);
    let (fa, ta) = msd(&a.1);
    let (fr, tr) = msd(&r.1);
    println!(
        "{label:<40} elong mean {ea:.4} (ref {er:.4}) sd ratio {:.3} | flat mean {fa:.4} (ref {fr:.4}) sd ratio {:.3}  n={}",
        sa / sr,
        ta / tr,
        a.0.len()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let fam = args.first().cloned().unwrap_or("ma165".into());
    let deg: usize = args.get(1).map_or(20, |s| s.parse().unwrap());
    let pop = read(&fam, deg);
    let m = GridMeasurer::new(deg).unwrap();
    let m8 = GridMeasurer::new(8).unwrap();
    let rot = Rotator::new(deg).unwrap();
    let nz = pose_normalised(&pop, &m, &rot);
    let real = ef(&m, &nz);
    let tr = |v: &[ShCoeffs], k: usize| -> Vec<ShCoeffs> {
        v.iter().map(|c| c.truncated(k).unwrap()).collect()
    };
    let mk = |k: usize| GridMeasurer::new(k).unwrap();
    let real8 = ef(&m8, &tr(&nz, 8));
    line("real", &real, &real);
    line("real truncated to 8 vs real", &real8, &real);
    for k in [2usize, 4] {
        let mm = mk(k);
        line(
            &format!("real truncated to {k} vs real"),
            &ef(&mm, &tr(&nz, k)),
            &real,
        );
    }
    let fp = build(&pop, &[], &BuildOptions::default()).unwrap();
    let Model::Copula(cm) = &fp.model else {
        panic!()
    };
    let beta = cm.beta();
    println!("beta {beta:?}");
    // real form, regenerated roughness
    let plan = EnvelopePlan::new(deg).unwrap();
    let regen: Vec<ShCoeffs> = nz
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let v = to_vec(c);
            let mut y = v.clone();
            let amp = block_norms(&v, 9, deg);
            let mut s = Stream::new(77, i as u64);
            roughness(&mut y, deg, 9, &amp, beta, Some(&plan), &mut s).unwrap();
            from_vec(deg, &y).unwrap()
        })
        .collect();
    for f in [0.9f64, 1.0, 1.1] {
        let mut err = (0.0, 0.0, 0.0, 0.0);
        for c in &nz {
            let d0 = describe(&m, c).unwrap();
            let t = [
                (d0.get("elongation").unwrap() * f).min(1.0),
                (d0.get("flatness").unwrap() / f).min(1.0),
            ];
            let mut v = to_vec(c);
            stretch_to_axis_ratios(&mut v, deg, t, &plan).unwrap();
            let d1 = describe(&m, &from_vec(deg, &v).unwrap()).unwrap();
            let e = d1.get("elongation").unwrap() - t[0];
            let g = d1.get("flatness").unwrap() - t[1];
            err.0 += e;
            err.1 += e.abs();
            err.2 += g;
            err.3 += g.abs();
        }
        let n = nz.len() as f64;
        println!(
            "stretch x{f}: elong error mean {:+.5} abs {:.5}; flat error mean {:+.5} abs {:.5}",
            err.0 / n,
            err.1 / n,
            err.2 / n,
            err.3 / n
        );
    }
    line("real form + regenerated roughness", &ef(&m, &regen), &real);
    let (drawn, _) = sample(
        &Source::Fingerprint(&fp),
        &SampleOptions {
            count: 1000,
            seed: 1,
            random_orientation: false,
            max_attempts: 1000,
            threads: 0,
        },
    )
    .unwrap();
    let d: Vec<ShCoeffs> = drawn.into_iter().map(|d| d.coeffs).collect();
    // the samples are rescaled to R_eq; ratios are scale free.
    line("copula samples", &ef(&m, &d), &real);
    line(
        "copula samples truncated 8 vs real 8",
        &ef(&m8, &tr(&d, 8)),
        &real8,
    );
    for k in [2usize, 4] {
        let mm = mk(k);
        line(
            &format!("copula trunc {k} vs real trunc {k}"),
            &ef(&mm, &tr(&d, k)),
            &ef(&mm, &tr(&nz, k)),
        );
    }
    // plain Gaussian with the sample covariance on degrees < 9
    let x: Vec<Vec<f64>> = nz.iter().map(|c| to_vec(c)[..81].to_vec()).collect();
    let n = x.len();
    let q = 81;
    let mean: Vec<f64> = (0..q)
        .map(|j| x.iter().map(|v| v[j]).sum::<f64>() / n as f64)
        .collect();
    let mut cov = nalgebra::DMatrix::zeros(q, q);
    for v in &x {
        let dv = nalgebra::DVector::from_iterator(q, (0..q).map(|j| v[j] - mean[j]));
        cov += &dv * dv.transpose();
    }
    cov /= (n - 1) as f64;
    for j in 0..q {
        cov[(j, j)] += 1e-14;
    }
    let l = cov.clone().cholesky().unwrap().unpack();
    let mut st = Stream::new(5, 0);
    let g: Vec<ShCoeffs> = (0..1000)
        .map(|_| {
            let w = nalgebra::DVector::from_iterator(q, (0..q).map(|_| st.normal()));
            let y = &l * w;
            let v: Vec<f64> = (0..q).map(|j| mean[j] + y[j]).collect();
            from_vec(8, &v).unwrap()
        })
        .collect();
    line("gaussian(full cov, n<9) vs real 8", &ef(&m8, &g), &real8);
}
