//! Surface integrals of a particle on Gauss–Legendre grids (Gauss–Legendre in cos θ, uniform
//! in φ): volume and moments (exact for band-limited integrands), area, ∫K dA and ∫H dA
//! (converged by refinement in `mass_properties`), and the surface points for calipers.
//!
//! Per ring, the Fourier coefficients in φ of r and its θ-derivatives are formed once (O(K²));
//! the nodes of the ring are then evaluated [`LANES`] at a time — the sum over orders and the
//! differential geometry run in lanes, which the compiler vectorises. Gauss–Legendre rules are
//! planned once per process and shared ([`gauss_legendre`]).

// Lane loops index several fixed-size arrays at once; that is what the vectoriser wants.
#![allow(clippy::needless_range_loop)]

use crate::math::LegendreTable;
use crate::math::coeffs::{tri_index, tri_len};
use crate::math::simd::{MulAdd, NoFma};
use crate::math::{GaussLegendre, ShCoeffs};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::{Arc, Mutex, OnceLock};

const LANES: usize = 8;

/// The n-point Gauss–Legendre rule, computed once per process and shared (the rules of the
/// refinement sequences of `measure` recur for every particle).
pub(crate) fn gauss_legendre(n: usize) -> Arc<GaussLegendre> {
    static CACHE: OnceLock<Mutex<HashMap<usize, Arc<GaussLegendre>>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(g) = cache.lock().ok().and_then(|m| m.get(&n).cloned()) {
        return g;
    }
    let g = Arc::new(GaussLegendre::new(n));
    if let Ok(mut m) = cache.lock() {
        if m.len() > 256 {
            m.clear();
        }
        m.insert(n, g.clone());
    }
    g
}

/// A product quadrature rule on the sphere (Gauss–Legendre in cos θ, `nlon` uniform
/// longitudes) with the trigonometric tables of its longitudes up to order `lmax`.
pub(crate) struct SurfaceQuadrature {
    /// The rule in cos θ (one ring per node).
    pub gl: Arc<GaussLegendre>,
    /// Longitudes per ring.
    pub nlon: usize,
    tabs: Tables,
    /// Largest order m of the trigonometric tables.
    pub lmax: usize,
}

/// cos(mφ_j), sin(mφ_j) at [m * stride + j] for m ≤ max(lmax, 1) (m-major: lanes run along
/// j); `stride` is nlon rounded up to [`LANES`]. Padded lanes (j ≥ nlon) repeat the ring, so
/// whatever a kernel computes there is finite; kernels weight them zero.
pub(super) struct Tables {
    nlon: usize,
    stride: usize,
    cos_mj: Vec<f64>,
    sin_mj: Vec<f64>,
}

impl Tables {
    pub(super) fn new(nlon: usize, lmax: usize) -> Self {
        // cos(2πk/nlon) once; cos(mφ_j) = cos(2π (m j mod nlon)/nlon) exactly by index
        let base: Vec<(f64, f64)> = (0..nlon)
            .map(|k| (2.0 * PI * k as f64 / nlon as f64).sin_cos())
            .collect();
        let mt = lmax.max(1);
        let stride = nlon.div_ceil(LANES) * LANES;
        let mut cos_mj = vec![0.0; stride * (mt + 1)];
        let mut sin_mj = vec![0.0; stride * (mt + 1)];
        // the padding repeats the ring (j mod nlon), so padded lanes hold finite values
        for m in 0..=mt {
            for j in 0..stride {
                let (s, c) = base[(m * j) % nlon];
                cos_mj[m * stride + j] = c;
                sin_mj[m * stride + j] = s;
            }
        }
        Tables {
            nlon,
            stride,
            cos_mj,
            sin_mj,
        }
    }

    /// cos(mφ_j), sin(mφ_j) for j = j0 .. j0 + LANES (j0 a multiple of LANES).
    #[inline(always)]
    fn lanes(&self, m: usize, j0: usize) -> (&[f64; LANES], &[f64; LANES]) {
        let o = m * self.stride + j0;
        let c = self.cos_mj[o..o + LANES].try_into().expect("lane slice");
        let s = self.sin_mj[o..o + LANES].try_into().expect("lane slice");
        (c, s)
    }
}

