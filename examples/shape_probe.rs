use shtool::io::{CoeffFile, ReadOptions};
use shtool::shape::certify::CertifyOptions;
use shtool::shape::{MeasureOptions, Particle, abrasion, hierarchy, measure};
use std::path::Path;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = &args[1];
    let f = CoeffFile::read(Path::new(path), ReadOptions::default()).unwrap();
    let p = Particle::from_file(&f).unwrap();
    let deg: Option<usize> = args.get(2).and_then(|s| s.parse().ok());
    bench_eval(&p);
    let t = Instant::now();
    let m = measure(&p, deg, &MeasureOptions::default()).unwrap();
    println!("measure {:?}", t.elapsed());
    println!("{}", serde_json::to_string_pretty(&m).unwrap());
    let t = Instant::now();
    let h = hierarchy(&p, &[0, 8, 20, 30], &CertifyOptions::default()).unwrap();
    println!("hierarchy {:?} {:?}", t.elapsed(), h);
    let t = Instant::now();
    let s = abrasion::abrasion_scales(&p, &CertifyOptions::default()).unwrap();
    println!("abr scales {:?}", t.elapsed());
    let t = Instant::now();
    let c = abrasion::abrasion_curve(&p, Some(0.01), &Default::default()).unwrap();
    println!("abr curve {:?} conv {}", t.elapsed(), c.area_convergence);
    for r in c.rows.iter().take(4) {
        println!("{r:?}");
    }
    println!("{:?}", &s.u[..5]);
}

/// Per-direction cost of the per-degree evaluator (8 directions per call) at each derivative
/// level.
fn bench_eval(p: &Particle) {
    use shtool::math::{ByDegreeEvaluator, DegreeLanes, Derivatives};
    let ev = ByDegreeEvaluator::new(p.coeffs());
    let mut out = vec![DegreeLanes::default(); p.degree() + 1];
    let mut acc = 0.0;
    for what in [
        Derivatives::Hessian,
        Derivatives::Gradient,
        Derivatives::ValueOnly,
    ] {
        let t = Instant::now();
        let calls: u32 = 2000;
        for i in 0..calls {
            let mut dirs = [[0.0; 3]; 8];
            for (k, d) in dirs.iter_mut().enumerate() {
                let a = (8 * i as usize + k) as f64 * 0.001;
                *d = [a.cos(), a.sin(), 0.3];
            }
            ev.eval(&dirs, p.degree(), what, 0.05, &mut out);
            acc += out[3].v[0];
        }
        println!("{what:?}: {:?} per direction", t.elapsed() / (8 * calls));
    }
    println!("(checksum {acc})");
}
