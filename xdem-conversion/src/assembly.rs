//! Assembly of the Newton system of one particle (see [`crate::solver`] for the scheme).

use crate::Real;
use crate::geometry::Geometry;
use crate::kinetics::ReactionKinetics;
use crate::model::ConversionModel;
use crate::scratch::Scratch;
use crate::solver::{FilmBoundary, ParticleView};
use xdem_core::Species;

/// The radial grid of one particle during a step: `cells` equal cells on [0, `radius`].
pub(crate) struct Grid {
    pub geometry: Geometry,
    pub cells: usize,
    pub radius: Real,
    pub dr: Real,
}

impl Grid {
    pub fn new(geometry: Geometry, cells: usize, radius: Real) -> Self {
        Self {
            geometry,
            cells,
            radius,
            dr: radius / cells as Real,
        }
    }
    /// Area r^n of face `f` per unit measure.
    #[inline]
    pub fn area(&self, f: usize) -> Real {
        self.geometry
            .face_area(self.radius * f as Real / self.cells as Real)
    }
    /// Volume of cell `c` per unit measure.
    #[inline]
    pub fn volume(&self, c: usize) -> Real {
        let r = |f: usize| self.radius * f as Real / self.cells as Real;
        self.geometry.shell_volume(r(c), r(c + 1))
    }
}

/// Surface conditions of the current iteration, linearised: outgoing heat flux
/// q_out = `heat_slope` T_N + `inner_heat_slope` T_{N−1} + `heat_offset` (Eq. 11 with T_R
/// eliminated, see [`crate::solver::surface_profile`]) and the species film
/// conductances (Eq. 12 in series with the half cell), per unit measure.
pub(crate) struct SurfaceLinearisation {
    pub heat_slope: Real,
    pub inner_heat_slope: Real,
    pub heat_offset: Real,
    pub film: [Real; Species::COUNT],
}