impl SurfaceQuadrature {
    /// The rule exact for integrands of band limit `band` (≥ 2 rings), with tables up to `lmax`.
    pub fn for_band(band: usize, lmax: usize) -> Self {
        let nlat = (band + 2).div_ceil(2).max(2);
        let nlon = crate::math::grid::good_fft_size((band + 1).max(2 * nlat).max(4));
        Self::with_shape(nlat, nlon, lmax)
    }

    /// The rule with `nlat` rings and `nlon` longitudes, tables up to order `lmax`.
    pub fn with_shape(nlat: usize, nlon: usize, lmax: usize) -> Self {
        SurfaceQuadrature {
            gl: gauss_legendre(nlat),
            nlon,
            tabs: Tables::new(nlon, lmax),
            lmax,
        }
    }

    /// Number of rings.
    pub fn nlat(&self) -> usize {
        self.gl.len()
    }
}

/// r and its derivatives in (θ, φ) at the lanes of one batch of nodes of a ring.
#[derive(Debug, Clone, Copy, Default)]
struct NodeLanes {
    r: [f64; LANES],
    rt: [f64; LANES],
    rp: [f64; LANES],
    rtt: [f64; LANES],
    rtp: [f64; LANES],
    rpp: [f64; LANES],
}

/// Per-ring Fourier coefficients: [A0, B0, A1, B1, A2, B2] per order (value, ∂θ, ∂θθ).
pub(super) struct RingFourier {
    rec: LegendreTable,
    p: Vec<f64>,
    dp: Vec<f64>,
    q: Vec<f64>,
    d2p: Vec<f64>,
    pub(super) fm: Vec<[f64; 6]>,
    fm_odd: Vec<[f64; 6]>,
    /// The mirror ring's coefficients after [`RingFourier::compute_mirrored`].
    pub(super) fm_south: Vec<[f64; 6]>,
}

impl RingFourier {
    pub(super) fn new(l: usize) -> Self {
        let n = tri_len(l);
        RingFourier {
            rec: LegendreTable::new(l),
            p: vec![0.0; n],
            dp: vec![0.0; n],
            q: vec![0.0; n],
            d2p: vec![0.0; n],
            fm: vec![[0.0; 6]; l + 1],
            fm_odd: vec![[0.0; 6]; l + 1],
            fm_south: vec![[0.0; 6]; l + 1],
        }
    }

    pub(super) fn compute(&mut self, c: &ShCoeffs, ct: f64, st: f64, second: bool) {
        self.compute_parts(c, ct, st, second);
        for (f, o) in self.fm.iter_mut().zip(&self.fm_odd) {
            for q in 0..6 {
                f[q] += o[q];
            }
        }
    }

    /// The ring at (`ct`, `st`) into `fm` and its mirror ring at (−`ct`, `st`) into `fm_south`,
    /// from one Legendre evaluation: P̄_n^m(−x) = (−1)^{n+m} P̄_n^m(x), so with E and O the
    /// sums over even and odd n + m, the mirror takes E − O for values and ∂θθ and O − E for ∂θ.
    pub(super) fn compute_mirrored(&mut self, c: &ShCoeffs, ct: f64, st: f64, second: bool) {
        self.compute_parts(c, ct, st, second);
        for ((f, o), s) in self.fm.iter_mut().zip(&self.fm_odd).zip(&mut self.fm_south) {
            for q in 0..6 {
                let (e, od) = (f[q], o[q]);
                f[q] = e + od;
                s[q] = if q == 2 || q == 3 { od - e } else { e - od };
            }
        }
    }

