//! Scene files (TOML): what is simulated, for how long, with which materials, particles, walls
//! and fidelity rules. Unknown keys are errors; every value is checked by [`Scene::validate`](crate::dem::pipeline::scene::Scene::validate),
//! which names the offending key. The format is documented in `docs/scenes.md`.
//!
//! Units: SI-agnostic, but consistent (the examples use metres, kilograms, seconds, pascals).
//! Quaternions are w first and turn the shape file's axes into world axes; a particle's
//! `position` is the world position of its SH origin (the point its file's r is measured from).

use super::SimError;
use serde::{Deserialize, Serialize};

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The `[simulation]` table.
    pub simulation: Simulation,
    /// The `[contact]` table.
    #[serde(default)]
    pub contact: ContactSection,
    /// The `[[material]]` entries.
    #[serde(default)]
    pub material: Vec<Material>,
    /// The `[[particles]]` entries.
    #[serde(default)]
    pub particles: Vec<ParticleSpec>,
    /// The `[[walls]]` entries.
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// The `[domain]` table.
    #[serde(default)]
    pub domain: Option<Domain>,
    /// The `[fidelity]` rules.
    #[serde(default)]
    pub fidelity: Option<Fidelity>,
    /// The `[abrasion]` table.
    #[serde(default)]
    pub abrasion: Option<AbrasionSection>,
}

/// `dt = "auto"` or a step in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Dt {
    /// A step in seconds.
    Seconds(f64),
    /// `auto`: `safety` × the critical step.
    Word(AutoWord),
}

/// The word `auto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AutoWord {
    /// `auto`.
    Auto,
}

/// The `[simulation]` table: time step, duration, output cadence, threads, gravity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// Time step (s).
    pub dt: Dt,
    /// Simulated time (give this or `steps`).
    pub duration: Option<f64>,
    /// Number of steps (give this or `duration`).
    pub steps: Option<u64>,
    /// Steps between rows of `series.csv` and VTK frames.
    pub output_every: u64,
    /// Seed of every random draw.
    #[serde(default = "one")]
    pub seed: u64,
    /// Worker threads for the force loop (0: all cores).
    #[serde(default)]
    pub threads: usize,
    /// Gravity (m/s², world).
    #[serde(default)]
    pub gravity: [f64; 3],
    /// `dt = "auto"` uses `safety` × the critical step; an explicit `dt` above the critical
    /// step is refused.
    #[serde(default = "default_safety")]
    pub safety: f64,
    /// Steps between VTK frames (default: `output_every`; 0: no frames).
    pub frame_every: Option<u64>,
    /// Rings of latitude of the display meshes in the VTK frames.
    #[serde(default = "default_display_rings")]
    pub display_rings: usize,
    /// Accept particles that touch each other or a wall at the start (a packing read with
    /// `poses`); by default an overlap at the start is an error.
    #[serde(default)]
    pub allow_initial_overlap: bool,
    /// `dt = "auto"` also covers the stiffest wall contact of each start shape, found by
    /// pressing it onto a plane along this many landing directions (0, the default: off; the
    /// design stiffness of a sphere of R* only). Costs ~1.5 s CPU per distinct shape at 100;
    /// docs/scenes.md, "Time step".
    #[serde(default)]
    pub wall_stiffness_directions: usize,
}

fn one() -> u64 {
    1
}
fn default_safety() -> f64 {
    0.1
}
fn default_display_rings() -> usize {
    12
}

