//! Length, width and thickness of a particle (Bullard & Garboczi 2013, after ASTM D 4791):
//! length L = longest segment between two surface points (the largest caliper width); width
//! W = largest caliper width perpendicular to L; thickness T = caliper width perpendicular to
//! both L and W. Computed from surface points (caliper accuracy ~ (point spacing)²).

use crate::math::directions::fibonacci_directions;
use std::f64::consts::PI;

#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A point set in structure-of-arrays layout, for fast extents along directions.
struct PointsSoa {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl PointsSoa {
    fn new(points: &[[f64; 3]]) -> Self {
        PointsSoa {
            x: points.iter().map(|p| p[0]).collect(),
            y: points.iter().map(|p| p[1]).collect(),
            z: points.iter().map(|p| p[2]).collect(),
        }
    }

    /// Indices of the lowest and highest points along each direction.
    fn extreme_points(&self, dirs: &[[f64; 3]]) -> Vec<(usize, usize)> {
        let mut out = Vec::with_capacity(dirs.len());
        for chunk in dirs.chunks(8) {
            let mut d = [[0.0; 8]; 3];
            for (k, v) in chunk.iter().enumerate() {
                for a in 0..3 {
                    d[a][k] = v[a];
                }
            }
            let e = extents8(&self.x, &self.y, &self.z, &d);
            for (&lo, &hi) in e[2].iter().zip(&e[3]).take(chunk.len()) {
                out.push((lo as usize, hi as usize));
            }
        }
        out
    }
}

/// For 8 directions at once (lane k ↔ `d[k]`): min and max of p·d over the points and the
/// indices where they occur (first occurrence).
#[inline(always)]
fn extents8_impl<F: crate::math::simd::MulAdd>(
    x: &[f64],
    y: &[f64],
    z: &[f64],
    d: &[[f64; 8]; 3],
) -> [[f64; 8]; 4] {
    const L: usize = 8;
    let (mut lo, mut hi) = ([f64::INFINITY; L], [f64::NEG_INFINITY; L]);
    // indices carried as f64 (exact below 2^53) so the selects stay in one register type
    let (mut ilo, mut ihi) = ([0.0f64; L], [0.0f64; L]);
    for (i, ((&xi, &yi), &zi)) in x.iter().zip(y).zip(z).enumerate() {
        let fi = i as f64;
        for k in 0..L {
            let v = F::fma(d[0][k], xi, F::fma(d[1][k], yi, d[2][k] * zi));
            if v < lo[k] {
                lo[k] = v;
                ilo[k] = fi;
            }
            if v > hi[k] {
                hi[k] = v;
                ihi[k] = fi;
            }
        }
    }
    [lo, hi, ilo, ihi]
}

crate::dispatch_kernel!(fn extents8(x: &[f64], y: &[f64], z: &[f64], d: &[[f64; 8]; 3]) -> [[f64; 8]; 4] => extents8_impl);

/// Convex hull (counter-clockwise, Andrew's monotone chain) of 2-D points.
fn hull_2d(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while h.len() >= start + 2 && turn(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
    }
    h
}

/// Width of a 2-D point set along the unit direction (cos a, sin a).
fn width_2d(pts: &[[f64; 2]], a: f64) -> f64 {
    let (s, c) = a.sin_cos();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in pts {
        let v = c * p[0] + s * p[1];
        lo = lo.min(v);
        hi = hi.max(v);
    }
    hi - lo
}

/// Length, width, thickness of a point set (Bullard & Garboczi 2013 / ASTM D 4791).
pub fn dimensions(points: &[[f64; 3]]) -> (f64, f64, f64) {
    if points.len() < 2 {
        return (0.0, 0.0, 0.0);
    }
    let soa = PointsSoa::new(points);
    // candidates: extreme points over many directions, then the exact diameter among them
    let mut cand: Vec<usize> = Vec::new();
    for (a, b) in soa.extreme_points(&fibonacci_directions(300)) {
        cand.push(a);
        cand.push(b);
    }
    cand.sort_unstable();
    cand.dedup();
    let (mut best, mut pa, mut pb) = (0.0, 0, 0);
    for (x, &i) in cand.iter().enumerate() {
        for &k in &cand[x + 1..] {
            let d = [
                points[i][0] - points[k][0],
                points[i][1] - points[k][1],
                points[i][2] - points[k][2],
            ];
            let l2 = dot(d, d);
            if l2 > best {
                best = l2;
                pa = i;
                pb = k;
            }
        }
    }
    let length = best.sqrt();
    let lv = [
        (points[pa][0] - points[pb][0]) / length,
        (points[pa][1] - points[pb][1]) / length,
        (points[pa][2] - points[pb][2]) / length,
    ];
    // orthonormal frame ⊥ L
    let helper = if lv[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let mut e1 = cross(lv, helper);
    let n1 = dot(e1, e1).sqrt();
    e1 = [e1[0] / n1, e1[1] / n1, e1[2] / n1];
    let e2 = cross(lv, e1);
    // widths ⊥ L are those of the projection on the plane (e1, e2), attained at its hull
    let hull = hull_2d(points.iter().map(|p| [dot(*p, e1), dot(*p, e2)]).collect());
    let steps = 180;
    let mut bw = (0.0, 0.0);
    for k in 0..steps {
        let a = PI * k as f64 / steps as f64;
        let w = width_2d(&hull, a);
        if w > bw.0 {
            bw = (w, a);
        }
    }
    // golden-section refinement around the best angle
    let (mut lo, mut hi) = (bw.1 - PI / steps as f64, bw.1 + PI / steps as f64);
    let gr = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..30 {
        let a1 = hi - gr * (hi - lo);
        let a2 = lo + gr * (hi - lo);
        if width_2d(&hull, a1) > width_2d(&hull, a2) {
            hi = a2;
        } else {
            lo = a1;
        }
    }
    let am = 0.5 * (lo + hi);
    let wm = width_2d(&hull, am);
    let (width, aw) = if wm > bw.0 { (wm, am) } else { bw };
    let thick = width_2d(&hull, aw + 0.5 * PI);
    (length, width, thick)
}
