//! The pair entry points: [`contact_pair`], [`contact_pair_with`] and the laws on the patches.

use super::*;

/// Contact between two bodies with the default [`DetectOptions`].
#[allow(clippy::too_many_arguments)]
pub fn contact_pair(
    a: &RigidShape,
    state_a: &BodyState,
    b: &RigidShape,
    state_b: &BodyState,
    model: &ContactModel,
    dt: f64,
    cache: &mut PairCache,
    scratch: &mut ContactScratch,
) -> Result<PairResult, DemError> {
    contact_pair_with(
        a,
        state_a,
        b,
        state_b,
        model,
        dt,
        cache,
        scratch,
        &DetectOptions::default(),
    )
}

pub(super) fn check_state(s: &BodyState, w: &str) -> Result<(), DemError> {
    if !s.pose.is_finite()
        || !s
            .velocity
            .iter()
            .chain(s.angular_velocity.iter())
            .all(|v| v.is_finite())
    {
        return Err(DemError::NonFinite(format!(
            "the state of body {w} is not finite"
        )));
    }
    Ok(())
}

/// [`contact_pair`] with explicit detection options.
#[allow(clippy::too_many_arguments)]
pub fn contact_pair_with(
    a: &RigidShape,
    state_a: &BodyState,
    b: &RigidShape,
    state_b: &BodyState,
    model: &ContactModel,
    dt: f64,
    cache: &mut PairCache,
    scratch: &mut ContactScratch,
    opts: &DetectOptions,
) -> Result<PairResult, DemError> {
    if !(a.has_contact_tables() && b.has_contact_tables()) {
        return Err(DemError::InvalidParameter(
            "a shape planned without contact tables (RigidShapeOptions::contact_tables = false) \
             cannot be used for contact: plan it with them"
                .into(),
        ));
    }
    // stage 0: certified bounding spheres about the SH origins
    let oa = state_a.pose.position + state_a.pose.rotation * a.sh_origin_body();
    let ob = state_b.pose.position + state_b.pose.rotation * b.sh_origin_body();
    let reach = a.max_radius_about_origin() + b.max_radius_about_origin();
    let d2 = (oa - ob).norm_squared();
    if d2 > reach * reach {
        cache.patches.clear();
        cache.last_stage = 0;
        cache.detection = None;
        cache.volume_axes = None;
        return Ok(PairResult::default());
    }
    if !(dt.is_finite() && dt >= 0.0) {
        return Err(DemError::InvalidParameter(format!(
            "time step must be ≥ 0 and finite, got {dt}"
        )));
    }
    if !d2.is_finite() {
        return Err(DemError::NonFinite("a pose is not finite".into()));
    }
    check_state(state_a, "A")?;
    check_state(state_b, "B")?;
    let (o_a, m_a) = a.sh_frame(&state_a.pose);
    let (o_b, m_b) = b.sh_frame(&state_b.pose);
    let sa = Side {
        shape: a,
        origin: o_a,
        rot: m_a,
    };
    let sb = Side {
        shape: b,
        origin: o_b,
        rot: m_b,
    };
    let link = 2.0 * a.top().nodes.spacing.max(b.top().nodes.spacing);
    let rel = Role::new(&sa, &sb);
    let counts = [a.top().nodes.len() as u32, b.top().nodes.len() as u32];
    let coherent = opts.coherence && !opts.brute_force;
    let h0 = 0.5 * std::f64::consts::TAU
        / a.top()
            .nodes
            .equator_points
            .max(b.top().nodes.equator_points) as f64;
    let tracking = coherent && opts.track_steps > 0 && !model.needs_volume();
    if let Some(geos) = tracking
        .then(|| track_geos(&sa, &sb, cache, opts, counts, h0, link, scratch))
        .flatten()
    {
        let res = PairResult {
            in_contact: !geos.is_empty(),
            reused_detection: true,
            tracked: true,
            ..Default::default()
        };
        if geos.is_empty() {
            // a window without patches: no asperity can have appeared
            return Ok(res);
        }
        return apply_laws(res, geos, state_a, state_b, a, b, model, dt, cache);
    }
    let mut prev_track = cache.track.take();
    // the split cells' quarters are the shapes', not the window's: the next window keeps them
    let splits = prev_track
        .as_mut()
        .map(|t| std::mem::take(&mut t.splits))
        .unwrap_or_default();
    let (rad_a, rad_b) = (a.max_radius_about_origin(), b.max_radius_about_origin());
    let mut warm = coherent
        && cache.detection.as_ref().is_some_and(|d| {
            d.node_counts == counts && d.motion(&rel.rot, &rel.shift, rad_a, rad_b) <= d.margin
        });
    // rule (j): a window whose detection cache ran out renews the cache at this pose (the cap
    // test of every top-level node) and detects on its kept nodes, the full detection's
    // top-level candidates and more: the same asperities, patches and maxima without the
    // coarse levels (docs/contact.md)
    if tracking
        && !warm
        && prev_track.is_some()
        && let Some(d) = cache.detection.as_mut()
        && d.node_counts == counts
    {
        d.kept = kept_nodes(&sa, &sb, d.margin);
        (d.rotation, d.shift) = map_arrays(&rel.rot, &rel.shift);
        warm = true;
    }
    if !warm {
        cache.detection = None;
    }
    // a warm detection after a window leaves out the watched nodes whose certificate still
    // holds here (their allowance exceeds the motion since it was given: rule (d)); they
    // cannot hold an asperity, so the detection finds the same ones
    let mut skip = std::mem::take(&mut scratch.skip);
    let skipped = if warm
        && let Some(t) = prev_track.as_ref()
        && let Some(d) = cache.detection.as_ref()
    {
        certified_out(t, &d.kept, &rel, &mut skip, &mut scratch.left[0][0])
    } else {
        false
    };
    let ds = detect(
        &sa,
        &sb,
        opts,
        link,
        scratch,
        if skipped {
            Some(&skip)
        } else {
            cache.detection.as_ref().map(|d| &d.kept)
        },
    );
    scratch.skip = skip;
    // the kept cells are planned from the second call of a pair near contact on (a single
    // call with a fresh cache does not pay for them), or at once for callers that say so
    if coherent && !warm && (cache.last_stage > 0 || opts.plan_first_call) {
        let margin = opts.coherence_margin.max(0.0) * 0.5 * link;
        cache.detection = Some(DetectionCache {
            rotation: [0, 1, 2].map(|i| [0, 1, 2].map(|j| rel.rot[(i, j)])),
            shift: [rel.shift.x, rel.shift.y, rel.shift.z],
            margin,
            node_counts: counts,
            kept: kept_nodes(&sa, &sb, margin),
        });
    }
    cache.last_stage = ds.deepest_stage;
    let mut res = PairResult {
        reused_detection: warm,
        nodes_tested: ds.nodes_tested,
        asperities_tested: ds.asperities_tested,
        unresolved_cells: ds.unresolved,
        hidden_penetration: ds.hidden.max(0.0),
        ..Default::default()
    };
    if scratch.asperities.is_empty() {
        cache.patches.clear();
        cache.volume_axes = None;
        if tracking {
            // a window without patches: no detection while the kept nodes stay cleared
            cache.track = cache.detection.as_ref().and_then(|d| {
                let prev = prev_track.as_ref().filter(|_| warm);
                open_track(&sa, &sb, d, scratch, link, opts, &[], prev, splits)
            });
        }
        return Ok(res);
    }
    res.in_contact = true;
    let n_patches = cluster(scratch, link);
    let ra = Role::new(&sa, &sb);
    let rb = Role::new(&sb, &sa);
    let mut geos: Vec<PatchGeo> = Vec::with_capacity(n_patches);
    for p in 0..n_patches {
        // deepest asperity of each role, areas, area-weighted normals
        let mut best: [Option<Deepest>; 2] = [None, None];
        let mut area = [0.0f64; 2];
        let mut vol_est = [0.0f64; 2];
        let mut grad = Vector3::zeros();
        let mut count = [0u32; 2];
        for (i, s) in scratch.asperities.iter().enumerate() {
            if scratch.parent[i] as usize != p {
                continue;
            }
            let r = s.role as usize;
            count[r] += 1;
            area[r] += s.area;
            vol_est[r] += s.area * s.depth;
            if r == 0 {
                grad += s.normal * s.area;
            } else {
                grad -= s.normal * s.area;
            }
            if best[r].is_none_or(|b| s.depth > b.0) {
                best[r] = Some((s.depth, s.dir, s.world));
            }
        }
        // warm start from the cache when a cached patch is near
        let centre_guess = best[0].or(best[1]).map(|b| b.2).unwrap_or(oa);
        let pa_guess = state_a.pose.inverse_transform_point(&centre_guess);
        let cached = cache.nearest_patch(&pa_guess, 3.0 * link);
        let start_a = match (best[0], cached) {
            (Some(b), _) => b.1,
            (None, Some(c)) => Vector3::from(c.deepest_a),
            (None, None) => {
                let w = best[1].map(|b| b.2).unwrap_or(o_b);
                (m_a.transpose() * (w - o_a)).normalize()
            }
        };
        let start_b = match (best[1], cached) {
            (Some(b), _) => b.1,
            (None, Some(c)) => Vector3::from(c.deepest_b),
            (None, None) => {
                let w = best[0].map(|b| b.2).unwrap_or(o_a);
                (m_b.transpose() * (w - o_b)).normalize()
            }
        };
        // warm starts: the cached patch's deepest directions and the maxima its tracking
        // window followed (a fixed array: no allocation)
        let mut warm = [[Vector3::zeros(); MAX_WARM]; 2];
        let mut n_warm = [0usize; 2];
        if let Some(c) = cached {
            let mut push = |r: usize, u: Vector3<f64>| {
                if n_warm[r] < MAX_WARM && u.norm() > 0.0 {
                    warm[r][n_warm[r]] = u;
                    n_warm[r] += 1;
                }
            };
            push(0, Vector3::from(c.deepest_a));
            push(1, Vector3::from(c.deepest_b));
            if let Some(t) = prev_track.as_ref()
                && let Some(k) = cache.patches.iter().position(|x| x.id == c.id)
                && let Some(tp) = t.patches.get(k)
            {
                for r in 0..2 {
                    for m in &tp.maxima[r] {
                        push(r, Vector3::from(*m));
                    }
                }
            }
        }
        scratch.maxima[0].clear();
        scratch.maxima[1].clear();
        let da = deepest_in_patch(
            &ra,
            0,
            p,
            start_a,
            &warm[0][..n_warm[0]],
            h0,
            opts.deepest_iterations,
            &scratch.asperities,
            &scratch.parent,
            &mut scratch.patch_buf,
            &mut scratch.maxima[0],
        );
        let db = deepest_in_patch(
            &rb,
            1,
            p,
            start_b,
            &warm[1][..n_warm[1]],
            h0,
            opts.deepest_iterations,
            &scratch.asperities,
            &scratch.parent,
            &mut scratch.patch_buf,
            &mut scratch.maxima[1],
        );
        let (penetration, normal, point) = patch_frame(&da, &db, centre_guess);
        let normal = normal.unwrap_or_else(|| {
            let d = ob - oa;
            res.warnings.push(
                "no contact normal could be found (coincident or nested particles): the line of SH origins is used".into(),
            );
            if d.norm() > 0.0 {
                d.normalize()
            } else {
                Vector3::z()
            }
        });
        let area_mean = if count[0] > 0 && count[1] > 0 {
            0.5 * (area[0] + area[1])
        } else {
            area[0].max(area[1])
        };
        let volume = if count[0] > 0 && count[1] > 0 {
            0.5 * (vol_est[0] + vol_est[1])
        } else {
            vol_est[0].max(vol_est[1])
        };
        let vgrad = 0.5 * grad;
        geos.push(PatchGeo {
            count,
            area_mean,
            volume,
            vgrad,
            vmoment: Vector3::zeros(),
            da,
            db,
            penetration,
            normal,
            point,
            cached,
            maxima: [0, 1].map(|r| scratch.maxima[r].clone()),
        });
    }
    {
        let find_cached = |point: &Vector3<f64>| {
            cache.nearest_patch(&state_a.pose.inverse_transform_point(point), 3.0 * link)
        };
        geos = regroup(geos, &ra, &rb, find_cached);
    }
    if model.needs_volume() {
        // the pair's overlap volume over a domain that does not depend on the patches
        // (`volume::role_nodes`), about axes fixed for the whole contact: the deepest
        // directions of the deepest patch at the first step, or the line of SH origins
        let axes = *cache.volume_axes.get_or_insert_with(|| {
            let pick = |r: usize, fallback: Vector3<f64>| {
                geos.iter()
                    .map(|g| if r == 0 { g.da } else { g.db })
                    .filter(|d| d.0 > 0.0)
                    .max_by(|x, y| x.0.total_cmp(&y.0))
                    .map(|d| d.1.normalize())
                    .unwrap_or(fallback)
            };
            let ab = (m_a.transpose() * (o_b - o_a)).normalize();
            let ba = (m_b.transpose() * (o_a - o_b)).normalize();
            let (x, y) = (pick(0, ab), pick(1, ba));
            [[x.x, x.y, x.z], [y.x, y.y, y.z]]
        });
        let step = 0.5 * h0;
        if volume::fd_debug() {
            volume::fd_report(&ra, Vector3::from(axes[0]), step, "A");
            volume::fd_report(&rb, Vector3::from(axes[1]), step, "B");
        }
        let mut nodes: [Vec<volume::VolNode>; 2] = [Vec::new(), Vec::new()];
        let ok = [
            volume::role_nodes(&ra, Vector3::from(axes[0]), step, &mut nodes[0]),
            volume::role_nodes(&rb, Vector3::from(axes[1]), step, &mut nodes[1]),
        ];
        // both origins outside the other: V = ½(V_A + V_B); one inside: the other's view
        let weight = match ok {
            [true, true] => [0.5, 0.5],
            [true, false] => [1.0, 0.0],
            [false, true] => [0.0, 1.0],
            [false, false] => {
                res.warnings.push(
                    "both SH origins are inside the other body: the overlap volume is the asperity estimate".into(),
                );
                [0.0, 0.0]
            }
        };
        if ok[0] || ok[1] {
            for g in geos.iter_mut() {
                g.volume = 0.0;
                g.vgrad = Vector3::zeros();
                g.vmoment = Vector3::zeros();
            }
            // each node's share goes to the nearest patch (only the split among the patches
            // depends on them; the pair's V, force and torque do not)
            for (r, list) in nodes.iter().enumerate() {
                let sign = if r == 0 { weight[r] } else { -weight[r] };
                for nd in list {
                    let gi = (0..geos.len())
                        .min_by(|&x, &y| {
                            (geos[x].point - nd.point)
                                .norm_squared()
                                .total_cmp(&(geos[y].point - nd.point).norm_squared())
                        })
                        .unwrap_or(0);
                    let g = &mut geos[gi];
                    g.volume += weight[r] * nd.dv;
                    g.vgrad += nd.dg * sign;
                    g.vmoment += (nd.point - g.point).cross(&nd.dg) * sign;
                }
            }
        }
    }
    let track = if tracking {
        cache.detection.as_ref().and_then(|d| {
            let prev = prev_track.as_ref().filter(|_| warm);
            open_track(&sa, &sb, d, scratch, link, opts, &geos, prev, splits)
        })
    } else {
        None
    };
    let res = apply_laws(res, geos, state_a, state_b, a, b, model, dt, cache)?;
    cache.track = track;
    Ok(res)
}

