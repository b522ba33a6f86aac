//! One implicit time step of one particle: paper Eqs 1–12 coupled and solved together.
//!
//! Unknowns per radial cell: temperature T (Eq. 3), the partial densities ρ_i of every gas
//! species in the pores (Eq. 4) and the partial densities ρ_j of every solid phase. Porosity
//! follows the solid volume (Eq. 8), the inner surface the surface-carrying phase (Eq. 9).
//!
//! Each iteration of a step (backward Euler in time):
//! 1. evaluates properties at the current iterate: λ_eff (Eqs 5–6), D_eff (Eq. 7), viscosity,
//!    ρc_p, the pore pressure p = T Σ ρ_i R_i (ideal gas), the reaction rates, their Jacobian
//!    (finite differences) and heats;
//! 2. evaluates the Darcy mass flux through every face, F = −A K (ρ/μ) ∂(ε p)/∂r (Eqs 1–2:
//!    ε ρ v with v from Eq. 2), the surface face against the surrounding pressure; the species
//!    carry it upwind, so gas produced inside flows out, and Eq. 1 is the sum of the species
//!    equations;
//! 3. assembles the Newton system for all cells — conduction, diffusion and Darcy advection
//!    between cells (with the pressure a function of the unknowns, so the pressure–flow coupling
//!    is implicit), reactions coupling the unknowns of a cell, the symmetry condition Eq. 10 at
//!    the centre and the surface conditions Eqs 11–12 — and solves it block-tridiagonally
//!    (dense m×m blocks, m = 1 + species + phases).
//!
//! Species diffusion is implemented in mass-fraction form, j_i = −ρ D_eff,i ∂Y_i/∂r, with the
//! usual correction flux −Y_i Σ_j j_j, and the film transfer of Eq. 12 as β_i ρ_∞ (Y_i,R − Y_i,∞)
//! (with the same correction). Where the total gas density is uniform this is exactly the
//! ∂ρ_i/∂r form written in Eq. 4 and the ρ_i form of Eq. 12; where it is not (temperature or
//! pressure gradients), the written form would let "diffusion" carry a net gas mass flux that
//! competes with Darcy's law (Eq. 2) and breaks the ideal-gas pressure; here all net gas flow
//! is Darcy flow.
//!
//! The energy equation is Eq. 3 in heat-capacity form, ρc_p ∂T/∂t with ρc_p = Σ_j ρ_j c_p,j of
//! the solid phases (the gas thermal mass is neglected, as the paper does below Eq. 4) and the
//! heat source −Σ_k ω_k ΔH_k(T) at the local temperature; with ΔH_k from the species and phase
//! enthalpies this is the total-enthalpy balance of the solid rewritten.
//!
//! The surface temperature T_R of Eq. 11 is eliminated from the outer cell's balance with a
//! reconstruction of the temperature profile in that cell (`surface_profile`): the thermal
//! layer of a semi-infinite solid while the layer is thinner than the cell after the particle
//! was exposed (its exposure time is part of the state), then the parabola through the cell
//! mean and the fluxes through both of its faces. On a fine grid both tend to the half-cell
//! linear profile; on a coarse one T_R no longer runs ahead of the conduction the grid can
//! represent (xdem issue #21; the error against the analytic series is tabled in
//! `tests/conversion_radial_grid.rs`).
//!
//! Transport coefficients (λ, D, ρ/μ and ε of the Darcy conductance, the correction flux), the
//! surface temperature used to linearise radiation and the Stefan flux are lagged one iteration
//! (Picard); reactions, the Darcy fluxes, the mass fractions and the porosity–gas storage
//! product are linearised exactly (Newton). The iteration stops when the largest scaled update
//! falls below the tolerance. Because every flux is computed once per face and used with
//! opposite signs by both neighbours, and the linearised rate of a reaction is the same in the
//! solid and the gas equations, the converged step conserves every element and the energy
//! ledger to round-off plus the square of the last update.

use crate::Real;
use crate::assembly::{Grid, SurfaceLinearisation, harmonic};
use crate::block::solve_block_tridiagonal;
use crate::error::ConversionError;
use crate::kinetics::{LocalState, ReactionKinetics};
use crate::model::ConversionModel;
use crate::params::{MAX_REACTIONS, MAX_SOLID_PHASES};
use crate::properties::{
    blowing_factor, effective_conductivity, effective_diffusivity, semi_infinite_layer,
};
use crate::scratch::Scratch;
use crate::surroundings::{MassTransfer, ParticleOutputs, Surroundings};
use xdem_core::Species;
use xdem_core::constants::STEFAN_BOLTZMANN;