    /// Even (n + m) sums into `fm`, odd ones into `fm_odd`.
    fn compute_parts(&mut self, c: &ShCoeffs, ct: f64, st: f64, second: bool) {
        let l = c.degree();
        self.rec
            .compute(ct, st, &mut self.p, &mut self.dp, &mut self.q);
        if second {
            self.rec
                .second_derivative(ct, st, &self.p, &self.dp, &mut self.d2p);
        }
        let (a, b) = (c.a_slice(), c.b_slice());
        for (m, (fe, fo)) in self.fm.iter_mut().zip(&mut self.fm_odd).enumerate() {
            let mut acc = [[0.0; 6]; 2];
            for nn in m..=l {
                let k = tri_index(nn, m);
                let x = &mut acc[(nn + m) % 2];
                x[0] += a[k] * self.p[k];
                x[1] += b[k] * self.p[k];
                x[2] += a[k] * self.dp[k];
                x[3] += b[k] * self.dp[k];
                if second {
                    x[4] += a[k] * self.d2p[k];
                    x[5] += b[k] * self.d2p[k];
                }
            }
            *fe = acc[0];
            *fo = acc[1];
        }
    }
}

/// Nodes j0 .. j0 + LANES of a ring with Fourier coefficients `fm` into `plus`, and their
/// mirrors −φ_j (= node nlon − j) into `minus`: the cosine part is even in φ and the sine part
/// odd, so one pass over the orders serves both. Callers weight lanes that are not nodes (or
/// not distinct mirrors) by zero.
#[inline(always)]
fn ring_nodes<F: MulAdd>(
    fm: &[[f64; 6]],
    tabs: &Tables,
    j0: usize,
    second: bool,
    plus: &mut NodeLanes,
    minus: &mut NodeLanes,
) {
    // cosine parts into `plus`, sine parts into `minus`, combined at the end
    let (cp, sp) = (plus, minus);
    *cp = NodeLanes::default();
    *sp = NodeLanes::default();
    for (m, f) in fm.iter().enumerate() {
        let (c, s) = tabs.lanes(m, j0);
        let mf = m as f64;
        let m2 = mf * mf;
        for k in 0..LANES {
            cp.r[k] = F::fma(f[0], c[k], cp.r[k]);
            sp.r[k] = F::fma(f[1], s[k], sp.r[k]);
            cp.rt[k] = F::fma(f[2], c[k], cp.rt[k]);
            sp.rt[k] = F::fma(f[3], s[k], sp.rt[k]);
            cp.rp[k] = F::fma(mf * f[1], c[k], cp.rp[k]);
            sp.rp[k] = F::fma(-mf * f[0], s[k], sp.rp[k]);
        }
        if second {
            for k in 0..LANES {
                cp.rtt[k] = F::fma(f[4], c[k], cp.rtt[k]);
                sp.rtt[k] = F::fma(f[5], s[k], sp.rtt[k]);
                cp.rtp[k] = F::fma(mf * f[3], c[k], cp.rtp[k]);
                sp.rtp[k] = F::fma(-mf * f[2], s[k], sp.rtp[k]);
                cp.rpp[k] = F::fma(-m2 * f[0], c[k], cp.rpp[k]);
                sp.rpp[k] = F::fma(-m2 * f[1], s[k], sp.rpp[k]);
            }
        }
    }
    let combine = |c: &mut [f64; LANES], s: &mut [f64; LANES]| {
        for k in 0..LANES {
            let (x, y) = (c[k], s[k]);
            c[k] = x + y;
            s[k] = x - y;
        }
    };
    combine(&mut cp.r, &mut sp.r);
    combine(&mut cp.rt, &mut sp.rt);
    combine(&mut cp.rp, &mut sp.rp);
    if second {
        combine(&mut cp.rtt, &mut sp.rtt);
        combine(&mut cp.rtp, &mut sp.rtp);
        combine(&mut cp.rpp, &mut sp.rpp);
    }
}

