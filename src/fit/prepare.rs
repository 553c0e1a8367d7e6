//! Mesh preparation: scale, weld duplicate vertices, optional largest component, orientation,
//! centre (volume centroid for closed meshes, area-weighted surface centroid otherwise),
//! topology, BVH.

use super::FitError;
use crate::mesh::{
    Bvh, Topology, TriMesh, V3, clean::CleanStats, clean::weld, components, mass_properties,
    topology,
};
use serde::Serialize;

/// How the centre was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CentreKind {
    /// Volume centroid of the closed surface.
    Volume,
    /// Area-weighted centroid of the surface (the mesh is open; stated in the report).
    AreaWeighted,
    /// Mean of the points (point clouds).
    PointMean,
    /// Given by the user (`--centre`).
    Given,
}

/// Facts about the prepared mesh, for the report.
#[derive(Debug, Clone, Serialize)]
pub struct MeshFacts {
    /// Vertex count after cleaning.
    pub vertices: usize,
    /// Face count after cleaning.
    pub faces: usize,
    /// What cleaning removed.
    pub clean: CleanStats,
    /// Connected bodies in the input mesh.
    pub components_in: usize,
    /// Whether only the largest body was kept.
    pub largest_component_only: bool,
    /// Boundary edges, holes, non-manifold edges of the cleaned mesh.
    pub topology: Topology,
    /// Faces were reversed because the enclosed volume came out negative.
    pub flipped: bool,
    /// Surface area (input units²).
    pub area: f64,
    /// Enclosed volume (meaningful only when watertight).
    pub volume: f64,
    /// Centre in input coordinates (after scaling).
    pub centre: [f64; 3],
    /// How the centre was chosen.
    pub centre_kind: CentreKind,
}

/// A mesh ready for ray casting, translated so that the centre is at the origin.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The cleaned mesh, centre at the origin.
    pub mesh: TriMesh,
    /// Ray-casting tree of `mesh`.
    pub bvh: Bvh,
    /// What preparation found.
    pub facts: MeshFacts,
}

/// Relative welding tolerance (of the bounding-box diagonal).
pub const WELD_REL: f64 = 1e-9;

/// Prepare `mesh` (already scaled to output units).
pub fn prepare(mesh: TriMesh, largest: bool) -> Result<Prepared, FitError> {
    prepare_about(mesh, largest, None)
}

/// As [`prepare`], with an optional user-given centre (input coordinates after scaling).
pub fn prepare_about(
    mesh: TriMesh,
    largest: bool,
    given: Option<V3>,
) -> Result<Prepared, FitError> {
    mesh.validate()?;
    let diam = mesh.diameter();
    let (mut m, clean) = weld(&mesh, WELD_REL * diam);
    if m.faces.is_empty() {
        return Err(crate::mesh::MeshError::Degenerate.into());
    }
    let (kept, ncomp) = if largest {
        components::largest_component(&m)
    } else {
        (m.clone(), components::count_components(&m))
    };
    m = kept;
    let topo = topology::topology(&m);
    let mut flipped = false;
    if mass_properties::signed_volume(&m) < 0.0 {
        m.flip();
        flipped = true;
    }
    let (centre, kind) = match (given, topo.watertight, mass_properties::volume_centroid(&m)) {
        (Some(c), _, _) => (c, CentreKind::Given),
        (None, true, Some(c)) => (c, CentreKind::Volume),
        _ => (mass_properties::area_centroid(&m), CentreKind::AreaWeighted),
    };
    m.translate(-centre);
    let volume = mass_properties::signed_volume_about(&m, V3::zeros());
    let facts = MeshFacts {
        vertices: m.vertices.len(),
        faces: m.faces.len(),
        clean,
        components_in: ncomp,
        largest_component_only: largest,
        topology: topo,
        flipped,
        area: mass_properties::area(&m),
        volume,
        centre: [centre.x, centre.y, centre.z],
        centre_kind: kind,
    };
    let bvh = Bvh::build(&m);
    Ok(Prepared {
        mesh: m,
        bvh,
        facts,
    })
}