impl<K: ReactionKinetics> ConversionModel<K> {
    /// Fills `sc.lower`, `sc.diag`, `sc.upper` (Jacobian blocks) and `sc.rhs` (−residual) for
    /// the current iterate: energy (Eq. 3), species (Eq. 4 with Darcy advection, Eqs 1–2) and
    /// solid phases, with Eq. 10 at the centre and Eqs 11–12 at the surface.
    pub(crate) fn assemble(
        &self,
        grid: &Grid,
        view: &ParticleView<'_>,
        boundary: &FilmBoundary,
        surface: &SurfaceLinearisation,
        h: Real,
        sc: &mut Scratch,
    ) {
        let p = &self.params;
        let n = p.cells;
        let ns = self.mixture.len();
        let nq = p.solid_phases.len();
        let nr = self.reaction_count();
        let m = sc.m;
        let dr = grid.dr;
        let area = |f: usize| grid.area(f);
        let volume = |c: usize| grid.volume(c);
        let surface_area = area(n);
        let (a_s, a_inner, q0, film) = (
            surface.heat_slope,
            surface.inner_heat_slope,
            surface.heat_offset,
            surface.film,
        );
        let gas_constant = &self.species_gas_constant[..ns];
        sc.lower.fill(0.0);
        sc.upper.fill(0.0);
        sc.diag.fill(0.0);
        let mm = m * m;
        for c in 0..n {
            let v = volume(c);
            let d = &mut sc.diag[c * mm..(c + 1) * mm];
            let rhs = &mut sc.rhs[c * m..(c + 1) * m];
            let t = view.temperature[c];
            // Energy, Eq. 3 (heat-capacity form, heat of reaction at the local T).
            let g_in = if c > 0 {
                area(c) * harmonic(sc.conductivity[c - 1], sc.conductivity[c]) / dr
            } else {
                0.0 // Eq. 10: no flux through the centre.
            };
            let mut r_e = v * sc.heat_capacity[c] * (t - sc.old_temperature[c]) / h;
            d[0] = v * sc.heat_capacity[c] / h + g_in;
            if c > 0 {
                r_e += g_in * (t - view.temperature[c - 1]);
                sc.lower[c * mm] = -g_in;
            }
            if c + 1 < n {
                let g_out = area(c + 1) * harmonic(sc.conductivity[c], sc.conductivity[c + 1]) / dr;
                r_e += g_out * (t - view.temperature[c + 1]);
                d[0] += g_out;
                sc.upper[c * mm] = -g_out;
            } else {
                r_e += surface_area * (a_s * t + q0);
                d[0] += surface_area * a_s;
                if c > 0 {
                    r_e += surface_area * a_inner * view.temperature[c - 1];
                    sc.lower[c * mm] += surface_area * a_inner;
                }
            }
            for k in 0..nr {
                let omega = sc.rates[c * nr + k];
                let dh = sc.heats[c * nr + k];
                r_e += v * omega * dh;
                let jac = &sc.jacobian[(c * nr + k) * m..(c * nr + k + 1) * m];
                for (dq, &jq) in d[..m].iter_mut().zip(jac) {
                    *dq += v * jq * dh;
                }
            }
            rhs[0] = -r_e;

            // Species, Eq. 4 with Darcy advection (upwind) and D_eff of Eq. 7.
            let eps = view.porosity[c];
            // Fick in mass fractions: Y_i = ρ_i/Σ_j ρ_j, ∂Y_i/∂ρ_j = (δ_ij − Y_i)/Σρ (Newton);
            // Darcy advection F_f Y_i,upwind with F_f of the unknowns (Newton).
            let total = sc.gas_total[c];
            let t_c = view.temperature[c];
            for i in 0..ns {
                let row = 1 + i;
                let rho = view.gas[c * ns + i];
                let y = rho / total;
                let mut r = v * (eps * rho - sc.old_porosity[c] * sc.old_gas[c * ns + i]) / h;
                d[row * m + row] += v * eps / h;
                if c > 0 {
                    let gd = sc.face_diffusion[c * ns + i];
                    let total_prev = sc.gas_total[c - 1];
                    let rho_prev = view.gas[(c - 1) * ns + i];
                    let y_prev = rho_prev / total_prev;
                    let (f_in, k_in) = (sc.face_flux[c], sc.face_conductance[c]);
                    let y_up = if f_in > 0.0 { y_prev } else { y };
                    // − (flux through the inner face, outward positive)
                    r -= -gd * (y - y_prev) + sc.correction[c * ns + i] + f_in * y_up;
                    let l = &mut sc.lower[c * mm + row * m..c * mm + (row + 1) * m];
                    let (eps_prev, t_prev) = (view.porosity[c - 1], view.temperature[c - 1]);
                    // ∂F_in/∂x: +K ε_prev ∂p_prev, −K ε ∂p; the residual takes −Y_up ∂F_in.
                    l[0] -= y_up * k_in * eps_prev * sc.pressure[c - 1] / t_prev;
                    d[row * m] += y_up * k_in * eps * sc.pressure[c] / t_c;
                    // The column terms take one value for j = i (δ_ij = 1) and one for all
                    // j ≠ i, and R_j times a column-free product: both evaluated once per row
                    // (the same operations on the same values as per entry).
                    let by_delta = |delta: Real| {
                        (
                            gd * (delta - y) / total,
                            -gd * (delta - y_prev) / total_prev,
                            if f_in > 0.0 {
                                f_in * (delta - y_prev) / total_prev
                            } else {
                                f_in * (delta - y) / total
                            },
                        )
                    };
                    let (own, others) = (by_delta(1.0), by_delta(0.0));
                    let advected = y_up * k_in * eps * t_c;
                    let advected_prev = y_up * k_in * eps_prev * t_prev;
                    let column =
                        |dj: &mut Real, lj: &mut Real, rg: Real, terms: (Real, Real, Real)| {
                            let (diffusion, diffusion_prev, upwind) = terms;
                            *dj += diffusion + advected * rg;
                            *lj += diffusion_prev - advected_prev * rg;
                            if f_in > 0.0 {
                                *lj -= upwind;
                            } else {
                                *dj -= upwind;
                            }
                        };
                    // Row slices of the gas columns: one bounds check per row, not per entry;
                    // the columns before i, column i, the columns after i.
                    let (d_gas, l_gas) = (&mut d[row * m + 1..row * m + 1 + ns], &mut l[1..1 + ns]);
                    for ((dj, lj), &rg) in d_gas[..i]
                        .iter_mut()
                        .zip(&mut l_gas[..i])
                        .zip(&gas_constant[..i])
                    {
                        column(dj, lj, rg, others);
                    }
                    column(&mut d_gas[i], &mut l_gas[i], gas_constant[i], own);
                    for ((dj, lj), &rg) in d_gas[i + 1..]
                        .iter_mut()
                        .zip(&mut l_gas[i + 1..])
                        .zip(&gas_constant[i + 1..])
                    {
                        column(dj, lj, rg, others);
                    }
                }
                if c + 1 < n {
                    let gd = sc.face_diffusion[(c + 1) * ns + i];
                    let total_next = sc.gas_total[c + 1];
                    let rho_next = view.gas[(c + 1) * ns + i];
                    let y_next = rho_next / total_next;
                    let (f_out, k_out) = (sc.face_flux[c + 1], sc.face_conductance[c + 1]);
                    let y_up = if f_out > 0.0 { y } else { y_next };
                    r += -gd * (y_next - y) + sc.correction[(c + 1) * ns + i] + f_out * y_up;
                    let u = &mut sc.upper[c * mm + row * m..c * mm + (row + 1) * m];
                    let (eps_next, t_next) = (view.porosity[c + 1], view.temperature[c + 1]);
                    // ∂F_out/∂x: +K ε ∂p, −K ε_next ∂p_next.
                    d[row * m] += y_up * k_out * eps * sc.pressure[c] / t_c;
                    u[0] -= y_up * k_out * eps_next * sc.pressure[c + 1] / t_next;
                    // Column terms once per row, as for the inner face.
                    let by_delta = |delta: Real| {
                        (
                            gd * (delta - y) / total,
                            -gd * (delta - y_next) / total_next,
                            if f_out > 0.0 {
                                f_out * (delta - y) / total
                            } else {
                                f_out * (delta - y_next) / total_next
                            },
                        )
                    };
                    let (own, others) = (by_delta(1.0), by_delta(0.0));
                    let advected = y_up * k_out * eps * t_c;
                    let advected_next = y_up * k_out * eps_next * t_next;
                    let column =
                        |dj: &mut Real, uj: &mut Real, rg: Real, terms: (Real, Real, Real)| {
                            let (diffusion, diffusion_next, upwind) = terms;
                            *dj += diffusion + advected * rg;
                            *uj += diffusion_next - advected_next * rg;
                            if f_out > 0.0 {
                                *dj += upwind;
                            } else {
                                *uj += upwind;
                            }
                        };
                    let (d_gas, u_gas) = (&mut d[row * m + 1..row * m + 1 + ns], &mut u[1..1 + ns]);
                    for ((dj, uj), &rg) in d_gas[..i]
                        .iter_mut()
                        .zip(&mut u_gas[..i])
                        .zip(&gas_constant[..i])
                    {
                        column(dj, uj, rg, others);
                    }
                    column(&mut d_gas[i], &mut u_gas[i], gas_constant[i], own);
                    for ((dj, uj), &rg) in d_gas[i + 1..]
                        .iter_mut()
                        .zip(&mut u_gas[i + 1..])
                        .zip(&gas_constant[i + 1..])
                    {
                        column(dj, uj, rg, others);
                    }
                } else {
                    let y_inf = boundary.density[i] / boundary.total_density;
                    let (f_s, k_s) = (sc.face_flux[n], sc.face_conductance[n]);
                    let y_up = if f_s > 0.0 { y } else { y_inf };
                    r += f_s * y_up + film[i] * (y - y_inf) + sc.correction[n * ns + i];
                    d[row * m] += y_up * k_s * eps * sc.pressure[c] / t_c;
                    // Column terms once per row, as for the inner faces.
                    let by_delta = |delta: Real| {
                        (
                            film[i] * (delta - y) / total,
                            if f_s > 0.0 {
                                f_s * (delta - y) / total
                            } else {
                                0.0
                            },
                        )
                    };
                    let (own, others) = (by_delta(1.0), by_delta(0.0));
                    let advected = y_up * k_s * eps * t_c;
                    let column = |dj: &mut Real, rg: Real, (film_term, upwind): (Real, Real)| {
                        *dj += film_term + advected * rg;
                        if f_s > 0.0 {
                            *dj += upwind;
                        }
                    };
                    let d_gas = &mut d[row * m + 1..row * m + 1 + ns];
                    for (dj, &rg) in d_gas[..i].iter_mut().zip(&gas_constant[..i]) {
                        column(dj, rg, others);
                    }
                    column(&mut d_gas[i], gas_constant[i], own);
                    for (dj, &rg) in d_gas[i + 1..].iter_mut().zip(&gas_constant[i + 1..]) {
                        column(dj, rg, others);
                    }
                }
                // Porosity depends on the solids (Eq. 8): ∂(ε ρ_i)/∂ρ_j = −ρ_i/(δ ρ_int,j).
                for (j, phase) in p.solid_phases.iter().enumerate() {
                    d[row * m + 1 + ns + j] -=
                        v * rho / (h * p.porosity_change_factor * phase.intrinsic_density);
                }
                for k in 0..nr {
                    let nu_m = self.nu_gas_mass[k * ns + i];
                    if nu_m != 0.0 {
                        r -= v * nu_m * sc.rates[c * nr + k];
                        let jac = &sc.jacobian[(c * nr + k) * m..(c * nr + k + 1) * m];
                        for (dq, &jq) in d[row * m..(row + 1) * m].iter_mut().zip(jac) {
                            *dq -= v * nu_m * jq;
                        }
                    }
                }
                rhs[row] = -r;
            }
            // Solid phases: consumed or produced by reactions only.
            for j in 0..nq {
                let row = 1 + ns + j;
                let mut r = v * (view.solid[c * nq + j] - sc.old_solid[c * nq + j]) / h;
                d[row * m + row] += v / h;
                for k in 0..nr {
                    let nu_m = self.nu_solid_mass[k * nq + j];
                    if nu_m != 0.0 {
                        r -= v * nu_m * sc.rates[c * nr + k];
                        let jac = &sc.jacobian[(c * nr + k) * m..(c * nr + k + 1) * m];
                        for (dq, &jq) in d[row * m..(row + 1) * m].iter_mut().zip(jac) {
                            *dq -= v * nu_m * jq;
                        }
                    }
                }
                rhs[row] = -r;
            }
        }
    }
}

/// Harmonic mean of two face-neighbour coefficients (exact flux continuity for piecewise-constant
/// properties on equal cells).
#[inline]
pub(crate) fn harmonic(a: Real, b: Real) -> Real {
    if a + b > 0.0 {
        2.0 * a * b / (a + b)
    } else {
        0.0
    }
}