/// Weights of the lanes of nodes j0 .. j0 + LANES of a ring of `nlon` nodes visited up to
/// nlon/2: 1 for a node, and 1 for its mirror nlon − j where that is a different node.
#[inline(always)]
fn mirror_weights(nlon: usize, j0: usize) -> ([f64; LANES], [f64; LANES]) {
    let half = nlon / 2;
    let mut wp = [0.0; LANES];
    let mut wm = [0.0; LANES];
    for k in 0..LANES {
        let j = j0 + k;
        if j <= half {
            wp[k] = 1.0;
            if j > 0 && 2 * j < nlon {
                wm[k] = 1.0;
            }
        }
    }
    (wp, wm)
}

/// Surface integrals on one grid.
pub(crate) struct SurfaceSums {
    /// Enclosed volume (Eq. 14).
    pub volume: f64,
    /// First moments ∫ x dV about the origin.
    pub m1: [f64; 3],
    /// Inertia tensor about the origin, unit density: ∫ (|x|² δ − x xᵀ) dV.
    pub j: [[f64; 3]; 3],
    /// Surface area.
    pub area: f64,
    /// ∫ K dA on this grid (not converged; Gauss–Bonnet gives 4π).
    pub gauss: f64,
    /// ∫ H dA on this grid.
    pub mean: f64,
    /// The surface points, when asked for (for the calipers).
    pub points: Vec<[f64; 3]>,
    /// Smallest r on the grid.
    pub rmin: f64,
    /// Largest r on the grid.
    pub rmax: f64,
    /// (θ, φ) of the smallest r on the grid.
    pub argmin: (f64, f64),
}

/// Volume ⅓∫r³dΩ only (no second derivatives), on `grid`.
pub(crate) fn volume_on(c: &ShCoeffs, grid: &SurfaceQuadrature) -> f64 {
    assert!(c.degree() <= grid.lmax, "grid tables too short");
    let mut rf = RingFourier::new(c.degree());
    let (mut plus, mut minus) = (NodeLanes::default(), NodeLanes::default());
    let dphi = 2.0 * PI / grid.nlon as f64;
    let mut v = 0.0;
    for i in 0..grid.nlat() {
        let (ct, st) = (grid.gl.cos_theta[i], grid.gl.sin_theta[i]);
        rf.compute(c, ct, st, false);
        let w = grid.gl.weights[i] * dphi;
        let mut acc = [0.0; LANES];
        for j0 in (0..=grid.nlon / 2).step_by(LANES) {
            ring_nodes::<NoFma>(&rf.fm, &grid.tabs, j0, false, &mut plus, &mut minus);
            let (wp, wm) = mirror_weights(grid.nlon, j0);
            for k in 0..LANES {
                let (a, b) = (plus.r[k], minus.r[k]);
                acc[k] += wp[k] * a * a * a + wm[k] * b * b * b;
            }
        }
        v += w * acc.iter().sum::<f64>() / 3.0;
    }
    v
}

/// Sums of one ring: the 13 integrands (r³/3, ¼r⁴û, ⅕r⁵(I − ûûᵀ) as xx yy zz xy xz yz,
/// |X_θ × X_φ|, K|X_θ × X_φ|, H|X_θ × X_φ|) over its nodes, and its r extremes.
#[derive(Debug, Clone, Copy)]
pub(super) struct RingSums {
    pub(super) sums: [f64; 13],
    rmin: f64,
    jmin: usize,
    rmax: f64,
}