/// Contact law settings shared by every pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    /// `hooke`, `hertz`, `volume` (Feng's energy of the overlap volume), `lennard-jones`
    /// (the shifted repulsive branch, keys `epsilon` and `sigma`) or `lj-pair` (the paper's
    /// pairwise asperity sum with attraction, `epsilon`, `sigma`, `cutoff`; `sim::lj`).
    #[serde(default = "default_law")]
    pub law: String,
    /// Hierarchy levels used for detection; the last is raised to each particle's degree.
    pub levels: Option<Vec<usize>>,
    /// Hooke: normal stiffness (force/length); default from E* and the mean radius.
    pub stiffness: Option<f64>,
    /// Volume law: exponent m of W = k V^m.
    #[serde(default = "default_exponent")]
    pub exponent: f64,
    /// Lennard-Jones well depth ε (J; per unit area of each surface, J/m⁴, for `lj-pair`).
    pub epsilon: Option<f64>,
    /// Lennard-Jones length σ (m).
    pub sigma: Option<f64>,
    /// `lj-pair`: cut-off r_c of the asperity potential (m, default 2.5σ, > 0.8σ).
    pub cutoff: Option<f64>,
    /// Surface-node density per level (default: the contact module's default).
    pub node_density: Option<usize>,
    /// Damping and friction on (default) or off for conservative tests.
    #[serde(default = "yes")]
    pub damping: bool,
    /// Friction on (default) or off.
    #[serde(default = "yes")]
    pub friction: bool,
    /// Wall law's onset quartic below the overlap volume where the pure law's energy is this
    /// fraction of the design impact's ½ m v_ref² (0, the default: the pure power law;
    /// `law::onset`). A study option: it measured no gain on flat landings (docs/simulation.md).
    #[serde(default)]
    pub wall_onset: f64,
}

fn default_exponent() -> f64 {
    1.25
}
fn default_law() -> String {
    "hertz".into()
}
fn yes() -> bool {
    true
}

impl Default for ContactSection {
    fn default() -> Self {
        ContactSection {
            law: default_law(),
            levels: None,
            stiffness: None,
            exponent: default_exponent(),
            epsilon: None,
            sigma: None,
            cutoff: None,
            node_density: None,
            damping: true,
            friction: true,
            wall_onset: 0.0,
        }
    }
}

/// One `[[material]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name the other tables refer to.
    pub name: String,
    /// Density (kg/m³).
    pub density: f64,
    /// Young's modulus E (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio ν.
    pub poisson: f64,
    /// Coefficient of restitution e ∈ (0, 1].
    pub restitution: f64,
    /// Friction on (default) or off.
    pub friction: f64,
    /// Archard's W of Eq. 16 (volume per normal force per sliding length, 1/Pa).
    #[serde(default)]
    pub wear_coefficient: f64,
    /// Rolling friction μ_r ≥ 0 (default 0: no rolling resistance); the rolling couple of a
    /// contact is at most μ_r R* |F_n| (docs/contact.md).
    #[serde(default, skip_serializing_if = "crate::dem::law::is_zero")]
    pub rolling_friction: f64,
    /// Damping ratio η_r ∈ [0, 1] of the rolling dashpot (default 0: none; needs
    /// `rolling_friction` > 0), docs/scenes.md.
    #[serde(default, skip_serializing_if = "crate::dem::law::is_zero")]
    pub rolling_damping: f64,
}

/// A region of space.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Axis-aligned box [lo, hi] (m).
    #[serde(rename = "box")]
    pub aabb: Option<[[f64; 3]; 2]>,
    /// Inside a cylinder: `{ point, axis, radius, half_length }`.
    pub cylinder: Option<CylinderRegion>,
}

/// A finite cylinder region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderRegion {
    /// A point (m, world).
    pub point: [f64; 3],
    /// Axis direction (normalised on reading).
    pub axis: [f64; 3],
    /// Radius (m).
    pub radius: f64,
    /// Half length along the axis (m).
    pub half_length: f64,
}

impl Region {
    /// Whether `x` is inside.
    pub fn contains(&self, x: [f64; 3]) -> bool {
        if let Some(b) = &self.aabb {
            return (0..3).all(|i| x[i] >= b[0][i] && x[i] <= b[1][i]);
        }
        if let Some(c) = &self.cylinder {
            let a = unit(c.axis);
            let d = [x[0] - c.point[0], x[1] - c.point[1], x[2] - c.point[2]];
            let t = dot(d, a);
            let r2 = dot(d, d) - t * t;
            return t.abs() <= c.half_length && r2 <= c.radius * c.radius;
        }
        false
    }