/// Mutable view of one particle's slice of every state field.
pub(crate) struct ParticleView<'a> {
    pub id: u64,
    pub radius: &'a mut Real,
    pub initial_mass: Real,
    pub initial_solid_density: Real,
    pub surface_per_mass: Real,
    pub surface_temperature: &'a mut Real,
    pub surface_mass_flux: &'a mut Real,
    pub exposure_time: &'a mut Real,
    pub temperature: &'a mut [Real],
    pub porosity: &'a mut [Real],
    pub gas: &'a mut [Real],
    pub solid: &'a mut [Real],
}

/// The gas film at the outer surface: the surroundings turned into the quantities the
/// boundary conditions use.
pub(crate) struct FilmBoundary {
    /// Partial densities ρ_i,∞, kg/m³.
    pub density: [Real; Species::COUNT],
    /// Total density ρ_∞, kg/m³.
    pub total_density: Real,
    /// Base film coefficients β_i before any blowing correction, m/s.
    pub beta: [Real; Species::COUNT],
    /// Apply the Stefan correction.
    pub stefan: bool,
}

/// Sums over the sub-steps of one step (whole-body amounts).
#[derive(Default, serde::Serialize, serde::Deserialize)]
struct Ledger {
    heat_stored: Real,
    heat_of_reactions: Real,
    heat_through_surface: Real,
    heat_to_gas: Real,
    radiation: Real,
    species: [Real; Species::COUNT],
    iterations: u32,
}

/// Failure of one sub-step, before it is decided whether to split the step.
struct StepFailure {
    cell: usize,
    quantity: usize,
    residual: Real,
    iterations: usize,
}

/// The surface temperature from the outer cell (Eq. 11 with T_R eliminated): returns (g, κ)
/// with T_R = T_* + q_in/g, T_* = T_N + κ (T_N − T_{N−1}), where q_in is the heat flux entering
/// through the surface (W/m²), g = λ_N/d a conductance (W/(m² K)) and κ a dimensionless
/// extrapolation weight. `conductivity` λ_N (W/(m K)) and `heat_capacity` ρc_p,N (J/(m³ K)) of
/// the outer cell, `inner_conductivity` the harmonic λ of its inner face (0 for one cell);
/// `dr` the cell width and `depth` V_N/A_N the outer cell's volume per surface area, m;
/// `exposed` the time since the surface was exposed, s; `h` = α + h_rad, W/(m² K).
///
/// - Profile filling the cell (t ≥ t_L = (V_N/A_N)²/(π a)): the parabola through the cell mean
///   T_N, the surface flux q_in and the inner-face flux q_f = λ_f (T_N − T_{N−1})/Δr gives
///   T_R = T_N + Δr (q_in/3 + q_f/6)/λ_N: d = Δr/3, κ = λ_f/(6 λ_N). As Δr → 0 (q_f → q_in)
///   this is the half-cell value Δr/2 of a linear profile, to which it converges.
/// - Thin layer after a sudden exposure of a body uniform at first (t < t_L): a linear or
///   parabolic profile would put T_R far ahead of what conduction can have carried in. The
///   layer is the semi-infinite solid's ([`crate::properties::semi_infinite_layer`], δ, τ):
///   T_R = T_i + q_in δ/λ, with the cell mean above T_i by the heat absorbed,
///   T_N = T_i + q_in τ/(ρc_p,N V_N/A_N), so d_L = δ − a τ/(V_N/A_N), κ = 0 (the layer has not
///   reached the inner face). t_L is where d_L stops growing at small β: the layer fills the
///   cell.
/// - Between, the two estimates are blended linearly in time with w = t/t_L, so that T_R is
///   continuous in time: d = (1 − w) d_L + w Δr/3, κ = w λ_f/(6 λ_N).
///
/// `exposed = ∞` (or no heat capacity or conductivity) is the parabola. Either way the heat
/// flux the particle receives is the one its surface gives up, q_in = g (T_R − T_*).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn surface_profile(
    conductivity: Real,
    inner_conductivity: Real,
    heat_capacity: Real,
    dr: Real,
    depth: Real,
    exposed: Real,
    h: Real,
) -> (Real, Real) {
    let kappa = if conductivity > 0.0 {
        inner_conductivity / (6.0 * conductivity)
    } else {
        0.0
    };
    let parabola = dr / 3.0;
    if conductivity > 0.0 && heat_capacity > 0.0 && exposed.is_finite() && exposed > 0.0 {
        let a = conductivity / heat_capacity;
        let t_layer = depth * depth / (std::f64::consts::PI * a);
        if exposed < t_layer {
            let (delta, tau) = semi_infinite_layer(a, exposed, h.max(0.0), conductivity);
            let d_layer = (delta - a * tau / depth).max(0.0);
            let w = exposed / t_layer;
            let d = (1.0 - w) * d_layer + w * parabola;
            return (conductivity / d, w * kappa);
        }
    }
    (conductivity / parabola, kappa)
}

