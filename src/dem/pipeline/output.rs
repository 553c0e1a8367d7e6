//! Output files of a run: `series.csv` (energy ledger, momenta, contacts, volumes),
//! `final.csv` (one row per particle), VTK frames (`frame-NNNNNN.vtu`, XML unstructured grid,
//! ASCII) with a `.pvd` index, and restart files (JSON, f64 printed to round-trip exactly).

use super::sim::{SeriesRow, Simulation};
use crate::mesh::shsurface::radial_mesh;
use std::fmt::Write as _;

/// Header of `series.csv`.
pub const SERIES_HEADER: &str = "step,time,kinetic_translational,kinetic_rotational,elastic,gravitational,dissipated,total,px,py,pz,lx,ly,lz,contacts,particle_volume,fines_volume,abraded_energy,outside,wall_work";

/// One line of `series.csv` (no newline). Floats use Rust's shortest round-trip form.
pub fn series_line(r: &SeriesRow) -> String {
    format!(
        "{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e},{:e},{:e},{},{:e}",
        r.step,
        r.time,
        r.kinetic_translational,
        r.kinetic_rotational,
        r.elastic,
        r.gravitational,
        r.dissipated,
        r.total,
        r.p[0],
        r.p[1],
        r.p[2],
        r.l[0],
        r.l[1],
        r.l[2],
        r.contacts,
        r.particle_volume,
        r.fines_volume,
        r.abraded,
        r.outside,
        r.wall_work
    )
}

/// `final.csv`: `id,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,degree,volume` with (x, y, z) the
/// world position of each particle's SH origin and q the file → world rotation, so the file
/// can be fed back as particle poses.
pub fn final_csv(sim: &Simulation) -> String {
    let mut s = String::from("id,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,degree,volume\n");
    for (i, b) in sim.bodies.iter().enumerate() {
        let (x, q) = sim.file_pose(i);
        let v = b.state.velocity;
        let w = sim.angular_velocity(i);
        let _ = writeln!(
            s,
            "{i},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e}",
            x[0],
            x[1],
            x[2],
            q[0],
            q[1],
            q[2],
            q[3],
            v[0],
            v[1],
            v[2],
            w[0],
            w[1],
            w[2],
            b.phys_degree,
            b.phys.shape.volume()
        );
    }
    s
}

/// A display mesh in a body frame: (vertices, triangles).
pub type DisplayMesh = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// Display mesh of a body's physical shape in its body frame.
pub fn display_mesh(sim: &Simulation, i: usize, rings: usize) -> DisplayMesh {
    let b = &sim.bodies[i];
    let shape = &b.phys.shape;
    let m = shape.sh_to_body();
    let o = shape.sh_origin_body();
    let mesh = radial_mesh(rings, |t, p| {
        let d = nalgebra::Vector3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
        (shape.radius_in_body(&(m * d)), 0.0, 0.0)
    });
    let verts = mesh
        .vertices
        .iter()
        .map(|v| {
            let x = o + m * v;
            [x.x, x.y, x.z]
        })
        .collect();
    (verts, mesh.faces)
}

/// One VTK frame: every particle's surface with cell fields id, degree, velocity,
/// angular_velocity, volume. `meshes[i]` are the body-frame display meshes.
pub fn vtu(sim: &Simulation, meshes: &[DisplayMesh]) -> String {
    let np: usize = meshes.iter().map(|m| m.0.len()).sum();
    let nc: usize = meshes.iter().map(|m| m.1.len()).sum();
    let mut s = String::with_capacity(64 * (np + nc) + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{nc}\">");
    s.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for (i, m) in meshes.iter().enumerate() {
        for v in &m.0 {
            let x = sim.to_world(i, *v);
            let _ = writeln!(s, "{:e} {:e} {:e}", x[0], x[1], x[2]);
        }
    }
    s.push_str("</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    let mut base = 0usize;
    for m in meshes {
        for f in &m.1 {
            let _ = writeln!(
                s,
                "{} {} {}",
                base + f[0] as usize,
                base + f[1] as usize,
                base + f[2] as usize
            );
        }
        base += m.0.len();
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 1..=nc {
        let _ = write!(s, "{} ", 3 * k);
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..nc {
        s.push_str("5 ");
    }
    s.push_str("\n</DataArray>\n</Cells>\n<CellData Scalars=\"id\">\n");
    let per_cell = |s: &mut String,
                    name: &str,
                    kind: &str,
                    comps: usize,
                    f: &dyn Fn(usize) -> Vec<f64>| {
        let _ = writeln!(
            s,
            "<DataArray type=\"{kind}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"ascii\">"
        );
        for (i, m) in meshes.iter().enumerate() {
            let v = f(i);
            let line = v
                .iter()
                .map(|x| {
                    if kind == "Float64" {
                        format!("{x:e}")
                    } else {
                        format!("{}", *x as i64)
                    }
                })
                .collect::<Vec<_>>()
                .join(" ");
            for _ in 0..m.1.len() {
                s.push_str(&line);
                s.push('\n');
            }
        }
        s.push_str("</DataArray>\n");
    };
    per_cell(&mut s, "id", "Int64", 1, &|i| vec![i as f64]);
    per_cell(&mut s, "degree", "Int64", 1, &|i| {
        vec![sim.bodies[i].phys_degree as f64]
    });
    per_cell(&mut s, "contact_degree", "Int64", 1, &|i| {
        vec![sim.bodies[i].contact_degree as f64]
    });
    per_cell(&mut s, "velocity", "Float64", 3, &|i| {
        sim.bodies[i].state.velocity.to_vec()
    });
    per_cell(&mut s, "angular_velocity", "Float64", 3, &|i| {
        sim.angular_velocity(i).to_vec()
    });
    per_cell(&mut s, "volume", "Float64", 1, &|i| {
        vec![sim.bodies[i].phys.shape.volume()]
    });
    s.push_str("</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

/// The `.pvd` index of frames `(time, file name)`.
pub fn pvd(frames: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (t, f) in frames {
        let _ = writeln!(s, "<DataSet timestep=\"{t:e}\" part=\"0\" file=\"{f}\"/>");
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}