    fn check(&self, key: &str) -> Result<(), SimError> {
        match (&self.aabb, &self.cylinder) {
            (Some(b), None) => {
                if !(0..3).all(|i| b[0][i].is_finite() && b[1][i].is_finite() && b[0][i] < b[1][i])
                {
                    return Err(bad(
                        key,
                        format!("box {b:?} needs finite lo < hi on every axis"),
                    ));
                }
            }
            (None, Some(c)) => {
                if !(c.radius > 0.0 && c.half_length > 0.0 && norm(c.axis) > 0.0) {
                    return Err(bad(
                        key,
                        "cylinder needs radius > 0, half_length > 0 and a non-zero axis",
                    ));
                }
            }
            _ => return Err(bad(key, "give exactly one of `box` or `cylinder`")),
        }
        Ok(())
    }
}

/// One particle from a shape file, or many drawn from a fingerprint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Coefficient file (json, anm, shtools), relative to the scene file.
    pub shape: Option<String>,
    /// Fingerprint file, relative to the scene file.
    pub fingerprint: Option<String>,
    /// With `fingerprint`: how many particles.
    pub count: Option<usize>,
    /// Multiplies the sizes (fingerprint or file).
    #[serde(default = "unit_scale")]
    pub size_scale: f64,
    /// Index of the material.
    pub material: String,
    /// Truncate the shape to this degree.
    pub degree: Option<usize>,
    /// World position of the SH origin (m).
    pub position: Option<[f64; 3]>,
    /// File axes → world, w first.
    pub orientation: Option<[f64; 4]>,
    /// Velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Angular velocity (rad/s).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
    /// With `fingerprint`: where the particles are inserted.
    pub region: Option<Region>,
    /// With `fingerprint`: random orientations (default true).
    #[serde(default = "yes")]
    pub random_orientation: bool,
    /// With `fingerprint`: a `final.csv` of an earlier run (relative to the scene file) whose
    /// rows 0..count give the draws' SH-origin positions, orientations and velocities, instead
    /// of inserting them in `region` (the same fingerprint, seed, count, size_scale and
    /// random_orientation give the same draws).
    pub poses: Option<String>,
    /// With `fingerprint`: copies of the entry's particles along x, y, z (default [1, 1, 1]);
    /// copy (a, b, c) is shifted by (a, b, c) × `tile_period` and shares its shapes.
    pub tile: Option<[usize; 3]>,
    /// Shift between copies of `tile` (m).
    pub tile_period: Option<[f64; 3]>,
}

fn unit_scale() -> f64 {
    1.0
}

/// A wall: a plane (particles on the side the normal points to) or a cylinder (particles
/// inside), optionally turning about its axis (a rotating drum).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// A plane wall.
    pub plane: Option<PlaneSpec>,
    /// A cylinder wall (the inside is the domain).
    pub cylinder: Option<CylinderSpec>,
    /// Index of the material.
    pub material: String,
}

/// A plane wall: a point and the normal into the domain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// A point (m, world).
    pub point: [f64; 3],
    /// Normal into the domain (normalised on reading).
    pub normal: [f64; 3],
}

/// A cylinder wall (a drum when `omega` ≠ 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    /// A point on the axis.
    pub point: [f64; 3],
    /// Axis direction (normalised on reading).
    pub axis: [f64; 3],
    /// Radius (m).
    pub radius: f64,
    /// Spin about `axis` (rad/s, right-handed); the surface moves, the geometry does not.
    #[serde(default)]
    pub angular_velocity: f64,
}

/// The `[domain]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Axis-aligned box [lo, hi] (m).
    #[serde(rename = "box")]
    pub aabb: [[f64; 3]; 2],
    /// Periodic axes: along these the box is one period (see
    /// [`crate::dem::pipeline::periodic`]).
    #[serde(default)]
    pub periodic: [bool; 3],
}