impl<K: ReactionKinetics> ConversionModel<K> {
    /// Steps one particle by `dt`, splitting the step when the iteration fails.
    pub(crate) fn step_particle(
        &self,
        view: &mut ParticleView<'_>,
        surroundings: &Surroundings,
        dt: Real,
        scratch: &mut Scratch,
        out: &mut ParticleOutputs,
    ) -> Result<(), ConversionError> {
        let boundary = self.film_boundary(surroundings, *view.radius);
        scratch.backup_temperature.copy_from_slice(view.temperature);
        scratch.backup_porosity.copy_from_slice(view.porosity);
        scratch.backup_gas.copy_from_slice(view.gas);
        scratch.backup_solid.copy_from_slice(view.solid);
        let backup_surface = (
            *view.surface_temperature,
            *view.surface_mass_flux,
            *view.exposure_time,
        );
        let mut substeps: usize = 1;
        let mut halvings = 0;
        let mut total_iterations = 0u32;
        let ledger = loop {
            let mut ledger = Ledger::default();
            let h = dt / substeps as Real;
            let mut failure = None;
            for _ in 0..substeps {
                match self.advance(view, surroundings, &boundary, h, scratch, &mut ledger) {
                    Ok(()) => {}
                    Err(f) => {
                        failure = Some(f);
                        break;
                    }
                }
            }
            total_iterations += ledger.iterations;
            match failure {
                None => break ledger,
                Some(f) => {
                    if halvings >= self.params.max_step_halvings {
                        return Err(self.failure_error(view.id, f));
                    }
                    halvings += 1;
                    substeps *= 2;
                    view.temperature
                        .copy_from_slice(&scratch.backup_temperature);
                    view.porosity.copy_from_slice(&scratch.backup_porosity);
                    view.gas.copy_from_slice(&scratch.backup_gas);
                    view.solid.copy_from_slice(&scratch.backup_solid);
                    (
                        *view.surface_temperature,
                        *view.surface_mass_flux,
                        *view.exposure_time,
                    ) = backup_surface;
                }
            }
        };
        let mut released = [0.0; Species::COUNT];
        self.shrink_if_depleted(view, scratch, &mut released);
        self.check_finite(view)?;

        let ns = self.mixture.len();
        let mut species_mass_flow = [0.0; Species::COUNT];
        for i in 0..ns {
            species_mass_flow[i] = (ledger.species[i] + released[i]) / dt;
        }
        *out = ParticleOutputs {
            surface_temperature: *view.surface_temperature,
            mean_temperature: self.mean_temperature(view),
            heat_to_gas: ledger.heat_to_gas / dt,
            radiation_to_surroundings: ledger.radiation / dt,
            species_mass_flow,
            mass: self.solid_mass(view),
            mass_fraction: self.solid_mass(view) / view.initial_mass,
            radius: *view.radius,
            equivalent_radius: self.equivalent_radius(*view.radius, view.solid),
            heat_stored: ledger.heat_stored,
            heat_of_reactions: ledger.heat_of_reactions,
            heat_through_surface: ledger.heat_through_surface,
            substeps: substeps as u32,
            iterations: total_iterations,
        };
        Ok(())
    }

    fn failure_error(&self, particle: u64, f: StepFailure) -> ConversionError {
        if !f.residual.is_finite() {
            return ConversionError::NonFinite {
                particle,
                cell: f.cell,
                quantity: self.unknown_name(f.quantity),
                value: f.residual,
            };
        }
        ConversionError::NoConvergence {
            particle,
            cell: f.cell,
            quantity: self.unknown_name(f.quantity),
            residual: f.residual,
            iterations: f.iterations,
        }
    }

    /// Name of unknown `q` of a cell (0 temperature, then species, then phases).
    pub(crate) fn unknown_name(&self, q: usize) -> String {
        let ns = self.mixture.len();
        if q == 0 {
            "temperature".into()
        } else if q <= ns {
            format!("gas density of {}", self.mixture.species()[q - 1])
        } else {
            format!(
                "solid density of {}",
                self.params.solid_phases[q - 1 - ns].name
            )
        }
    }

