//! Local ascent from the best cell centres: lower bounds of the maxima that the branch and
//! bound then only has to confirm.

use super::*;

/// Local ascent (Newton on the sphere, gradient steps where the Hessian is not negative
/// definite) of g = r_num/r_den, one task (pair, start) per lane, [`LANES`] tasks in lock
/// step. Returns the best (g, y) seen per task.
pub(super) fn refine_max(
    ev: &ByDegreeEvaluator,
    buf: &mut [DegreeLanes],
    tasks: &[(RatioPair, [f64; 3])],
) -> Vec<(f64, [f64; 3])> {
    let mut result = Vec::with_capacity(tasks.len());
    for chunk in tasks.chunks(LANES) {
        let nl = chunk.len();
        let top = chunk
            .iter()
            .map(|(p, _)| p.num.max(p.den))
            .max()
            .unwrap_or(0);
        let mut y = [[0.0, 0.0, 1.0]; LANES];
        let mut ny = [[0.0, 0.0, 1.0]; LANES];
        let mut best = [f64::NEG_INFINITY; LANES];
        let mut g = [0.0; LANES];
        let mut len = [0.0; LANES];
        let mut step_cap = [0.05; LANES];
        let mut live = [false; LANES];
        for (k, (_, y0)) in chunk.iter().enumerate() {
            y[k] = *y0;
            live[k] = true;
        }
        for _ in 0..25 {
            if !live.iter().any(|&l| l) {
                break;
            }
            let valid = eval_truncations(ev, &y[..nl], top, Derivatives::Hessian, buf);
            for k in 0..nl {
                if !live[k] {
                    continue;
                }
                if !valid[k] {
                    live[k] = false;
                    continue;
                }
                let pre = Lane { b: buf, k };
                let (a, b) = (chunk[k].0.num, chunk[k].0.den);
                let den = pre.v(b);
                g[k] = pre.v(a) / den;
                if g[k] < best[k] {
                    live[k] = false;
                    continue;
                }
                best[k] = g[k];
                let gk = g[k];
                let gr = [
                    (pre.t(a) - gk * pre.t(b)) / den,
                    (pre.p(a) - gk * pre.p(b)) / den,
                ];
                let h = [
                    (pre.htt(a) - gk * pre.htt(b)) / den,
                    (pre.htp(a) - gk * pre.htp(b)) / den,
                    (pre.hpp(a) - gk * pre.hpp(b)) / den,
                ];
                let det = h[0] * h[2] - h[1] * h[1];
                let mut st = if h[0] < 0.0 && det > 0.0 {
                    [
                        -(h[2] * gr[0] - h[1] * gr[1]) / det,
                        -(-h[1] * gr[0] + h[0] * gr[1]) / det,
                    ]
                } else {
                    [gr[0] * 0.01, gr[1] * 0.01]
                };
                len[k] = st[0].hypot(st[1]);
                if len[k] < 1e-12 {
                    live[k] = false;
                    continue;
                }
                if len[k] > step_cap[k] {
                    st = [st[0] * step_cap[k] / len[k], st[1] * step_cap[k] / len[k]];
                }
                let (c, s, phi) = angles_of(y[k]);
                let (sp, cp) = phi.sin_cos();
                let th = [c * cp, c * sp, -s];
                let ph = [-sp, cp, 0.0];
                let mut q = [
                    y[k][0] + st[0] * th[0] + st[1] * ph[0],
                    y[k][1] + st[0] * th[1] + st[1] * ph[1],
                    y[k][2] + st[0] * th[2] + st[1] * ph[2],
                ];
                let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
                q = [q[0] / n, q[1] / n, q[2] / n];
                ny[k] = q;
            }
            // accept only improvements (checked at the next iteration); keep the old point otherwise
            eval_truncations(ev, &ny[..nl], top, Derivatives::ValueOnly, buf);
            for k in 0..nl {
                if !live[k] {
                    continue;
                }
                let (a, b) = (chunk[k].0.num, chunk[k].0.den);
                let (an, bn) = (buf[a].v[k], buf[b].v[k]);
                if an / bn > g[k] {
                    y[k] = ny[k];
                } else {
                    step_cap[k] = len[k] * 0.25;
                    if step_cap[k] < 1e-12 {
                        live[k] = false;
                    }
                }
            }
        }
        for k in 0..nl {
            result.push((best[k], y[k]));
        }
    }
    result
}