/// Degree of the contact geometry per particle by region and time: the degree is the largest
/// of the matching rules, or `default` when none matches; never above the particle's own degree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fidelity {
    /// Degree where no rule applies.
    pub default: usize,
    /// Rules; where several apply the highest degree wins.
    #[serde(default)]
    pub rule: Vec<FidelityRule>,
    /// Steps between re-evaluations of the rules.
    #[serde(default = "default_fidelity_every")]
    pub every: u64,
}

fn default_fidelity_every() -> u64 {
    100
}

/// One fidelity rule: a degree by time window and region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FidelityRule {
    /// Degree used where the rule applies.
    pub degree: usize,
    /// Applies from this time on (default: the start).
    pub from: Option<f64>,
    /// Applies before this time (default: the end).
    pub until: Option<f64>,
    /// Applies to particles whose centre is inside (default: everywhere).
    pub region: Option<Region>,
}

/// Abrasion during the run (Sec. 5, Eq. 16): the degrees a particle can drop to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AbrasionSection {
    /// Degrees of the abrasion ladder, descending after the particle's own degree
    /// (default: every degree down to `lowest`).
    pub degrees: Option<Vec<usize>>,
    /// Lowest degree of the abrasion ladder.
    #[serde(default)]
    pub lowest: usize,
}

fn bad(key: &str, msg: impl Into<String>) -> SimError {
    SimError::Scene {
        key: key.to_string(),
        msg: msg.into(),
    }
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
pub(crate) fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = norm(a);
    [a[0] / n, a[1] / n, a[2] / n]
}

fn finite3(key: &str, v: &[f64]) -> Result<(), SimError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(bad(key, format!("{v:?} has a non-finite value")))
    }
}

fn positive(key: &str, v: f64) -> Result<(), SimError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(key, format!("must be positive and finite, got {v}")))
    }
}