    fn film_boundary(&self, s: &Surroundings, radius: Real) -> FilmBoundary {
        let ns = self.mixture.len();
        let y = &s.mass_fractions[..ns];
        let total_density = self.mixture.density(s.pressure, s.gas_temperature, y);
        let mut density = [0.0; Species::COUNT];
        for i in 0..ns {
            density[i] = y[i] * total_density;
        }
        let (beta, stefan) = match s.mass_transfer {
            MassTransfer::Coefficients(b) => (b, false),
            MassTransfer::Sherwood {
                sherwood,
                stefan_correction,
            } => {
                let mut d = [0.0; Species::COUNT];
                self.mixture
                    .diffusivities(s.gas_temperature, s.pressure, y, &mut d[..ns]);
                let mut b = [0.0; Species::COUNT];
                for i in 0..ns {
                    b[i] = sherwood * d[i] / (2.0 * radius);
                }
                (b, stefan_correction)
            }
        };
        FilmBoundary {
            density,
            total_density,
            beta,
            stefan,
        }
    }

    /// Porosity of a cell after the solids changed from `old_solid` to `solid` (Eq. 8).
    #[inline]
    fn porosity_from_solids(&self, old_porosity: Real, old_solid: &[Real], solid: &[Real]) -> Real {
        let delta = self.params.porosity_change_factor;
        let mut eps = old_porosity;
        for (j, phase) in self.params.solid_phases.iter().enumerate() {
            eps -= (solid[j] - old_solid[j]) / (delta * phase.intrinsic_density);
        }
        eps.clamp(1e-9, 1.0 - 1e-9)
    }

    /// Specific inner surface of a cell (Eq. 9 integrated: S = S₀ ρ_j/ρ_j,0).
    #[inline]
    fn inner_surface(&self, surface_per_mass: Real, solid: &[Real]) -> Real {
        match self.params.surface_phase {
            Some(j) => surface_per_mass * solid[j].max(0.0),
            None => surface_per_mass,
        }
    }

