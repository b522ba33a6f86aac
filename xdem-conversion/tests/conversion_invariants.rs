//! Invariants, checked on random inputs (proptest) and on a constructed shrinking event.

mod common;
use common::*;
use proptest::prelude::*;
use xdem_conversion::*;
use xdem_core::Species;
use xdem_core::species::Element;

const P: f64 = 101_325.0;

fn geometry(g: usize) -> Geometry {
    [Geometry::Plate, Geometry::Cylinder, Geometry::Sphere][g]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Pure conduction: the energy ledger closes, and the implicit step never overshoots the
    /// gas temperature (maximum principle).
    #[test]
    fn conduction_step_closes_energy_and_respects_bounds(
        g in 0usize..3, cells in 1usize..12, radius in 1e-3f64..5e-2, porosity in 0.05f64..0.8,
        t0 in 300.0f64..1500.0, t_gas in 300.0f64..1500.0, alpha in 0.0f64..500.0, dt in 1e-3f64..100.0,
    ) {
        let model = ConversionModel::new(conduction_params(geometry(g), cells), NoReactions).unwrap();
        let mut states = model.new_states();
        model.add_particle(&mut states, &inert_particle(1, radius, t0, porosity)).unwrap();
        let mut sur = Surroundings::quiescent(t_gas, P, &[1.0]);
        sur.heat_transfer_coefficient = alpha;
        let mut out = vec![ParticleOutputs::default()];
        let before = model.heat_content(&states, 0);
        model.step(&mut states, &[sur], dt, &mut out).unwrap();
        let o = out[0];
        let scale = o.heat_stored.abs() + o.heat_through_surface.abs() + 1e-30;
        prop_assert!((o.heat_stored - o.heat_through_surface).abs() <= 1e-9 * scale);
        // With constant ρc_p the stored heat is also the change of heat content.
        let after = model.heat_content(&states, 0);
        prop_assert!((after - before - o.heat_stored).abs() <= 1e-9 * before.abs());
        let (lo, hi) = (t0.min(t_gas), t0.max(t_gas));
        for &t in states.temperature_of(0) {
            prop_assert!(t >= lo - 1e-9 * hi && t <= hi + 1e-9 * hi, "T = {t} outside [{lo}, {hi}]");
        }
    }

    /// Burning: carbon (solid + pore gas) lost equals carbon carried out, solids stay
    /// non-negative, and with δ = 1 the porosity grows by exactly the solid volume consumed
    /// (Eq. 8): ε + Σ ρ_j/ρ_int,j is unchanged in every cell.
    #[test]
    fn burning_step_conserves_carbon_and_pore_volume(
        cells in 2usize..10, radius in 5e-4f64..1e-2, t in 600.0f64..1600.0,
        log_a in -3.0f64..1.0, log_s in 3.0f64..7.0, dt in 1e-3f64..10.0, co2 in 0.0f64..0.2,
    ) {
        let params = ConversionParams { cells, ..ConversionParams::default() };
        let mixture = xdem_core::GasMixture::new(&params.species).unwrap();
        let kinetics = CharKinetics::new(
            &CharKineticsParams {
                oxidation: Some(Arrhenius { pre_exponential: 10f64.powf(log_a), activation_energy: 7.9e4 }),
                steam_gasification: None,
                drying: None,
                ..Default::default()
            },
            &mixture,
            &params.solid_phases,
        ).unwrap();
        let model = ConversionModel::new(params, kinetics).unwrap();
        let mut states = model.new_states();
        let y = [0.233 * (1.0 - co2), 0.767 * (1.0 - co2), 0.0, co2];
        model.add_particle(&mut states, &ParticleInit {
            id: 9, radius, temperature: t, pressure: P, porosity: 0.2,
            solid_density: vec![1050.0], gas_mass_fractions: y.to_vec(), inner_surface: 10f64.powf(log_s),
        }).unwrap();
        let mut sur = Surroundings::quiescent(t, P, &y);
        sur.heat_transfer_coefficient = 50.0;
        sur.mass_transfer = MassTransfer::Sherwood { sherwood: 2.0, stefan_correction: true };
        let carbon = |s: &ParticleStates| model.solid_mass_of(s, 0, 0) + model.gas_element_mass(s, 0, Element::C);
        let c0 = carbon(&states);
        let rho_int = model.params().solid_phases[0].intrinsic_density;
        let invariant: Vec<f64> = (0..cells).map(|c| states.porosity_of(0)[c] + states.solid_density_of(0)[c] / rho_int).collect();
        let mut out = vec![ParticleOutputs::default()];
        model.step(&mut states, &[sur], dt, &mut out).unwrap();
        let carried: f64 = (0..4).map(|i| out[0].species_mass_flow[i] * dt * model.species_element_fraction(i, Element::C)).sum();
        let lost = c0 - carbon(&states);
        prop_assert!((lost - carried).abs() <= 1e-10 * lost.abs().max(1e-6 * c0), "lost {lost} carried {carried}");
        if out[0].radius == radius {
            for (c, before) in invariant.iter().enumerate() {
                let now = states.porosity_of(0)[c] + states.solid_density_of(0)[c] / rho_int;
                prop_assert!((now - before).abs() < 1e-12, "cell {c}: {now} vs {before}");
            }
        }
        prop_assert!(states.solid_density_of(0).iter().all(|&r| r >= 0.0));
    }
}

