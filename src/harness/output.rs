//! Writers for run outputs: `particles.csv` (17 significant digits), legacy VTK.
//!
//! Columns: `x,V,rho,u,p,e` in 1D and `x,y,V,rho,u,v,p,e` in 2D, where `e` is the
//! specific internal energy `ε = p/((γ−1)ρ)`; fixed (ghost) particles are not written.

use crate::solver::particles::Particles;
use crate::solver::physics::IdealGas;
use std::io::Write;
use std::path::Path;

const AXES: [&str; 3] = ["x", "y", "z"];
const VEL: [&str; 3] = ["u", "v", "w"];

/// Writes `particles.csv`; refuses (with an error naming the particle) to write a
/// non-finite value.
pub fn write_particles_csv<const D: usize>(
    path: &Path,
    p: &Particles<D>,
    gas: &IdealGas,
) -> Result<(), String> {
    let mut out = String::new();
    let mut head: Vec<String> = AXES[..D].iter().map(|s| s.to_string()).collect();
    head.push("V".into());
    head.push("rho".into());
    head.extend(VEL[..D].iter().map(|s| s.to_string()));
    head.push("p".into());
    head.push("e".into());
    out.push_str(&head.join(","));
    out.push('\n');
    for i in 0..p.len() {
        if p.fixed[i] {
            continue;
        }
        let w = gas.to_prim(&p.u(i));
        let mut vals: Vec<f64> = p.pos[i].iter().copied().collect();
        vals.push(p.vol[i]);
        vals.push(w.rho);
        vals.extend(w.vel.iter().copied());
        vals.push(w.p);
        vals.push(gas.internal_energy(w.rho, w.p));
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "{}: particle {i} has a non-finite value; not written",
                path.display()
            ));
        }
        let row: Vec<String> = vals.iter().map(|v| format!("{v:.16e}")).collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    std::fs::write(path, out).map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes the non-fixed particles as a legacy-VTK point cloud (for ParaView).
pub fn write_vtk<const D: usize>(
    path: &Path,
    p: &Particles<D>,
    gas: &IdealGas,
) -> Result<(), String> {
    let idx: Vec<usize> = (0..p.len()).filter(|&i| !p.fixed[i]).collect();
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?,
    );
    let mut w = || -> std::io::Result<()> {
        writeln!(
            f,
            "# vtk DataFile Version 3.0\nsphmood particles\nASCII\nDATASET POLYDATA"
        )?;
        writeln!(f, "POINTS {} double", idx.len())?;
        for &i in &idx {
            let c = |d: usize| if d < D { p.pos[i][d] } else { 0.0 };
            writeln!(f, "{:.16e} {:.16e} {:.16e}", c(0), c(1), c(2))?;
        }
        writeln!(f, "VERTICES {} {}", idx.len(), 2 * idx.len())?;
        for k in 0..idx.len() {
            writeln!(f, "1 {k}")?;
        }
        writeln!(f, "POINT_DATA {}", idx.len())?;
        for (name, which) in [("rho", 0), ("p", 1), ("V", 2)] {
            writeln!(f, "SCALARS {name} double 1\nLOOKUP_TABLE default")?;
            for &i in &idx {
                let s = gas.to_prim(&p.u(i));
                let v = match which {
                    0 => s.rho,
                    1 => s.p,
                    _ => p.vol[i],
                };
                writeln!(f, "{v:.16e}")?;
            }
        }
        Ok(())
    };
    w().map_err(|e| format!("{}: {e}", path.display()))
}