    /// One backward-Euler sub-step of size `h`.
    fn advance(
        &self,
        view: &mut ParticleView<'_>,
        sur: &Surroundings,
        boundary: &FilmBoundary,
        h: Real,
        sc: &mut Scratch,
        ledger: &mut Ledger,
    ) -> Result<(), StepFailure> {
        let p = &self.params;
        let n = p.cells;
        let ns = self.mixture.len();
        let nq = p.solid_phases.len();
        let nr = self.reaction_count();
        let m = sc.m;
        let geometry = p.geometry;
        let radius = *view.radius;
        let dr = radius / n as Real;
        let face_r = |f: usize| radius * f as Real / n as Real;
        let area = |f: usize| geometry.face_area(face_r(f));
        let volume = |c: usize| geometry.shell_volume(face_r(c), face_r(c + 1));
        let surface_area = area(n);
        let measure = geometry.measure();
        let grid = Grid::new(geometry, n, radius);
        // Time since the surface was exposed, at the end of this sub-step (backward Euler).
        let exposed = *view.exposure_time + h;

        sc.old_temperature.copy_from_slice(view.temperature);
        sc.old_porosity.copy_from_slice(view.porosity);
        sc.old_gas.copy_from_slice(view.gas);
        sc.old_solid.copy_from_slice(view.solid);
        let solid_scale = (0..n)
            .map(|c| sc.old_solid[c * nq..(c + 1) * nq].iter().sum::<Real>())
            .fold(view.initial_solid_density * 1e-6, Real::max);

        let mut last_worst = (Real::NAN, n - 1, 0usize);
        for iteration in 1..=p.max_iterations {
            // --- 1. properties, rates and their Jacobian at the current iterate ---
            for c in 0..n {
                self.cell_properties(view, c, sc);
            }
            // --- 2. Darcy mass flux through every face, Eqs 1–2 with p = T Σ ρ_i R_i ---
            // F_f = −K_f Δ(ε p), conductance K_f = A_f K (ρ/μ)_f/Δr (lagged), pressure of the
            // unknowns themselves (Newton), so Eq. 1 is the sum of the species equations.
            let k_perm = p.permeability;
            sc.face_flux[0] = 0.0;
            sc.face_conductance[0] = 0.0;
            for f in 1..=n {
                let k = if f == n {
                    area(n) * k_perm * sc.density_over_viscosity[n - 1] / (0.5 * dr)
                } else {
                    area(f)
                        * k_perm
                        * 0.5
                        * (sc.density_over_viscosity[f - 1] + sc.density_over_viscosity[f])
                        / dr
                };
                sc.face_conductance[f] = k;
                sc.face_flux[f] = if f == n {
                    k * view.porosity[n - 1] * (sc.pressure[n - 1] - sur.pressure)
                } else {
                    -k * (view.porosity[f] * sc.pressure[f]
                        - view.porosity[f - 1] * sc.pressure[f - 1])
                };
            }

            // --- 3. surface coefficients (Eqs 11–12), linearised about the last iterate ---
            let alpha = sur.heat_transfer_coefficient;
            let t_lin = *view.surface_temperature;
            let emis_sigma = p.emissivity * STEFAN_BOLTZMANN;
            let h_rad = 4.0 * emis_sigma * t_lin.powi(3);
            let b_rad =
                emis_sigma * (t_lin.powi(4) - sur.radiation_temperature.powi(4)) - h_rad * t_lin;
            let q_contact = sur.contact_heat / (measure * surface_area);
            // T_R = T_* + q_in/g_half with T_* = T_N + κ (T_N − T_{N−1}): see surface_profile.
            let (g_half, kappa) = surface_profile(
                sc.conductivity[n - 1],
                if n > 1 {
                    harmonic(sc.conductivity[n - 2], sc.conductivity[n - 1])
                } else {
                    0.0
                },
                sc.heat_capacity[n - 1],
                dr,
                grid.volume(n - 1) / surface_area,
                exposed,
                alpha + h_rad,
            );
            let denom = g_half + alpha + h_rad;
            // Outgoing heat flux q_out = a_s T_* + q0 after eliminating T_R.
            let a_s = g_half * (alpha + h_rad) / denom;
            let q0 = g_half * (-alpha * sur.gas_temperature + b_rad - q_contact) / denom;
            // Species diffusion in mass-fraction form (see the module docs): conductance
            // A_f ρ_f D_eff,f/Δr per face, film conductance in series with the half cell.
            let total_at =
                |c: usize, sc: &Scratch| sc.gas_total[c].max(1e-12 * boundary.total_density);
            let mut film = [0.0; Species::COUNT];
            for (i, g) in film.iter_mut().enumerate().take(ns) {
                let mut beta = boundary.beta[i];
                if boundary.stefan && beta > 0.0 {
                    beta *=
                        blowing_factor(*view.surface_mass_flux / (boundary.total_density * beta));
                }
                let g_diff = 2.0 * sc.diffusivity[(n - 1) * ns + i] * total_at(n - 1, sc) / dr;
                let g_film = beta * boundary.total_density;
                *g = if g_film > 0.0 && g_diff > 0.0 {
                    surface_area * g_film * g_diff / (g_film + g_diff)
                } else {
                    0.0
                };
            }
            for f in 1..n {
                let rho_f = 0.5 * (total_at(f - 1, sc) + total_at(f, sc));
                for i in 0..ns {
                    sc.face_diffusion[f * ns + i] = area(f)
                        * rho_f
                        * harmonic(sc.diffusivity[(f - 1) * ns + i], sc.diffusivity[f * ns + i])
                        / dr;
                }
            }
            // Lagged correction flux −Y_i,f Σ_j j_j per face, so the diffusive fluxes carry no net
            // mass (that is Darcy's job, Eq. 2).
            for f in 1..=n {
                let mut net = 0.0;
                let mut y_face = [0.0; Species::COUNT];
                for i in 0..ns {
                    let y_in = view.gas[(f - 1) * ns + i] / total_at(f - 1, sc);
                    let (y_out, g) = if f < n {
                        (
                            view.gas[f * ns + i] / total_at(f, sc),
                            sc.face_diffusion[f * ns + i],
                        )
                    } else {
                        (boundary.density[i] / boundary.total_density, film[i])
                    };
                    net += -g * (y_out - y_in);
                    y_face[i] = 0.5 * (y_in + y_out);
                }
                for i in 0..ns {
                    sc.correction[f * ns + i] = -y_face[i] * net;
                }
            }

            // --- 4. Newton system ---
            let surface = SurfaceLinearisation {
                heat_slope: a_s * (1.0 + kappa),
                inner_heat_slope: -a_s * kappa,
                heat_offset: q0,
                film,
            };
            self.assemble(&grid, view, boundary, &surface, h, sc);
            if let Err(cell) = solve_block_tridiagonal(
                n,
                m,
                &sc.lower,
                &mut sc.diag,
                &sc.upper,
                &mut sc.rhs,
                &mut sc.block,
            ) {
                return Err(StepFailure {
                    cell,
                    quantity: 0,
                    residual: Real::NAN,
                    iterations: iteration,
                });
            }

            // --- 5. update and convergence test ---
            let mut worst = (0.0 as Real, 0usize, 0usize);
            let note = |value: Real, cell: usize, q: usize, worst: &mut (Real, usize, usize)| {
                if value.is_nan() || value > worst.0 {
                    *worst = (value, cell, q);
                }
            };
            // The porosity in the surface Darcy flux is a lagged coefficient (like K ρ/μ).
            let eps_surface = view.porosity[n - 1];
            // Scaled size of the unclipped Newton update.
            for c in 0..n {
                let dx = &sc.rhs[c * m..(c + 1) * m];
                let t_new = view.temperature[c] + dx[0];
                note((dx[0] / t_new).abs(), c, 0, &mut worst);
                if t_new.is_nan() || t_new <= 0.0 {
                    note(Real::INFINITY, c, 0, &mut worst);
                }
                let gas_scale = sc.gas_total[c].abs().max(1e-12 * boundary.total_density);
                for i in 0..ns {
                    note((dx[1 + i] / gas_scale).abs(), c, 1 + i, &mut worst);
                }
                for j in 0..nq {
                    note(
                        (dx[1 + ns + j] / solid_scale).abs(),
                        c,
                        1 + ns + j,
                        &mut worst,
                    );
                }
            }
            // Densities cannot be negative: while iterating, an overshoot past 0 (a fast sink) is
            // cut back, so the next linearisation sees the rate law on its physical side. The
            // final (converged) update is applied as solved, keeping the step exactly
            // conservative; it can leave a density negative by at most the tolerance.
            let clip = worst.0 > p.tolerance;
            for c in 0..n {
                let dx = &sc.rhs[c * m..(c + 1) * m];
                view.temperature[c] += dx[0];
                for i in 0..ns {
                    let g = &mut view.gas[c * ns + i];
                    *g += dx[1 + i];
                    if clip {
                        *g = g.max(0.0);
                    }
                }
                for j in 0..nq {
                    let s = &mut view.solid[c * nq + j];
                    *s += dx[1 + ns + j];
                    if clip {
                        *s = s.max(0.0);
                    }
                }
                view.porosity[c] = self.porosity_from_solids(
                    sc.old_porosity[c],
                    &sc.old_solid[c * nq..(c + 1) * nq],
                    &view.solid[c * nq..(c + 1) * nq],
                );
            }
            // New surface temperature and net surface mass flux (lagged coefficients).
            let t_n = view.temperature[n - 1];
            let t_inner = if n > 1 { view.temperature[n - 2] } else { t_n };
            let t_star = t_n + kappa * (t_n - t_inner);
            let t_surface =
                (g_half * t_star + alpha * sur.gas_temperature - b_rad + q_contact) / denom;
            note(
                ((t_surface - t_lin) / t_surface).abs(),
                n - 1,
                0,
                &mut worst,
            );
            let surface_gas = &view.gas[(n - 1) * ns..n * ns];
            let total_surface: Real = surface_gas
                .iter()
                .sum::<Real>()
                .max(1e-12 * boundary.total_density);
            let p_surface: Real = view.temperature[n - 1]
                * surface_gas
                    .iter()
                    .zip(&self.species_gas_constant)
                    .map(|(r, rg)| r * rg)
                    .sum::<Real>();
            // Same expression as the residual, with the lagged coefficients and the new state.
            let f_surface = sc.face_conductance[n] * eps_surface * (p_surface - sur.pressure);
            let mut species_out = [0.0; Species::COUNT];
            let mut net = 0.0;
            for i in 0..ns {
                let y = surface_gas[i] / total_surface;
                let y_inf = boundary.density[i] / boundary.total_density;
                let y_up = if sc.face_flux[n] > 0.0 { y } else { y_inf };
                species_out[i] =
                    f_surface * y_up + film[i] * (y - y_inf) + sc.correction[n * ns + i];
                net += species_out[i];
            }
            let net_flux = net / surface_area;
            if boundary.stefan {
                let beta_max = boundary.beta[..ns]
                    .iter()
                    .fold(0.0 as Real, |a, &b| a.max(b));
                if beta_max > 0.0 {
                    let change =
                        (net_flux - *view.surface_mass_flux) / (boundary.total_density * beta_max);
                    note(change.abs(), n - 1, 0, &mut worst);
                }
            }
            *view.surface_temperature = t_surface;
            *view.surface_mass_flux = net_flux;
            last_worst = worst;

            if !worst.0.is_finite() {
                return Err(StepFailure {
                    cell: worst.1,
                    quantity: worst.2,
                    residual: worst.0,
                    iterations: iteration,
                });
            }
            if worst.0 <= p.tolerance {
                // Ledger with the coefficients of this iteration and the new state.
                let mut stored = 0.0;
                let mut reaction_heat = 0.0;
                for c in 0..n {
                    let v = volume(c);
                    stored +=
                        v * sc.heat_capacity[c] * (view.temperature[c] - sc.old_temperature[c]);
                    let dx = &sc.rhs[c * m..(c + 1) * m];
                    for k in 0..nr {
                        let jac = &sc.jacobian[(c * nr + k) * m..(c * nr + k + 1) * m];
                        let omega_lin = sc.rates[c * nr + k]
                            + jac.iter().zip(dx).map(|(a, b)| a * b).sum::<Real>();
                        reaction_heat -= v * omega_lin * sc.heats[c * nr + k];
                    }
                }
                let q_surface = a_s * t_star + q0;
                ledger.heat_stored += measure * stored;
                ledger.heat_of_reactions += measure * h * reaction_heat;
                ledger.heat_through_surface -= measure * h * surface_area * q_surface;
                ledger.heat_to_gas +=
                    measure * h * surface_area * alpha * (t_surface - sur.gas_temperature);
                ledger.radiation += measure * h * surface_area * (h_rad * t_surface + b_rad);
                for i in 0..ns {
                    ledger.species[i] += measure * h * species_out[i];
                }
                ledger.iterations += iteration as u32;
                *view.exposure_time = exposed;
                return Ok(());
            }
        }
        Err(StepFailure {
            cell: last_worst.1,
            quantity: last_worst.2,
            residual: last_worst.0,
            iterations: self.params.max_iterations,
        })
    }