/// A depleted outer cell is removed: solid mass, sensible heat and gas (kept + released) are
/// conserved, the radius drops by one cell width.
#[test]
fn shrinking_conserves_solid_gas_and_heat() {
    let params = ConversionParams {
        cells: 6,
        species: vec![Species::N2, Species::CO],
        solid_phases: vec![SolidPhase::carbon(), SolidPhase::ash()],
        ..ConversionParams::default()
    };
    let model = ConversionModel::new(params, NoReactions).unwrap();
    let mut states = model.new_states();
    model
        .add_particle(
            &mut states,
            &ParticleInit {
                id: 4,
                radius: 6e-3,
                temperature: 900.0,
                pressure: P,
                // 900/1312.5 + 50/2200 = 0.708 of the volume is solid: porosity below 0.292.
                porosity: 0.29,
                solid_density: vec![900.0, 50.0],
                gas_mass_fractions: vec![0.7, 0.3],
                inner_surface: 1e5,
            },
        )
        .unwrap();
    // Deplete the outer cell by hand and give the cells different temperatures.
    states.solid_density[5 * 2] = 20.0;
    states.solid_density[5 * 2 + 1] = 5.0;
    states.porosity[5] = 0.95;
    for (c, t) in states.temperature.iter_mut().enumerate() {
        *t = 900.0 + 20.0 * c as f64;
    }
    let solid = |s: &ParticleStates| model.solid_mass_of(s, 0, 0) + model.solid_mass_of(s, 0, 1);
    let gas = |s: &ParticleStates| model.gas_mass_of(s, 0, 0) + model.gas_mass_of(s, 0, 1);
    let (m0, g0, h0) = (solid(&states), gas(&states), model.heat_content(&states, 0));
    let sur = Surroundings::quiescent(900.0, P, &[0.7, 0.3]);
    let mut out = vec![ParticleOutputs::default()];
    let dt = 1e-9; // practically no transport: isolate the shrinking step
    model.step(&mut states, &[sur], dt, &mut out).unwrap();
    assert!(
        (out[0].radius - 5e-3).abs() < 1e-15,
        "radius {}",
        out[0].radius
    );
    assert!((solid(&states) - m0).abs() < 1e-13 * m0);
    let released: f64 = out[0].species_mass_flow[..2].iter().sum::<f64>() * dt;
    assert!(
        (gas(&states) + released - g0).abs() < 1e-12 * g0,
        "gas {} + {released} vs {g0}",
        gas(&states)
    );
    let h1 = model.heat_content(&states, 0);
    assert!(
        (h1 - h0 - out[0].heat_stored).abs() < 1e-9 * h0,
        "heat {h1} vs {h0}"
    );
    assert!(out[0].equivalent_radius <= out[0].radius);
}

/// Eq. 9: the inner surface follows the surface-carrying phase, S = S₀ ρ_C/ρ_C,0. A rate
/// proportional to S (carbon converting into a denser solid phase of the same molar mass)
/// then decays carbon exponentially, and backward Euler gives exactly ρ_C,0 (1 + λΔt)^−N with
/// λ = M_C k S₀/ρ_C,0. Eq. 8 moves the porosity by the solid volume change.
#[test]
fn inner_surface_follows_the_carbon_and_porosity_the_solid_volume() {
    struct SurfaceConversion {
        reactions: Vec<Reaction>,
        k: f64,
    }
    impl ReactionKinetics for SurfaceConversion {
        fn reactions(&self) -> &[Reaction] {
            &self.reactions
        }
        fn rates(&self, state: &LocalState<'_>, rates: &mut [f64]) {
            rates[0] = self.k * state.inner_surface;
        }
    }
    let carbon = SolidPhase::carbon();
    let graphitised = SolidPhase {
        name: "dense carbon".into(),
        intrinsic_density: 2200.0,
        ..SolidPhase::carbon()
    };
    let params = ConversionParams {
        cells: 3,
        species: vec![Species::N2],
        solid_phases: vec![carbon.clone(), graphitised.clone()],
        ..ConversionParams::default()
    };
    let kinetics = SurfaceConversion {
        reactions: vec![Reaction {
            name: "C -> C(dense)".into(),
            gas: vec![],
            solid: vec![(0, -1.0), (1, 1.0)],
        }],
        k: 1e-3,
    };
    let model = ConversionModel::new(params, kinetics).unwrap();
    let mut states = model.new_states();
    let (rho0, s0) = (800.0, 2e5);
    model
        .add_particle(
            &mut states,
            &ParticleInit {
                id: 1,
                radius: 2e-3,
                temperature: 800.0,
                pressure: P,
                porosity: 0.3,
                solid_density: vec![rho0, 0.0],
                gas_mass_fractions: vec![1.0],
                inner_surface: s0,
            },
        )
        .unwrap();
    let sur = Surroundings::quiescent(800.0, P, &[1.0]);
    let mut out = vec![ParticleOutputs::default()];
    let (dt, steps) = (0.5, 20);
    for _ in 0..steps {
        model.step(&mut states, &[sur], dt, &mut out).unwrap();
    }
    let lambda = carbon.molar_mass * 1e-3 * s0 / rho0;
    let expected = rho0 * (1.0 + lambda * dt).powi(-steps);
    let solid = states.solid_density_of(0);
    for c in 0..3 {
        let rho_c = solid[c * 2];
        assert!(
            (rho_c / expected - 1.0).abs() < 1e-9,
            "cell {c}: {rho_c} vs {expected}"
        );
        let eps = 0.3 + (rho0 - rho_c) / carbon.intrinsic_density
            - solid[c * 2 + 1] / graphitised.intrinsic_density;
        assert!(
            (states.porosity_of(0)[c] - eps).abs() < 1e-12,
            "porosity {}",
            states.porosity_of(0)[c]
        );
    }
}