impl Scene {
    /// Parse TOML text; `file` names the source in error messages.
    pub fn from_toml(text: &str, file: &str) -> Result<Scene, SimError> {
        let scene: Scene = toml::from_str(text).map_err(|e| SimError::SceneSyntax {
            file: file.to_string(),
            msg: e.to_string(),
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Check every value; the error names the key.
    pub fn validate(&self) -> Result<(), SimError> {
        let s = &self.simulation;
        if let Dt::Seconds(dt) = s.dt {
            positive("simulation.dt", dt)?;
        }
        match (s.duration, s.steps) {
            (Some(d), None) => positive("simulation.duration", d)?,
            (None, Some(n)) if n > 0 => {}
            (None, Some(_)) => return Err(bad("simulation.steps", "must be at least 1")),
            (Some(_), Some(_)) => {
                return Err(bad(
                    "simulation.duration",
                    "give `duration` or `steps`, not both",
                ));
            }
            (None, None) => {
                return Err(bad(
                    "simulation.duration",
                    "missing: give `duration` (time) or `steps`",
                ));
            }
        }
        if s.output_every == 0 {
            return Err(bad("simulation.output_every", "must be at least 1"));
        }
        finite3("simulation.gravity", &s.gravity)?;
        if !(s.safety > 0.0 && s.safety <= 1.0) {
            return Err(bad(
                "simulation.safety",
                format!("must be in (0, 1], got {}", s.safety),
            ));
        }
        if s.display_rings < 2 {
            return Err(bad("simulation.display_rings", "must be at least 2"));
        }
        if s.wall_stiffness_directions > 100_000 {
            return Err(bad(
                "simulation.wall_stiffness_directions",
                format!(
                    "{} directions is far more than needed (100-300 resolve a grain); use at most 100000",
                    s.wall_stiffness_directions
                ),
            ));
        }
        let c = &self.contact;
        if !matches!(
            c.law.as_str(),
            "hooke" | "hertz" | "volume" | "lennard-jones" | "lj-pair"
        ) {
            return Err(bad(
                "contact.law",
                format!(
                    "unknown law `{}`; use hooke, hertz, volume, lennard-jones or lj-pair",
                    c.law
                ),
            ));
        }
        super::sim::lj::validate(self)?;
        if !(c.wall_onset.is_finite() && (0.0..=1.0).contains(&c.wall_onset)) {
            return Err(bad(
                "contact.wall_onset",
                format!(
                    "must be a fraction of the impact energy in [0, 1], got {}",
                    c.wall_onset
                ),
            ));
        }
        for (k, v) in [("contact.epsilon", c.epsilon), ("contact.sigma", c.sigma)] {
            if let Some(v) = v {
                positive(k, v)?;
            } else if c.law == "lennard-jones" {
                return Err(bad(k, "the lennard-jones law needs epsilon and sigma"));
            }
        }
        if let Some(k) = c.stiffness {
            positive("contact.stiffness", k)?;
        }
        if let Some(l) = &c.levels
            && (l.is_empty() || l.windows(2).any(|w| w[0] >= w[1]))
        {
            return Err(bad(
                "contact.levels",
                format!("{l:?}: need a non-empty, strictly increasing list"),
            ));
        }
        if self.material.is_empty() {
            return Err(bad("material", "no [[material]] given"));
        }
        for (i, m) in self.material.iter().enumerate() {
            let k = |f: &str| format!("material[{i}] ({}).{f}", m.name);
            positive(&k("density"), m.density)?;
            positive(&k("youngs_modulus"), m.youngs_modulus)?;
            if !(m.poisson > -1.0 && m.poisson < 0.5) {
                return Err(bad(
                    &k("poisson"),
                    format!("must be in (-1, 0.5), got {}", m.poisson),
                ));
            }
            if !(m.restitution > 0.0 && m.restitution <= 1.0) {
                return Err(bad(
                    &k("restitution"),
                    format!("must be in (0, 1], got {}", m.restitution),
                ));
            }
            if !(m.friction >= 0.0 && m.friction.is_finite()) {
                return Err(bad(
                    &k("friction"),
                    format!("must be >= 0, got {}", m.friction),
                ));
            }
            if !(m.rolling_friction >= 0.0 && m.rolling_friction.is_finite()) {
                return Err(bad(
                    &k("rolling_friction"),
                    format!("must be >= 0, got {}", m.rolling_friction),
                ));
            }
            if !(m.rolling_damping >= 0.0 && m.rolling_damping <= 1.0) {
                return Err(bad(
                    &k("rolling_damping"),
                    format!("must be in [0, 1], got {}", m.rolling_damping),
                ));
            }
            if m.rolling_damping > 0.0 && m.rolling_friction == 0.0 {
                return Err(bad(
                    &k("rolling_damping"),
                    "needs rolling_friction > 0 (the dashpot belongs to the rolling spring)",
                ));
            }
            if !(m.wear_coefficient >= 0.0 && m.wear_coefficient.is_finite()) {
                return Err(bad(
                    &k("wear_coefficient"),
                    format!("must be >= 0, got {}", m.wear_coefficient),
                ));
            }
            if self.material[..i].iter().any(|o| o.name == m.name) {
                return Err(bad(&k("name"), "two materials share this name"));
            }
        }
        if self.particles.is_empty() {
            return Err(bad("particles", "no [[particles]] given"));
        }
        for (i, p) in self.particles.iter().enumerate() {
            let k = |f: &str| format!("particles[{i}].{f}");
            self.material_index(&p.material).ok_or_else(|| {
                bad(
                    &k("material"),
                    format!("no material named `{}`", p.material),
                )
            })?;
            positive(&k("size_scale"), p.size_scale)?;
            finite3(&k("velocity"), &p.velocity)?;
            finite3(&k("angular_velocity"), &p.angular_velocity)?;
            match (&p.shape, &p.fingerprint) {
                (Some(_), None) => {
                    if p.count.is_some()
                        || p.region.is_some()
                        || p.poses.is_some()
                        || p.tile.is_some()
                    {
                        return Err(bad(
                            &k("count"),
                            "`count`, `region`, `poses` and `tile` belong to fingerprint entries",
                        ));
                    }
                    let pos = p
                        .position
                        .ok_or_else(|| bad(&k("position"), "missing for a `shape` entry"))?;
                    finite3(&k("position"), &pos)?;
                    if let Some(q) = p.orientation {
                        finite3(&k("orientation"), &q)?;
                        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
                        if (n - 1.0).abs() > 1e-6 {
                            return Err(bad(
                                &k("orientation"),
                                format!("{q:?} is not a unit quaternion (norm {n}); w first"),
                            ));
                        }
                    }
                }
                (None, Some(_)) => {
                    match p.count {
                        Some(n) if n > 0 => {}
                        _ => return Err(bad(&k("count"), "a fingerprint entry needs count >= 1")),
                    }
                    match (&p.region, &p.poses) {
                        (Some(r), None) => r.check(&k("region"))?,
                        (None, Some(_)) => {}
                        _ => {
                            return Err(bad(
                                &k("region"),
                                "a fingerprint entry needs exactly one of `region` or `poses`",
                            ));
                        }
                    }
                    if let Some(t) = p.tile {
                        if t.contains(&0) {
                            return Err(bad(&k("tile"), "every count must be at least 1"));
                        }
                        let per = p
                            .tile_period
                            .ok_or_else(|| bad(&k("tile_period"), "`tile` needs `tile_period`"))?;
                        finite3(&k("tile_period"), &per)?;
                    }
                    if p.position.is_some() || p.orientation.is_some() {
                        return Err(bad(
                            &k("position"),
                            "`position` and `orientation` belong to `shape` entries",
                        ));
                    }
                }
                _ => {
                    return Err(bad(
                        &k("shape"),
                        "give exactly one of `shape` (a file) or `fingerprint`",
                    ));
                }
            }
        }
        for (i, w) in self.walls.iter().enumerate() {
            let k = |f: &str| format!("walls[{i}].{f}");
            self.material_index(&w.material).ok_or_else(|| {
                bad(
                    &k("material"),
                    format!("no material named `{}`", w.material),
                )
            })?;
            match (&w.plane, &w.cylinder) {
                (Some(p), None) => {
                    finite3(&k("plane.point"), &p.point)?;
                    finite3(&k("plane.normal"), &p.normal)?;
                    if norm(p.normal) == 0.0 {
                        return Err(bad(&k("plane.normal"), "must not be zero"));
                    }
                }
                (None, Some(c)) => {
                    finite3(&k("cylinder.point"), &c.point)?;
                    finite3(&k("cylinder.axis"), &c.axis)?;
                    if norm(c.axis) == 0.0 {
                        return Err(bad(&k("cylinder.axis"), "must not be zero"));
                    }
                    positive(&k("cylinder.radius"), c.radius)?;
                    if !c.angular_velocity.is_finite() {
                        return Err(bad(&k("cylinder.angular_velocity"), "must be finite"));
                    }
                }
                _ => {
                    return Err(bad(
                        &k("plane"),
                        "give exactly one of `plane` or `cylinder`",
                    ));
                }
            }
        }
        if let Some(d) = &self.domain {
            let b = d.aabb;
            if !(0..3).all(|i| b[0][i].is_finite() && b[1][i].is_finite() && b[0][i] < b[1][i]) {
                return Err(bad("domain.box", format!("{b:?} needs finite lo < hi")));
            }
            if d.periodic.iter().any(|&p| p) {
                self.check_periodic(d)?;
            }
        }
        if let Some(f) = &self.fidelity {
            if f.every == 0 {
                return Err(bad("fidelity.every", "must be at least 1"));
            }
            for (i, r) in f.rule.iter().enumerate() {
                if let Some(reg) = &r.region {
                    reg.check(&format!("fidelity.rule[{i}].region"))?;
                }
                if let (Some(a), Some(b)) = (r.from, r.until)
                    && a >= b
                {
                    return Err(bad(
                        &format!("fidelity.rule[{i}].until"),
                        "must be after `from`",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Consistency of walls, insertion regions and tiles with the periodic axes of `d`:
    /// a plane wall must be parallel to every periodic axis, a cylinder wall can be periodic
    /// only along its own axis, an insertion region must lie inside the box along a periodic
    /// axis and the tiled copies of an entry must fit in one period (else wrapped copies
    /// would overlap).
    fn check_periodic(&self, d: &Domain) -> Result<(), SimError> {
        let axes = ["x", "y", "z"];
        let len: Vec<f64> = (0..3).map(|k| d.aabb[1][k] - d.aabb[0][k]).collect();
        let tol = 1e-12;
        for (i, w) in self.walls.iter().enumerate() {
            for k in (0..3).filter(|&k| d.periodic[k]) {
                if let Some(p) = &w.plane {
                    let n = unit(p.normal);
                    if n[k].abs() > tol {
                        return Err(bad(
                            &format!("walls[{i}].plane.normal"),
                            format!(
                                "{:?} has a component along {}, a periodic axis: a plane wall must be parallel to the periodic axes",
                                p.normal, axes[k]
                            ),
                        ));
                    }
                }
                if let Some(c) = &w.cylinder {
                    let a = unit(c.axis);
                    if a[k].abs() < 1.0 - tol {
                        return Err(bad(
                            &format!("walls[{i}].cylinder.axis"),
                            format!(
                                "the domain is periodic along {} but the cylinder's axis is {:?}: a cylinder wall can be periodic only along its own axis",
                                axes[k], c.axis
                            ),
                        ));
                    }
                }
            }
        }
        for (i, p) in self.particles.iter().enumerate() {
            let (lo, hi) = match &p.region {
                Some(Region {
                    aabb: Some(b),
                    cylinder: None,
                }) => (b[0], b[1]),
                Some(Region {
                    aabb: None,
                    cylinder: Some(c),
                }) => {
                    let a = unit(c.axis);
                    let mut lo = [0.0; 3];
                    let mut hi = [0.0; 3];
                    for k in 0..3 {
                        let e = c.half_length * a[k].abs()
                            + c.radius * (1.0 - a[k] * a[k]).max(0.0).sqrt();
                        lo[k] = c.point[k] - e;
                        hi[k] = c.point[k] + e;
                    }
                    (lo, hi)
                }
                _ => ([0.0; 3], [0.0; 3]),
            };
            let tile = p.tile.unwrap_or([1, 1, 1]);
            let per = p.tile_period.unwrap_or([0.0; 3]);
            for k in (0..3).filter(|&k| d.periodic[k]) {
                let slack = 1e-9 * len[k];
                if p.region.is_some()
                    && (lo[k] < d.aabb[0][k] - slack || hi[k] > d.aabb[1][k] + slack)
                {
                    return Err(bad(
                        &format!("particles[{i}].region"),
                        format!(
                            "spans [{:e}, {:e}] along the periodic axis {}, outside the box [{:e}, {:e}]: particles inserted there would overlap their neighbours' images",
                            lo[k], hi[k], axes[k], d.aabb[0][k], d.aabb[1][k]
                        ),
                    ));
                }
                if tile[k] > 1 {
                    // the copies, each one region wide (one period for a packing read back)
                    let width = if p.region.is_some() {
                        hi[k] - lo[k]
                    } else {
                        per[k].abs()
                    };
                    let extent = (tile[k] - 1) as f64 * per[k].abs() + width;
                    if extent > len[k] + slack {
                        return Err(bad(
                            &format!("particles[{i}].tile_period"),
                            format!(
                                "{} copies {:e} apart span {:e} along the periodic axis {}, more than the box's {:e}: wrapped copies would overlap (a periodic packing of period P tiles a box of t P)",
                                tile[k], per[k], extent, axes[k], len[k]
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// Index of the material named `name`.
    pub fn material_index(&self, name: &str) -> Option<usize> {
        self.material.iter().position(|m| m.name == name)
    }
}
