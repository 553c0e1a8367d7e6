//! `shtool contact --law lj-pair`: the paper's pairwise Lennard-Jones asperity interaction
//! (Sec. 4; `dem::law::lj_pair`, `dem::query::asperity_pairs`), which acts before the
//! surfaces touch.

use super::contact::{ContactArgs, shape_for};
use super::exit::BadInput;
use crate::dem::Pose;
use crate::dem::law::lj_pair::LjPair;
use crate::dem::query::asperity_pairs::{AsperityScratch, lj_pair_forces};
use anyhow::Result;
use serde::Serialize;
use std::time::Instant;

#[derive(Serialize)]
struct Out {
    law: &'static str,
    /// Some asperity pair is closer than the cut-off.
    in_contact: bool,
    energy: f64,
    force_on_a: [f64; 3],
    force_on_b: [f64; 3],
    /// About A's SH origin.
    torque_on_a: [f64; 3],
    /// About B's SH origin.
    torque_on_b: [f64; 3],
    pairs: u64,
    asperities: [usize; 2],
    nodes_tested: u64,
    min_distance: Option<f64>,
    epsilon: f64,
    sigma: f64,
    cutoff: f64,
    warnings: Vec<String>,
    seconds: f64,
}

fn a3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Runs `shtool contact` with `--law lj-pair`.
pub fn run(a: &ContactArgs) -> Result<()> {
    let law = LjPair::new(a.epsilon, a.sigma, a.cutoff).map_err(|e| BadInput(e.to_string()))?;
    let sa = shape_for(&a.a, a)?;
    let sb = shape_for(&a.b, a)?;
    let fa = Pose::from_xyz_wxyz(&a.pose_a)?;
    let fb = Pose::from_xyz_wxyz(&a.pose_b)?;
    let (pa, pb) = (sa.pose_from_file_pose(&fa), sb.pose_from_file_pose(&fb));
    let t0 = Instant::now();
    let r = lj_pair_forces(
        &sa,
        &pa,
        &sb,
        &pb,
        &law,
        a.brute_force,
        &mut AsperityScratch::default(),
    )?;
    let seconds = t0.elapsed().as_secs_f64();
    let ta = r.torque_on_a + (pa.position - fa.position).cross(&r.force_on_a);
    let tb = r.torque_on_b + (pb.position - fb.position).cross(&r.force_on_b);
    let out = Out {
        law: "lj-pair",
        in_contact: r.pairs > 0,
        energy: r.energy,
        force_on_a: a3(&r.force_on_a),
        force_on_b: a3(&r.force_on_b),
        torque_on_a: a3(&ta),
        torque_on_b: a3(&tb),
        pairs: r.pairs,
        asperities: r.sites,
        nodes_tested: r.nodes_tested,
        min_distance: r.min_distance.is_finite().then_some(r.min_distance),
        epsilon: law.epsilon(),
        sigma: law.sigma(),
        cutoff: law.cutoff(),
        warnings: r.warnings.clone(),
        seconds,
    };
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    let text = if a.json || a.output.is_some() {
        serde_json::to_string_pretty(&out)?
    } else {
        format!(
            "law: lj-pair (epsilon {}, sigma {}, cut-off {})\ninteracting: {}\nasperity pairs: {}\nenergy: {:.6e}\nforce on A: {:?}\nforce on B: {:?}\ntorque on A (about its SH origin): {:?}\ntorque on B (about its SH origin): {:?}\nasperities kept: {:?}, nodes tested: {}\nseconds: {:.3e}",
            out.epsilon,
            out.sigma,
            out.cutoff,
            out.in_contact,
            out.pairs,
            out.energy,
            out.force_on_a,
            out.force_on_b,
            out.torque_on_a,
            out.torque_on_b,
            out.asperities,
            out.nodes_tested,
            out.seconds
        )
    };
    super::shape_common::emit(a.output.as_deref(), &(text + "\n"), a.force)
}
