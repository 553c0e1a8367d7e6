//! Triangle mesh of a star-shaped radial surface r(θ, φ): `rings` latitude rings at
//! θ_i = π i/(rings + 1), `2·rings` longitudes each, plus one vertex at each pole. Closed,
//! 2-manifold and consistently outward-oriented for r > 0; vertex normals from the analytic
//! gradient (pole normals from the adjacent faces).

use super::{TriMesh, V3};
use std::f64::consts::PI;

/// `f(θ, φ) -> (r, ∂r/∂θ, ∂r/∂φ)`; θ is never 0 or π for gradient calls. The poles are
/// evaluated with `f(0, 0)` and `f(π, 0)` and only r is used there.
pub fn radial_mesh(rings: usize, f: impl Fn(f64, f64) -> (f64, f64, f64)) -> TriMesh {
    let rings = rings.max(2);
    let nlon = 2 * rings;
    let mut v = Vec::with_capacity(rings * nlon + 2);
    let mut n = Vec::with_capacity(rings * nlon + 2);
    let (rn, _, _) = f(0.0, 0.0);
    v.push(V3::new(0.0, 0.0, rn));
    n.push(V3::z());
    for i in 1..=rings {
        let t = PI * i as f64 / (rings + 1) as f64;
        let (st, ct) = t.sin_cos();
        for j in 0..nlon {
            let p = 2.0 * PI * j as f64 / nlon as f64;
            let (sp, cp) = p.sin_cos();
            let (r, rt, rp) = f(t, p);
            let er = V3::new(st * cp, st * sp, ct);
            let et = V3::new(ct * cp, ct * sp, -st);
            let ep = V3::new(-sp, cp, 0.0);
            v.push(er * r);
            let nn = er * r - et * rt - ep * (rp / st);
            n.push(nn.try_normalize(0.0).unwrap_or(er));
        }
    }
    let (rs, _, _) = f(PI, 0.0);
    v.push(V3::new(0.0, 0.0, -rs));
    n.push(-V3::z());
    let south = (v.len() - 1) as u32;
    let idx = |i: usize, j: usize| (1 + (i - 1) * nlon + (j % nlon)) as u32;
    let mut faces = Vec::with_capacity(2 * rings * nlon);
    for j in 0..nlon {
        faces.push([0, idx(1, j), idx(1, j + 1)]);
    }
    for i in 1..rings {
        for j in 0..nlon {
            let (u0, u1, l0, l1) = (idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1));
            faces.push([u0, l0, l1]);
            faces.push([u0, l1, u1]);
        }
    }
    for j in 0..nlon {
        faces.push([south, idx(rings, j + 1), idx(rings, j)]);
    }
    let mut m = TriMesh::new(v, faces);
    // pole normals: mean of adjacent face normals
    let mut pn = [V3::zeros(), V3::zeros()];
    for (fi, f) in m.faces.iter().enumerate() {
        let k = if f[0] == 0 {
            0
        } else if f[0] == south {
            1
        } else {
            continue;
        };
        let [a, b, c] = m.tri(fi);
        pn[k] += (b - a).cross(&(c - a));
    }
    n[0] = pn[0].try_normalize(0.0).unwrap_or(V3::z());
    n[south as usize] = pn[1].try_normalize(0.0).unwrap_or(-V3::z());
    m.normals = Some(n);
    m
}
