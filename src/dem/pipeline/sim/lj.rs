//! The paper's pairwise Lennard-Jones asperity interaction in the simulator (Sec. 4, the
//! two-particle demonstration; the law in [`crate::dem::law::lj_pair`], the pair search in
//! [`crate::dem::query::asperity_pairs`]). Scene `[contact] law = "lj-pair"`.
//!
//! * Broad phase: pairs whose bounding spheres are within the cut-off r_c (margin r_c).
//! * Forces: U = Σ_i Σ_j a_i a_j φ(r_ij) per body pair; F_A = −F_B exactly and the torques
//!   balance (module docs of `asperity_pairs`), moved to the physical centroids.
//! * Ledger: U (negative in the well) is the `elastic` column, so `total` is conserved up to
//!   the integrator's O(dt²) error; `contacts` counts body pairs with an asperity pair within
//!   r_c. The law is conservative: no dissipation, no wear.
//! * Refused with it (scene errors): walls, abrasion, fidelity rules, damping or friction.

use super::{Body, SimError, Simulation, image_shift};
use crate::dem::law::lj_pair::{INNER, LjPair};
use crate::dem::pipeline::scene::Scene;
use crate::dem::query::asperity_pairs::{AsperityScratch, LjPairResult, lj_pair_forces};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::cell::RefCell;

thread_local! {
    /// One scratch per worker thread, kept between steps (no allocation once grown).
    static SCRATCH: RefCell<AsperityScratch> = RefCell::new(AsperityScratch::default());
}

fn bad(key: &str, msg: impl Into<String>) -> SimError {
    SimError::Scene {
        key: key.into(),
        msg: msg.into(),
    }
}

/// Checks of a scene with `law = "lj-pair"` (the keys shared with other laws are checked by
/// `Scene::validate`); also refuses `cutoff` with any other law.
pub(crate) fn validate(scene: &Scene) -> Result<(), SimError> {
    let c = &scene.contact;
    if c.law != "lj-pair" {
        if c.cutoff.is_some() {
            return Err(bad(
                "contact.cutoff",
                format!("belongs to law = \"lj-pair\", not `{}`", c.law),
            ));
        }
        return Ok(());
    }
    law_of(scene)?;
    if !scene.walls.is_empty() {
        return Err(bad(
            "walls",
            "the lj-pair law acts between particles only; a scene with it has no [[walls]]",
        ));
    }
    if scene.abrasion.is_some() || scene.material.iter().any(|m| m.wear_coefficient > 0.0) {
        return Err(bad(
            "abrasion",
            "the lj-pair law has no contact force for Archard wear; remove [abrasion] and wear_coefficient",
        ));
    }
    if scene.fidelity.is_some() {
        return Err(bad(
            "fidelity",
            "fidelity switches are not supported with the lj-pair law (U would jump unbooked)",
        ));
    }
    if c.damping || c.friction {
        return Err(bad(
            "contact.damping",
            "the lj-pair law is conservative: set contact.damping = false and contact.friction = false",
        ));
    }
    Ok(())
}

/// The law of a scene with `law = "lj-pair"` (`None` for the other laws).
pub(crate) fn law_of(scene: &Scene) -> Result<Option<LjPair>, SimError> {
    let c = &scene.contact;
    if c.law != "lj-pair" {
        return Ok(None);
    }
    let need = |k: &str, v: Option<f64>| {
        let v = v.ok_or_else(|| bad(k, "the lj-pair law needs epsilon and sigma"))?;
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(bad(k, format!("must be positive and finite, got {v}")))
        }
    };
    let epsilon = need("contact.epsilon", c.epsilon)?;
    let sigma = need("contact.sigma", c.sigma)?;
    LjPair::new(epsilon, sigma, c.cutoff)
        .map(Some)
        .map_err(|e| bad("contact.cutoff", e.to_string()))
}

/// The node spacing d_p = 2π r̄ / N_p of every body's asperities must not exceed σ (above it
/// the sum is tens of % from the surface integral, docs/contact.md; the CLI warns there).
pub(crate) fn check_spacing(law: &LjPair, bodies: &[Body]) -> Result<(), SimError> {
    for (k, b) in bodies.iter().enumerate() {
        let top = &b.contact.shape.top().nodes;
        if top.spacing > law.sigma() {
            let need = (top.equator_points as f64 * top.spacing / (0.65 * law.sigma())).ceil();
            return Err(bad(
                "contact.node_density",
                format!(
                    "particle {k}: node spacing {:.3e} (N_p = {}) exceeds sigma = {:.3e}, so the asperity sum is far from its surface integral; use node_density >= {need} (spacing 0.65 sigma, docs/contact.md)",
                    top.spacing,
                    top.equator_points,
                    law.sigma()
                ),
            ));
        }
    }
    Ok(())
}