/// The 13 integrands of [`RingSums`] at the lanes of `nd`, nodes at azimuths with cosines
/// `cp` and sines `sp` on the ring (`ct`, `st`).
#[inline(always)]
fn node_integrands(
    nd: &NodeLanes,
    cp: &[f64; LANES],
    sp: &[f64; LANES],
    ct: f64,
    st: f64,
) -> [[f64; LANES]; 13] {
    let mut contrib = [[0.0; LANES]; 13];
    for k in 0..LANES {
        let (cpk, spk) = (cp[k], sp[k]);
        let u = [st * cpk, st * spk, ct];
        let ut = [ct * cpk, ct * spk, -st];
        let up = [-st * spk, st * cpk, 0.0];
        let upp = [-st * cpk, -st * spk, 0.0];
        let utp = [-ct * spk, ct * cpk, 0.0];
        let (r, rt, rp) = (nd.r[k], nd.rt[k], nd.rp[k]);
        let (rtt, rtp, rpp) = (nd.rtt[k], nd.rtp[k], nd.rpp[k]);
        let r3 = r * r * r;
        contrib[0][k] = r3 / 3.0;
        let r4 = 0.25 * r3 * r;
        contrib[1][k] = r4 * u[0];
        contrib[2][k] = r4 * u[1];
        contrib[3][k] = r4 * u[2];
        let r5 = 0.2 * r3 * r * r;
        contrib[4][k] = r5 * (1.0 - u[0] * u[0]);
        contrib[5][k] = r5 * (1.0 - u[1] * u[1]);
        contrib[6][k] = r5 * (1.0 - u[2] * u[2]);
        contrib[7][k] = -r5 * u[0] * u[1];
        contrib[8][k] = -r5 * u[0] * u[2];
        contrib[9][k] = -r5 * u[1] * u[2];
        let mut xt = [0.0; 3];
        let mut xp = [0.0; 3];
        let mut xtt = [0.0; 3];
        let mut xtp = [0.0; 3];
        let mut xpp = [0.0; 3];
        for a in 0..3 {
            xt[a] = rt * u[a] + r * ut[a];
            xp[a] = rp * u[a] + r * up[a];
            xtt[a] = rtt * u[a] + 2.0 * rt * ut[a] - r * u[a];
            xtp[a] = rtp * u[a] + rt * up[a] + rp * ut[a] + r * utp[a];
            xpp[a] = rpp * u[a] + 2.0 * rp * up[a] + r * upp[a];
        }
        let nv = [
            xt[1] * xp[2] - xt[2] * xp[1],
            xt[2] * xp[0] - xt[0] * xp[2],
            xt[0] * xp[1] - xt[1] * xp[0],
        ];
        let jac = (nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]).sqrt(); // |X_θ × X_φ|
        let ij = 1.0 / jac;
        let dotn = |x: [f64; 3]| (x[0] * nv[0] + x[1] * nv[1] + x[2] * nv[2]) * ij;
        let e = xt[0] * xt[0] + xt[1] * xt[1] + xt[2] * xt[2];
        let f = xt[0] * xp[0] + xt[1] * xp[1] + xt[2] * xp[2];
        let g = xp[0] * xp[0] + xp[1] * xp[1] + xp[2] * xp[2];
        let (l2, m2, n2) = (dotn(xtt), dotn(xtp), dotn(xpp));
        let egf = e * g - f * f;
        contrib[10][k] = jac;
        contrib[11][k] = (l2 * n2 - m2 * m2) / egf * jac;
        contrib[12][k] = -(e * n2 - 2.0 * f * m2 + g * l2) / (2.0 * egf) * jac;
    }
    contrib
}

