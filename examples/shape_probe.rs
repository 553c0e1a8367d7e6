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

#[allow(dead_code)]
fn bench_eval(p: &Particle) {
    use shtool::shape::sheval::{DegreeGrad, DegreeHess};
    let mut ev = p.evaluator();
    let mut hs = vec![DegreeHess::default(); p.degree() + 1];
    let mut gs = vec![DegreeGrad::default(); p.degree() + 1];
    let mut vs = vec![0.0; p.degree() + 1];
    let t = Instant::now();
    let mut acc = 0.0;
    for i in 0..10000 {
        let a = i as f64 * 0.001;
        ev.eval_hess_by_degree([a.cos(), a.sin(), 0.3], &mut hs, 0.05);
        acc += hs[3].htt;
    }
    println!("hess {:?}/eval", t.elapsed() / 10000);
    let t = Instant::now();
    for i in 0..10000 {
        let a = i as f64 * 0.001;
        ev.eval_grad_by_degree([a.cos(), a.sin(), 0.3], &mut gs);
        acc += gs[3].gt;
    }
    println!("grad {:?}/eval", t.elapsed() / 10000);
    let t = Instant::now();
    for i in 0..10000 {
        let a = i as f64 * 0.001;
        ev.eval_by_degree([a.cos(), a.sin(), 0.3], &mut vs);
        acc += vs[3];
    }
    println!("vals {:?}/eval {acc}", t.elapsed() / 10000);
}