/// Critical time step 2 √(m*/k) with k = −dF/dd of two spheres of radius `r` (the closed-form
/// double integral, `LjPair::sphere_sphere`) at the turning gap of a head-on approach at
/// relative speed `v` (U = ½ m* v²; U(∞) = 0), at least 0.8σ; the stiffness grows towards small
/// gaps on the repulsive side, so it is the largest on the way.
pub(crate) fn critical_step(law: &LjPair, meff: f64, r: f64, v: f64) -> f64 {
    let r = r.max(0.5 * law.cutoff());
    let e = 0.5 * meff * v * v;
    let u = |g: f64| law.sphere_sphere(r, r, 2.0 * r + g).map_or(0.0, |x| x.0);
    let f = |g: f64| law.sphere_sphere(r, r, 2.0 * r + g).map_or(0.0, |x| x.1);
    let lo0 = INNER * law.sigma();
    // the minimum of U on [0.8σ, r_c] (golden section; U is unimodal there)
    let (mut a, mut b) = (lo0, law.cutoff());
    let t = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let (c, d) = (b - t * (b - a), a + t * (b - a));
        if u(c) < u(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let g_min = 0.5 * (a + b);
    let g = if u(lo0) <= e {
        lo0
    } else {
        let (mut a, mut b) = (lo0, g_min);
        for _ in 0..100 {
            let m = 0.5 * (a + b);
            if u(m) > e { a = m } else { b = m }
        }
        a
    };
    let h = 1e-4 * law.sigma();
    let ga = g.max(lo0 + h);
    let k = ((f(ga - h) - f(ga + h)) / (2.0 * h)).max(0.0);
    // and the well's own curvature (slow approaches)
    let kw = ((f(g_min - h) - f(g_min + h)) / (2.0 * h)).max(0.0);
    crate::dem::law::critical_time_step(k.max(kw).max(1e-300), meff)
}

impl Simulation {
    /// Forces, torques, U and the interacting pairs at the current positions under the
    /// lj-pair law. `check_overlap`: refuse asperity pairs closer than 0.8σ (the potential's
    /// core) at the start.
    pub(super) fn compute_lj_forces(
        &mut self,
        law: &LjPair,
        check_overlap: bool,
    ) -> Result<(), SimError> {
        let n = self.bodies.len();
        let rc = law.cutoff();
        let cs: Vec<_> = self.bodies.iter().map(Self::contact_state).collect();
        let periodic = self.settings.periodic;
        let keys = self.neighbour_pairs(&cs, rc)?;
        let bodies = &self.bodies;
        let cs_ref = &cs;
        let results: Vec<Result<LjPairResult, String>> = self.in_pool(|| {
            keys.par_iter()
                .map(|&(i, j)| {
                    let (i, j) = (i as usize, j as usize);
                    let pa = cs_ref[i].0.pose;
                    let mut pb = cs_ref[j].0.pose;
                    if let Some(p) = &periodic {
                        pb.position += image_shift(p, &cs_ref[i].0, &cs_ref[j].0);
                    }
                    SCRATCH.with(|s| {
                        lj_pair_forces(
                            &bodies[i].contact.shape,
                            &pa,
                            &bodies[j].contact.shape,
                            &pb,
                            law,
                            false,
                            &mut s.borrow_mut(),
                        )
                        .map_err(|e| e.to_string())
                    })
                })
                .collect()
        });
        // Serial, ordered reduction (bit-identical whatever the thread count).
        let g = self.settings.gravity;
        let mut force: Vec<Vector3<f64>> = self
            .bodies
            .iter()
            .map(|b| Vector3::from(g) * b.mass.mass)
            .collect();
        let mut torque = vec![Vector3::zeros(); n];
        let (mut energy, mut pairs, mut tested) = (0.0, 0u64, 0u64);
        for (r, &(i, j)) in results.iter().zip(keys.iter()) {
            let r = r.as_ref().map_err(|e| SimError::NonFinite {
                step: self.step,
                msg: format!("lj-pair forces of particles {i} and {j}: {e}"),
            })?;
            tested += r.nodes_tested;
            if r.pairs == 0 {
                continue;
            }
            if check_overlap && r.min_distance < INNER * law.sigma() {
                return Err(SimError::Setup(format!(
                    "particles {i} and {j} have asperities {:.3e} apart at the start, inside the potential's core (0.8 sigma = {:.3e}); move them apart",
                    r.min_distance,
                    INNER * law.sigma()
                )));
            }
            let (i, j) = (i as usize, j as usize);
            pairs += 1;
            energy += r.energy;
            force[i] += r.force_on_a;
            force[j] += r.force_on_b;
            torque[i] += r.torque_on_a + cs[i].1.cross(&r.force_on_a);
            torque[j] += r.torque_on_b + cs[j].1.cross(&r.force_on_b);
        }
        for (k, b) in self.bodies.iter_mut().enumerate() {
            super::finite_load(self.step, k, force[k].as_slice(), torque[k].as_slice())?;
            b.force = force[k].into();
            b.torque = torque[k].into();
            b.nc_force = [0.0; 3];
            b.nc_torque = [0.0; 3];
        }
        self.ledger.elastic = energy;
        self.ledger.contacts = pairs;
        self.ledger.wall_power = 0.0;
        self.last_nodes_tested = tested;
        // no pair caches: a restart carries none
        self.pair_keys.clear();
        self.slots.clear();
        self.wall_caches.clear();
        self.wall_windows.clear();
        Ok(())
    }
}