/// The kept nodes `kept` of each role without the watched nodes of window `t` whose allowance
/// left at this pose (map `rel`, A's role: [`allowance_left`], rule (o)) is positive: their
/// certificate holds here, so a detection need not test them. Into `out` (scratch; `left`:
/// scratch); false when no node is left out.
fn certified_out(
    t: &TrackCache,
    kept: &[Vec<u32>; 2],
    rel: &Role,
    out: &mut [Vec<u32>; 2],
    left: &mut Vec<f64>,
) -> bool {
    let (Some(w), Some(al)) = (t.watch.as_ref(), t.allow.as_ref()) else {
        return false;
    };
    let legacy;
    let poses = match &t.poses {
        Some(p) => p,
        None => {
            legacy = NodePoses::at((t.rotation, t.shift), [al[0].len(), al[1].len()]);
            &legacy
        }
    };
    for ri in 0..2 {
        let side = if ri == 0 { rel.me } else { rel.other };
        allowance_left(
            &side.shape.top().nodes.nodes,
            &w[ri],
            &al[ri],
            &poses.slot[ri],
            &poses.maps,
            ri,
            &rel.rot,
            &rel.shift,
            left,
        );
        out[ri].clear();
        out[ri].extend(
            kept[ri]
                .iter()
                .copied()
                .filter(|j| w[ri].binary_search(j).map_or(true, |i| left[i] <= 0.0)),
        );
    }
    out[0].len() < kept[0].len() || out[1].len() < kept[1].len()
}

