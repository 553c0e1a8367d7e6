//! Star-shapedness with respect to a centre: how many times rays from the centre cross the
//! surface.

use super::{Bvh, RayHit, V3};

/// Ray statistics from a centre over (near-)uniform directions.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct StarReport {
    /// Number of directions cast.
    pub rays: usize,
    /// Share of directions that cross the surface more than once.
    pub multi_crossing_fraction: f64,
    /// Largest number of crossings along one ray.
    pub max_crossings: usize,
    /// Share of directions that hit nothing (holes, or a centre outside the surface).
    pub no_hit_fraction: f64,
}

impl StarReport {
    /// Whether every ray crosses exactly once.
    pub fn is_star_shaped(&self) -> bool {
        self.multi_crossing_fraction == 0.0 && self.no_hit_fraction == 0.0
    }
}

/// Tolerance below which two crossings along a ray count as one (shared edges/vertices).
pub fn merge_tol(bvh: &Bvh) -> f64 {
    1e-9 * bvh.scale
}

/// Cast `n` Fibonacci rays from `centre` and count crossings.
pub fn star_report(bvh: &Bvh, centre: V3, n: usize) -> StarReport {
    let dirs = crate::math::directions::fibonacci_directions(n);
    let mut hits: Vec<RayHit> = Vec::new();
    let (mut multi, mut none, mut maxc) = (0usize, 0usize, 0usize);
    let tol = merge_tol(bvh);
    for d in &dirs {
        bvh.ray_all(centre, V3::from(*d), 0.0, tol, &mut hits);
        match hits.len() {
            0 => none += 1,
            1 => {}
            _ => multi += 1,
        }
        maxc = maxc.max(hits.len());
    }
    StarReport {
        rays: n,
        multi_crossing_fraction: multi as f64 / n as f64,
        max_crossings: maxc,
        no_hit_fraction: none as f64 / n as f64,
    }
}
