//! The set-up the balance tests share: a closed, adiabatic 0.1 m box of air (O₂, N₂) at rest
//! at 1 bar, all six faces walls.

use std::sync::Arc;
use xdem_cfd::fluid::FluidSolver;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::reacting::{GasBoundary, InitialGas, PorousReactingParams, PorousReactingSolver};
use xdem_core::{GasMixture, Species, Vec3};

/// A closed box of `cells`³ cells of gas at `temperature` (K) with O₂ mass fraction `o2` (the
/// rest N₂), porosity `porosity` everywhere, solved with `params`.
pub fn closed_air_box(
    cells: usize,
    temperature: f64,
    o2: f64,
    porosity: f64,
    params: PorousReactingParams,
) -> PorousReactingSolver {
    let mesh = Arc::new(
        BoxMesh {
            lengths: Vec3::new(0.1, 0.1, 0.1),
            cells: [cells; 3],
            ..BoxMesh::default()
        }
        .build()
        .unwrap(),
    );
    let mixture = GasMixture::new(&[Species::O2, Species::N2]).unwrap();
    let boundaries = ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"]
        .into_iter()
        .map(|p| (p, GasBoundary::Wall { temperature: None }))
        .collect();
    let mut solver = PorousReactingSolver::new(
        mesh,
        mixture,
        InitialGas {
            pressure: 1.0e5,
            temperature,
            velocity: Vec3::zeros(),
            mass_fractions: vec![o2, 1.0 - o2],
        },
        boundaries,
        params,
        0.01,
    )
    .unwrap();
    let n = solver.mesh().n_cells();
    solver.set_porosity(&vec![porosity; n]).unwrap();
    solver
}