    /// Properties, rates, Jacobian and heats of cell `c` at the current iterate.
    fn cell_properties(&self, view: &ParticleView<'_>, c: usize, sc: &mut Scratch) {
        let p = &self.params;
        let ns = self.mixture.len();
        let nq = p.solid_phases.len();
        let nr = self.reaction_count();
        let m = sc.m;
        let t = view.temperature[c];
        let gas = &view.gas[c * ns..(c + 1) * ns];
        let solid = &view.solid[c * nq..(c + 1) * nq];
        let eps = view.porosity[c];

        let mut y = [0.0; Species::COUNT];
        let total: Real = gas.iter().map(|r| r.max(0.0)).sum();
        let total = total.max(1e-300);
        let mut pressure_over_t = 0.0;
        for i in 0..ns {
            y[i] = gas[i].max(0.0) / total;
            // Signed: the Darcy flux must be a smooth function of the unknowns for Newton.
            pressure_over_t += gas[i] * self.species_gas_constant[i];
        }
        let pressure = pressure_over_t * t;
        sc.gas_total[c] = gas.iter().sum::<Real>();
        sc.pressure[c] = pressure;
        let mut d = [0.0; Species::COUNT];
        let gas_properties = self
            .mixture
            .properties(t, pressure.max(1.0), &y[..ns], &mut d[..ns]);
        let (mu, lambda_gas) = (gas_properties.viscosity, gas_properties.conductivity);
        sc.density_over_viscosity[c] = total / mu;
        for i in 0..ns {
            sc.diffusivity[c * ns + i] = effective_diffusivity(d[i], eps, p.tortuosity);
        }
        // Volume fractions η_j of the solid phases (Eq. 5), splitting 1 − ε by phase volume.
        let phase_volume: Real = p
            .solid_phases
            .iter()
            .zip(solid)
            .map(|(ph, r)| r.max(0.0) / ph.intrinsic_density)
            .sum();
        let eta_scale = if phase_volume > 0.0 {
            (1.0 - eps) / phase_volume
        } else {
            0.0
        };
        sc.conductivity[c] = effective_conductivity(
            eps,
            lambda_gas,
            p.solid_phases.iter().zip(solid).map(|(ph, r)| {
                (
                    r.max(0.0) / ph.intrinsic_density * eta_scale,
                    ph.thermal_conductivity,
                )
            }),
            t,
            p.pore_radiation_length,
        );
        // Gas thermal mass neglected against the solid (as in the paper, below Eq. 4).
        sc.heat_capacity[c] = p
            .solid_phases
            .iter()
            .zip(solid)
            .map(|(ph, r)| r.max(0.0) * ph.heat_capacity)
            .sum();

        if nr == 0 {
            return;
        }
        // Rates and their Jacobian by forward differences.
        let mut x = [0.0 as Real; 1 + Species::COUNT + MAX_SOLID_PHASES];
        x[0] = t;
        x[1..1 + ns].copy_from_slice(gas);
        x[1 + ns..1 + ns + nq].copy_from_slice(solid);
        let old_solid = &sc.old_solid[c * nq..(c + 1) * nq];
        let old_porosity = sc.old_porosity[c];
        let mut base = [0.0 as Real; MAX_REACTIONS];
        let mut pert = [0.0 as Real; MAX_REACTIONS];
        // The state as the rate laws see it; the porosity and inner surface change only with
        // the solids, the temperature factors only with the temperature, so the perturbed
        // states that keep them reuse the base values (the same values, computed once).
        let solids_state = |s: &[Real]| {
            (
                self.porosity_from_solids(old_porosity, old_solid, s),
                self.inner_surface(view.surface_per_mass, s),
            )
        };
        let eval = |x: &[Real], solids: (Real, Real), factors: &[Real], out: &mut [Real]| {
            let g = &x[1..1 + ns];
            let s = &x[1 + ns..1 + ns + nq];
            let p_over_t: Real = g
                .iter()
                .zip(&self.species_gas_constant)
                .map(|(r, rg)| r.max(0.0) * rg)
                .sum();
            let state = LocalState {
                temperature: x[0],
                pressure: p_over_t * x[0],
                porosity: solids.0,
                inner_surface: solids.1,
                gas_density: g,
                solid_density: s,
                mixture: &self.mixture,
                phases: &p.solid_phases,
            };
            self.kinetics.rates_with_factors(&state, factors, out);
        };
        let mut base_factors = [0.0 as Real; MAX_REACTIONS];
        self.kinetics
            .temperature_factors(x[0], &mut base_factors[..nr]);
        let base_solids = solids_state(&x[1 + ns..1 + ns + nq]);
        eval(&x[..m], base_solids, &base_factors[..nr], &mut base[..nr]);
        let mut factors = [0.0 as Real; MAX_REACTIONS];
        for q in 0..m {
            let saved = x[q];
            let step = if q == 0 {
                1e-7 * saved
            } else if q <= ns {
                1e-7 * saved.abs().max(1e-6 * total)
            } else {
                1e-7 * saved.abs().max(1e-6 * view.initial_solid_density)
            };
            x[q] = saved + step;
            let step = x[q] - saved;
            if q == 0 {
                self.kinetics.temperature_factors(x[0], &mut factors[..nr]);
                eval(&x[..m], base_solids, &factors[..nr], &mut pert[..nr]);
            } else if q <= ns {
                eval(&x[..m], base_solids, &base_factors[..nr], &mut pert[..nr]);
            } else {
                let solids = solids_state(&x[1 + ns..1 + ns + nq]);
                eval(&x[..m], solids, &base_factors[..nr], &mut pert[..nr]);
            }
            x[q] = saved;
            for k in 0..nr {
                sc.jacobian[(c * nr + k) * m + q] = (pert[k] - base[k]) / step;
            }
        }
        sc.rates[c * nr..(c + 1) * nr].copy_from_slice(&base[..nr]);
        let state = LocalState {
            temperature: t,
            pressure,
            porosity: eps,
            inner_surface: self.inner_surface(view.surface_per_mass, solid),
            gas_density: gas,
            solid_density: solid,
            mixture: &self.mixture,
            phases: &p.solid_phases,
        };
        self.kinetics
            .heats_of_reaction(&state, &mut sc.heats[c * nr..(c + 1) * nr]);
    }

