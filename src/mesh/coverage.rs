//! How well scattered points cover the sphere of directions from a centre, and whether they are
//! single-valued in radius there: the point-cloud counterpart of the star-shapedness report.

use super::V3;

/// Direction coverage of a point cloud.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct Coverage {
    /// Equal-area direction bins (20 bands in cos θ × 40 in φ).
    pub bins: usize,
    /// Share of the bins (= of the solid angle) holding no point: the scan does not see those
    /// directions and the fit extrapolates there.
    pub empty_fraction: f64,
    /// Share of the non-empty bins whose radii spread by more than 30 % of their median: the
    /// points are not single-valued in r there (overhangs, interior points, second layers).
    pub multi_valued_fraction: f64,
}

/// Coverage of `pts` (relative to the centre).
pub fn coverage(pts: &[V3]) -> Coverage {
    const NT: usize = 20;
    const NP: usize = 40;
    let mut radii: Vec<Vec<f64>> = vec![Vec::new(); NT * NP];
    for p in pts {
        let r = p.norm();
        if r == 0.0 {
            continue;
        }
        let u = ((1.0 - p.z / r) * 0.5 * NT as f64)
            .floor()
            .clamp(0.0, (NT - 1) as f64) as usize;
        let phi = p.y.atan2(p.x) + std::f64::consts::PI;
        let v = ((phi / (2.0 * std::f64::consts::PI)) * NP as f64)
            .floor()
            .clamp(0.0, (NP - 1) as f64) as usize;
        radii[u * NP + v].push(r);
    }
    let mut empty = 0;
    let mut multi = 0;
    for b in &mut radii {
        if b.is_empty() {
            empty += 1;
            continue;
        }
        b.sort_by(f64::total_cmp);
        let med = b[b.len() / 2];
        if (b[b.len() - 1] - b[0]) > 0.3 * med {
            multi += 1;
        }
    }
    let n = NT * NP;
    Coverage {
        bins: n,
        empty_fraction: empty as f64 / n as f64,
        multi_valued_fraction: multi as f64 / (n - empty).max(1) as f64,
    }
}
