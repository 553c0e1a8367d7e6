fn main() {
    let n: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let gl = shtool::math::GaussLegendre::new(n);
    for k in 0..n {
        println!(
            "{:.17e} {:.17e} {:.17e} {:.17e}",
            gl.cos_theta[k], gl.weights[k], gl.theta[k], gl.sin_theta[k]
        );
    }
}