    fn check_finite(&self, view: &ParticleView<'_>) -> Result<(), ConversionError> {
        let ns = self.mixture.len();
        let nq = self.params.solid_phases.len();
        for c in 0..self.params.cells {
            let bad = |q: usize, value: Real| ConversionError::NonFinite {
                particle: view.id,
                cell: c,
                quantity: self.unknown_name(q),
                value,
            };
            if !view.temperature[c].is_finite() {
                return Err(bad(0, view.temperature[c]));
            }
            for i in 0..ns {
                let v = view.gas[c * ns + i];
                if !v.is_finite() {
                    return Err(bad(1 + i, v));
                }
            }
            for j in 0..nq {
                let v = view.solid[c * nq + j];
                if !v.is_finite() {
                    return Err(bad(1 + ns + j, v));
                }
            }
        }
        Ok(())
    }

    fn mean_temperature(&self, view: &ParticleView<'_>) -> Real {
        let n = self.params.cells;
        let g = self.params.geometry;
        let r = *view.radius;
        let mut sum = 0.0;
        for c in 0..n {
            let v = g.shell_volume(r * c as Real / n as Real, r * (c + 1) as Real / n as Real);
            sum += v * view.temperature[c];
        }
        sum / g.shell_volume(0.0, r)
    }

    pub(crate) fn solid_mass(&self, view: &ParticleView<'_>) -> Real {
        let n = self.params.cells;
        let nq = self.params.solid_phases.len();
        let g = self.params.geometry;
        let r = *view.radius;
        let mut sum = 0.0;
        for c in 0..n {
            let v = g.shell_volume(r * c as Real / n as Real, r * (c + 1) as Real / n as Real);
            sum += v * view.solid[c * nq..(c + 1) * nq].iter().sum::<Real>();
        }
        g.measure() * sum
    }
}