/// Nodes j ≤ nlon/2 of the ring and their mirrors −φ_j together ([`ring_nodes`]).
#[inline(always)]
fn ring_sums_impl<F: MulAdd>(
    fm: &[[f64; 6]],
    tabs: &Tables,
    ct: f64,
    st: f64,
    points: Option<&mut Vec<[f64; 3]>>,
) -> RingSums {
    let nlon = tabs.nlon;
    let (mut plus, mut minus) = (NodeLanes::default(), NodeLanes::default());
    let mut acc = [[0.0; LANES]; 13];
    let mut out = RingSums {
        sums: [0.0; 13],
        rmin: f64::INFINITY,
        jmin: 0,
        rmax: f64::NEG_INFINITY,
    };
    let mut points = points;
    for j0 in (0..=nlon / 2).step_by(LANES) {
        ring_nodes::<F>(fm, tabs, j0, true, &mut plus, &mut minus);
        let (cp, sp) = tabs.lanes(1, j0);
        let mut sm = [0.0; LANES];
        for k in 0..LANES {
            sm[k] = -sp[k];
        }
        let (wp, wm) = mirror_weights(nlon, j0);
        let cplus = node_integrands(&plus, cp, sp, ct, st);
        let cminus = node_integrands(&minus, cp, &sm, ct, st);
        for q in 0..13 {
            for k in 0..LANES {
                acc[q][k] = F::fma(wp[k], cplus[q][k], F::fma(wm[k], cminus[q][k], acc[q][k]));
            }
        }
        for k in 0..LANES {
            let j = j0 + k;
            for (nd, w, jj, s) in [(&plus, wp[k], j, sp[k]), (&minus, wm[k], nlon - j, sm[k])] {
                if w == 0.0 {
                    continue;
                }
                let r = nd.r[k];
                if r < out.rmin {
                    out.rmin = r;
                    out.jmin = jj;
                }
                out.rmax = out.rmax.max(r);
                if let Some(p) = points.as_deref_mut() {
                    p.push([r * st * cp[k], r * st * s, r * ct]);
                }
            }
        }
    }
    for q in 0..13 {
        out.sums[q] = acc[q].iter().sum();
    }
    out
}

crate::dispatch_kernel!(pub(super) fn ring_sums(fm: &[[f64; 6]], tabs: &Tables, ct: f64, st: f64, points: Option<&mut Vec<[f64; 3]>>) -> RingSums => ring_sums_impl);

/// All surface integrals of `c` (degree ≤ grid.lmax) on `grid`.
pub(crate) fn surface_sums(
    c: &ShCoeffs,
    grid: &SurfaceQuadrature,
    keep_points: bool,
) -> SurfaceSums {
    let mut s = SurfaceSums {
        volume: 0.0,
        m1: [0.0; 3],
        j: [[0.0; 3]; 3],
        area: 0.0,
        gauss: 0.0,
        mean: 0.0,
        points: Vec::new(),
        rmin: f64::INFINITY,
        rmax: f64::NEG_INFINITY,
        argmin: (0.0, 0.0),
    };
    if keep_points {
        s.points.reserve(grid.nlat() * grid.nlon);
    }
    assert!(c.degree() <= grid.lmax, "grid tables too short");
    let mut rf = RingFourier::new(c.degree());
    let dphi = 2.0 * PI / grid.nlon as f64;
    let nlat = grid.nlat();
    // Gauss–Legendre rings are symmetric: ring nlat − 1 − i mirrors ring i, same weight
    for i in 0..nlat.div_ceil(2) {
        let (ct, st) = (grid.gl.cos_theta[i], grid.gl.sin_theta[i]);
        let mirrored = nlat - 1 - i != i;
        if mirrored {
            rf.compute_mirrored(c, ct, st, true);
        } else {
            rf.compute(c, ct, st, true);
        }
        let w = grid.gl.weights[i] * dphi;
        let rings: &[(&[[f64; 6]], f64)] = if mirrored {
            &[(&rf.fm, ct), (&rf.fm_south, -ct)]
        } else {
            &[(&rf.fm, ct)]
        };
        for &(fm, ct) in rings {
            let pts = if keep_points {
                Some(&mut s.points)
            } else {
                None
            };
            let rs = ring_sums(fm, &grid.tabs, ct, st, pts);
            s.add_ring(&rs, w, ct, st, grid.nlon);
        }
    }
    s
}