/// The contact laws on the patches' geometry: forces, torques, springs, the new patch cache.
#[allow(clippy::too_many_arguments)]
pub(super) fn apply_laws(
    mut res: PairResult,
    geos: Vec<PatchGeo>,
    state_a: &BodyState,
    state_b: &BodyState,
    a: &RigidShape,
    b: &RigidShape,
    model: &ContactModel,
    dt: f64,
    cache: &mut PairCache,
) -> Result<PairResult, DemError> {
    let meff = crate::dem::law::effective_mass(state_a.mass, state_b.mass);
    let hertz_r = crate::dem::law::hertz_radius(a.mean_radius(), b.mean_radius(), 0.0);
    let xa = state_a.pose.position;
    let xb = state_b.pose.position;
    let v_total: f64 = geos.iter().map(|g| g.volume).sum();
    let volume_law = matches!(model.normal, crate::dem::law::NormalLaw::Volume { .. });
    let hertz_law = matches!(model.normal, crate::dem::law::NormalLaw::Hertz { .. });
    let (fa, fb) = (a.sh_frame(&state_a.pose), b.sh_frame(&state_b.pose));
    // Hertz: a patch without a cached match (its point moved more than the match reach, as
    // when a deeper maximum is found at the other end of a deep overlap) continues the nearest
    // cached patch that no other patch continues, one to one, and keeps its R*: U(δ) at fixed
    // δ does not jump with a re-frozen R*. Only patches beyond those get a new R*.
    let mut inherit = [0.0f64; MAX_INHERIT];
    if hertz_law && geos.len() <= MAX_INHERIT && geos.iter().any(|g| g.cached.is_none()) {
        let mut used = [false; MAX_INHERIT];
        let ncached = cache.patches.len().min(MAX_INHERIT);
        for g in &geos {
            if let Some(c) = g.cached
                && let Some(k) = cache.patches[..ncached].iter().position(|x| x.id == c.id)
            {
                used[k] = true;
            }
        }
        for (gi, g) in geos.iter().enumerate() {
            if g.cached.is_some() {
                continue;
            }
            let p = state_a.pose.inverse_transform_point(&g.point);
            let near = (0..ncached)
                .filter(|&k| !used[k] && cache.patches[k].radius > 0.0)
                .min_by(|&x, &y| {
                    (cache.patches[x].point_in_a - p)
                        .norm_squared()
                        .total_cmp(&(cache.patches[y].point_in_a - p).norm_squared())
                });
            if let Some(k) = near {
                used[k] = true;
                inherit[gi] = cache.patches[k].radius;
            }
        }
    }
    // the new patch cache in the old one's buffer (its patches were read above; the loop reads
    // only the copies in `geos`): no allocation once a pair has had its most patches
    let mut new_cache = std::mem::take(&mut cache.patches);
    new_cache.clear();
    new_cache.reserve(geos.len());
    res.patches.reserve_exact(geos.len());
    for (gi, g) in geos.into_iter().enumerate() {
        let PatchGeo {
            count,
            area_mean,
            volume,
            vgrad,
            vmoment,
            penetration,
            normal,
            point,
            cached,
            da,
            db,
            ..
        } = g;
        // kinematics at the contact point
        let va = state_a.velocity + state_a.angular_velocity.cross(&(point - xa));
        let vb = state_b.velocity + state_b.angular_velocity.cross(&(point - xb));
        let mut spring = cached
            .map(|c| c.spring)
            .unwrap_or(TangentialSpring::new(normal));
        // Hertz: R* frozen per patch at its first step, 1/R* = H_A + H_B at the deepest points
        let radius = match (hertz_law, cached) {
            (false, _) => hertz_r,
            (true, Some(c)) if c.radius > 0.0 => c.radius,
            (true, _) if gi < MAX_INHERIT && inherit[gi] > 0.0 => inherit[gi],
            (true, _) => local_hertz_radius(a, &da, b, &db).unwrap_or(hertz_r),
        };
        // the pair laws of δ: the elastic force and couple are −U'(δ) ∂δ/∂(x_B, θ_B)
        let (penetration_gradient, penetration_moment) = if volume_law {
            (Vector3::zeros(), Vector3::zeros())
        } else {
            penetration_gradient(a, &fa, b, &fb, &da, &db, &point)
        };
        let pf = model.patch_response(
            &PatchGeometry {
                penetration,
                penetration_gradient,
                penetration_moment,
                radius,
                // the volume law's energy is W of the pair's whole overlap volume, shared
                // among the patches in proportion to their volumes (a potential however the
                // overlap is split into patches)
                volume: if volume_law { v_total } else { volume },
                volume_gradient: if model.needs_volume() {
                    vgrad
                } else {
                    Vector3::zeros()
                },
                volume_moment: vmoment,
                normal,
                relative_velocity: vb - va,
                spin_about_normal: 0.5
                    * (state_a.angular_velocity + state_b.angular_velocity).dot(&normal),
                relative_angular_velocity: state_b.angular_velocity - state_a.angular_velocity,
                effective_mass: meff,
            },
            &mut spring,
            dt,
        );
        let elastic_energy = if volume_law && v_total > 0.0 {
            pf.elastic_energy * (volume / v_total)
        } else {
            pf.elastic_energy
        };
        let f_b = pf.force;
        let f_a = -f_b;
        res.force_on_b += f_b;
        res.force_on_a += f_a;
        res.torque_on_a += (point - xa).cross(&f_a) - pf.couple;
        res.torque_on_b += (point - xb).cross(&f_b) + pf.couple;
        if model.rolling_friction > 0.0 {
            res.torque_on_a -= pf.rolling_couple;
            res.torque_on_b += pf.rolling_couple;
        }
        let id = match cached {
            Some(c) if !new_cache.iter().any(|n| n.id == c.id) => c.id,
            _ => {
                cache.next_id += 1;
                cache.next_id
            }
        };
        new_cache.push(CachedPatch {
            id,
            point_in_a: state_a.pose.inverse_transform_point(&point),
            deepest_a: [da.1.x, da.1.y, da.1.z],
            deepest_b: [db.1.x, db.1.y, db.1.z],
            spring,
            radius: if hertz_law { radius } else { 0.0 },
        });
        res.patches.push(PatchResult {
            id,
            point,
            normal,
            overlap_volume: volume,
            max_penetration: penetration,
            normal_force: pf.normal_force,
            tangential_force: pf.tangential_force,
            slip: pf.slip,
            elastic_energy,
            tangential_energy: pf.tangential_energy,
            nonconservative_force: pf.nonconservative,
            rolling_couple: pf.rolling_couple,
            rolling_energy: pf.rolling_energy,
            damping_dissipated: pf.damping_dissipated,
            friction_dissipated: pf.friction_dissipated,
            asperities: count,
            area: area_mean,
        });
    }
    // the exact reaction: force on A is minus force on B, patch by patch
    res.force_on_a = -res.force_on_b;
    cache.patches = new_cache;
    if res.patches.iter().any(|p| !p.normal_force.is_finite()) {
        return Err(DemError::NonFinite("a contact force is not finite".into()));
    }
    Ok(res)
}