impl SurfaceSums {
    /// Adds one ring's sums with quadrature weight `w` (for dΩ).
    fn add_ring(&mut self, rs: &RingSums, w: f64, ct: f64, st: f64, nlon: usize) {
        // weights w are for dΩ = sin θ dθ dφ: divide by sin θ for dθ dφ
        let wq = w / st;
        let sum = &rs.sums;
        self.volume += w * sum[0];
        for a in 0..3 {
            self.m1[a] += w * sum[1 + a];
        }
        let (jxx, jyy, jzz) = (w * sum[4], w * sum[5], w * sum[6]);
        let (jxy, jxz, jyz) = (w * sum[7], w * sum[8], w * sum[9]);
        self.j[0][0] += jxx;
        self.j[1][1] += jyy;
        self.j[2][2] += jzz;
        self.j[0][1] += jxy;
        self.j[1][0] += jxy;
        self.j[0][2] += jxz;
        self.j[2][0] += jxz;
        self.j[1][2] += jyz;
        self.j[2][1] += jyz;
        self.area += wq * sum[10];
        self.gauss += wq * sum[11];
        self.mean += wq * sum[12];
        if rs.rmin < self.rmin {
            self.rmin = rs.rmin;
            self.argmin = (st.atan2(ct), 2.0 * PI * rs.jmin as f64 / nlon as f64);
        }
        self.rmax = self.rmax.max(rs.rmax);
    }
}

/// Σ over m ≡ `m0` (mod 2), m ≤ n, of the six products of degree n times cos/sin(mφ) at lanes j0…
#[inline(always)]
fn parity_sums<F: MulAdd>(
    prod: &[[f64; 6]],
    tabs: &Tables,
    base: usize,
    n: usize,
    m0: usize,
    j0: usize,
) -> [[f64; LANES]; 6] {
    let mut a = [[0.0; LANES]; 6];
    for m in (m0..=n).step_by(2) {
        let f = &prod[base + m];
        let (c, s) = tabs.lanes(m, j0);
        for k in 0..LANES {
            a[0][k] = F::fma(f[0], c[k], a[0][k]);
            a[1][k] = F::fma(f[1], s[k], a[1][k]);
            a[2][k] = F::fma(f[2], c[k], a[2][k]);
            a[3][k] = F::fma(f[3], s[k], a[3][k]);
            a[4][k] = F::fma(f[5], c[k], a[4][k]);
            a[5][k] = F::fma(-f[4], s[k], a[5][k]);
        }
    }
    a
}

/// One pair of mirror rings (θ, π − θ) for [`by_degree_volume_area`]. `prod` holds, for every
/// (n, m) of the northern ring (triangular layout), [a P̄, b P̄, a ∂θP̄, b ∂θP̄, m a P̄/sin θ,
/// m b P̄/sin θ]. Two symmetries let one pass over the terms serve four nodes:
/// - in θ, P̄_n^m(−x) = (−1)^{n+m} P̄_n^m(x): the southern ring's per-degree sums are the even
///   (n + m) part minus the odd part (∂θ flips the sign, which the area does not see);
///   `south = false` (equator ring) weights the southern node 0;
/// - in φ, cos mφ is even and sin mφ odd: node −φ_j = φ_{nlon−j} takes the cosine part minus
///   the sine part. Only nodes j ≤ nlon/2 are visited; nodes 0 and nlon/2 are their own mirror.
#[inline(always)]
fn by_degree_ring_pair_impl<F: MulAdd>(
    l: usize,
    prod: &[[f64; 6]],
    tabs: &Tables,
    south: bool,
    vol: &mut [[f64; LANES]],
    area: &mut [[f64; LANES]],
) {
    let nlon = tabs.nlon;
    let half = nlon / 2;
    let sw = if south { 1.0 } else { 0.0 };
    for j0 in (0..=half).step_by(LANES) {
        // weights [node][lane] of node j (visited) and of its mirror nlon − j (if distinct),
        // north then south
        let mut wts = [[0.0; LANES]; 4];
        for k in 0..LANES {
            let j = j0 + k;
            if j <= half {
                wts[0][k] = 1.0;
                wts[2][k] = sw;
                if j > 0 && 2 * j < nlon {
                    wts[1][k] = 1.0;
                    wts[3][k] = sw;
                }
            }
        }
        // running truncation sums [node][value, θ, φ]; nodes: north ±φ, south ±φ
        let mut acc_r = [[[0.0; LANES]; 3]; 4];
        for n in 0..=l {
            let base = n * (n + 1) / 2;
            // [parity][field: value c, value s, θ c, θ s, φ c, φ s]; parity 0: n + m even
            let ps = [
                parity_sums::<F>(prod, tabs, base, n, n % 2, j0),
                parity_sums::<F>(prod, tabs, base, n, (n + 1) % 2, j0),
            ];
            // (simple lane loops: a branch or a dynamic index inside them defeats the vectoriser)
            for q in 0..3 {
                for k in 0..LANES {
                    let (ce, se) = (ps[0][2 * q][k], ps[0][2 * q + 1][k]);
                    let (co, so) = (ps[1][2 * q][k], ps[1][2 * q + 1][k]);
                    let (cn, sn) = (ce + co, se + so);
                    let (cs, ss) = (ce - co, se - so);
                    acc_r[0][q][k] += cn + sn;
                    acc_r[1][q][k] += cn - sn;
                    acc_r[2][q][k] += cs + ss;
                    acc_r[3][q][k] += cs - ss;
                }
            }
            // r³ here, ⅓ applied by the caller
            for (node, w) in acc_r.iter().zip(&wts) {
                for k in 0..LANES {
                    let (r, t, p) = (node[0][k], node[1][k], node[2][k]);
                    let qn = F::fma(r, r, F::fma(t, t, p * p));
                    vol[n][k] = F::fma(w[k] * r * r, r, vol[n][k]);
                    area[n][k] = F::fma(w[k] * r, qn.sqrt(), area[n][k]);
                }
            }
        }
    }
}

crate::dispatch_kernel!(fn by_degree_ring_pair(l: usize, prod: &[[f64; 6]], tabs: &Tables, south: bool, vol: &mut [[f64; LANES]], area: &mut [[f64; LANES]]) => by_degree_ring_pair_impl);

/// Volume ⅓∫r_k³dΩ and area of every truncation r_k, k = 0..=degree, on `grid` (one pass:
/// per-degree contributions, prefix sums over n at every node; mirror rings in pairs).
pub(crate) fn by_degree_volume_area(
    c: &ShCoeffs,
    grid: &SurfaceQuadrature,
) -> (Vec<f64>, Vec<f64>) {
    let l = c.degree();
    assert!(l <= grid.lmax, "grid tables too short");
    let rec = LegendreTable::new(l);
    let nt = tri_len(l);
    let (mut p, mut dp, mut q) = (vec![0.0; nt], vec![0.0; nt], vec![0.0; nt]);
    let mut prod = vec![[0.0; 6]; nt];
    let mut vol = vec![0.0; l + 1];
    let mut area = vec![0.0; l + 1];
    let mut vl = vec![[0.0; LANES]; l + 1];
    let mut al = vec![[0.0; LANES]; l + 1];
    let dphi = 2.0 * PI / grid.nlon as f64;
    let (a, b) = (c.a_slice(), c.b_slice());
    let nlat = grid.nlat();
    // Gauss–Legendre rings are symmetric: ring nlat − 1 − i mirrors ring i, same weight
    for i in 0..nlat.div_ceil(2) {
        let (ct, st) = (grid.gl.cos_theta[i], grid.gl.sin_theta[i]);
        let south = nlat - 1 - i != i;
        rec.compute(ct, st, &mut p, &mut dp, &mut q);
        for n in 0..=l {
            for m in 0..=n {
                let k = tri_index(n, m);
                let mf = m as f64;
                prod[k] = [
                    a[k] * p[k],
                    b[k] * p[k],
                    a[k] * dp[k],
                    b[k] * dp[k],
                    mf * a[k] * q[k],
                    mf * b[k] * q[k],
                ];
            }
        }
        for x in vl.iter_mut().chain(al.iter_mut()) {
            *x = [0.0; LANES];
        }
        by_degree_ring_pair(l, &prod, &grid.tabs, south, &mut vl, &mut al);
        let w = grid.gl.weights[i] * dphi;
        for n in 0..=l {
            vol[n] += w / 3.0 * vl[n].iter().sum::<f64>();
            area[n] += w * al[n].iter().sum::<f64>();
        }
    }
    (vol, area)
}
