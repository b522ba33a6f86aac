//! Per-pair contact parameters built from [`SolidMaterial`]s.

use crate::error::DemError;
use xdem_core::{CoreError, Real, SolidMaterial, validate};

/// Which material of a [`MaterialTable`] a particle or a wall is made of: its position in the
/// table, as given to [`MaterialTable::new`]. The default is the first material.
///
/// Saved as the bare index (`serde(transparent)`), so checkpoints keep their bytes.
#[derive(
    Debug,
    Clone,
    Copy,
    Default,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(transparent)]
pub struct MaterialId(u32);

impl MaterialId {
    /// The material at position `index` of the table.
    #[inline]
    pub const fn new(index: u32) -> Self {
        Self(index)
    }

    /// Position in the table.
    #[inline]
    pub const fn index(self) -> usize {
        self.0 as usize
    }

    /// Position in the table, as stored.
    #[inline]
    pub const fn get(self) -> u32 {
        self.0
    }
}

impl std::fmt::Display for MaterialId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// Parameters of the contact between two materials (validation-data §6c).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairParameters {
    /// Effective Young's modulus Y*, Pa: 1/Y* = (1−ν₁²)/E₁ + (1−ν₂²)/E₂.
    pub effective_youngs_modulus: Real,
    /// Effective shear modulus G*, Pa: 1/G* = 2(2−ν₁)(1+ν₁)/E₁ + 2(2−ν₂)(1+ν₂)/E₂.
    pub effective_shear_modulus: Real,
    /// Coulomb friction coefficient μ.
    pub friction: Real,
    /// Rolling-friction coefficient μ_r (dimensionless; torque limit μ_r R* |F_n|).
    pub rolling_friction: Real,
    /// Normal coefficient of restitution e ∈ (0, 1].
    pub restitution: Real,
    /// Damping ratio β = ln e / √(ln²e + π²) ≤ 0 (LIGGGHTS `createBetaEff`).
    pub beta: Real,
    /// √Y*, Pa^½ (precomputed for the Hertz–Mindlin damping).
    pub sqrt_effective_youngs_modulus: Real,
    /// √G*, Pa^½ (precomputed for the Hertz–Mindlin damping).
    pub sqrt_effective_shear_modulus: Real,
}

impl PairParameters {
    /// Parameters for a contact between materials `a` and `b`. Friction, rolling friction and
    /// restitution of unlike materials are the arithmetic means (override with
    /// [`MaterialTable::set_pair`]).
    pub fn from_materials(a: &SolidMaterial, b: &SolidMaterial) -> Self {
        let inv_y = (1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus
            + (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus;
        let shear = |m: &SolidMaterial| {
            2.0 * (2.0 - m.poisson_ratio) * (1.0 + m.poisson_ratio) / m.youngs_modulus
        };
        let restitution = 0.5 * (a.restitution + b.restitution);
        let effective_youngs_modulus = 1.0 / inv_y;
        let effective_shear_modulus = 1.0 / (shear(a) + shear(b));
        Self {
            effective_youngs_modulus,
            effective_shear_modulus,
            sqrt_effective_youngs_modulus: effective_youngs_modulus.sqrt(),
            sqrt_effective_shear_modulus: effective_shear_modulus.sqrt(),
            friction: 0.5 * (a.friction + b.friction),
            rolling_friction: 0.5 * (a.rolling_friction + b.rolling_friction),
            restitution,
            beta: beta_from_restitution(restitution),
        }
    }

    /// Checks the ranges (moduli > 0, μ, μ_r ≥ 0, e ∈ (0, 1]) and that the derived fields
    /// (`beta`, the square roots) match.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<(), CoreError> {
        validate::positive("effective_youngs_modulus", self.effective_youngs_modulus)?;
        validate::positive("effective_shear_modulus", self.effective_shear_modulus)?;
        validate::non_negative("friction", self.friction)?;
        validate::non_negative("rolling_friction", self.rolling_friction)?;
        validate::left_open_interval("restitution", self.restitution, 0.0, 1.0)?;
        let expected = beta_from_restitution(self.restitution);
        if (self.beta - expected).abs() > 1e-12 {
            return Err(CoreError::invalid(
                "beta",
                self.beta,
                format!(
                    "ln e/sqrt(ln^2 e + pi^2) = {expected} for e = {}",
                    self.restitution
                ),
            ));
        }
        for (name, root, value) in [
            (
                "sqrt_effective_youngs_modulus",
                self.sqrt_effective_youngs_modulus,
                self.effective_youngs_modulus,
            ),
            (
                "sqrt_effective_shear_modulus",
                self.sqrt_effective_shear_modulus,
                self.effective_shear_modulus,
            ),
        ] {
            if (root * root - value).abs() > 1e-12 * value {
                return Err(CoreError::invalid(name, root, format!("sqrt({value})")));
            }
        }
        Ok(())
    }

    /// Sets the moduli and their square roots.
    pub fn with_moduli(
        mut self,
        effective_youngs_modulus: Real,
        effective_shear_modulus: Real,
    ) -> Self {
        self.effective_youngs_modulus = effective_youngs_modulus;
        self.effective_shear_modulus = effective_shear_modulus;
        self.sqrt_effective_youngs_modulus = effective_youngs_modulus.sqrt();
        self.sqrt_effective_shear_modulus = effective_shear_modulus.sqrt();
        self
    }

    /// Sets the restitution and the matching β.
    pub fn with_restitution(mut self, restitution: Real) -> Self {
        self.restitution = restitution;
        self.beta = beta_from_restitution(restitution);
        self
    }
}

/// β = ln e / √(ln²e + π²) (validation-data §6c, LIGGGHTS `createBetaEff`); 0 for e = 1.
pub fn beta_from_restitution(restitution: Real) -> Real {
    let ln_e = restitution.ln();
    ln_e / (ln_e * ln_e + std::f64::consts::PI.powi(2)).sqrt()
}

/// The materials of a simulation and the parameters of every pair of them, looked up by the
/// [`MaterialId`]s stored in [`crate::ParticleSet::material_ids`] and [`crate::Wall::material`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MaterialTable {
    materials: Vec<SolidMaterial>,
    pairs: Vec<PairParameters>,
}

impl MaterialTable {
    /// Validates each material and builds all pair parameters.
    ///
    /// # Errors
    /// [`DemError::Core`] naming the first bad property.
    pub fn new(materials: Vec<SolidMaterial>) -> Result<Self, DemError> {
        for m in &materials {
            m.validate()?;
        }
        let n = materials.len();
        let mut pairs = Vec::with_capacity(n * n);
        for a in &materials {
            for b in &materials {
                pairs.push(PairParameters::from_materials(a, b));
            }
        }
        Ok(Self { materials, pairs })
    }

    /// A table with a single material.
    ///
    /// # Errors
    /// As [`MaterialTable::new`].
    pub fn single(material: SolidMaterial) -> Result<Self, DemError> {
        Self::new(vec![material])
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.materials.len()
    }

    /// Whether the table is empty.
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }

    /// The materials.
    pub fn materials(&self) -> &[SolidMaterial] {
        &self.materials
    }

    /// Parameters of the pair (a, b). Panics if an id is past the table; the pipeline checks
    /// ids with [`MaterialTable::check_id`] first.
    #[inline]
    pub fn pair(&self, a: MaterialId, b: MaterialId) -> &PairParameters {
        &self.pairs[a.index() * self.materials.len() + b.index()]
    }

    /// Overrides the parameters of the pair (a, b) and (b, a).
    ///
    /// # Errors
    /// [`DemError::UnknownMaterial`] for an id past the table, [`DemError::Core`] for bad
    /// values.
    pub fn set_pair(
        &mut self,
        a: MaterialId,
        b: MaterialId,
        params: PairParameters,
    ) -> Result<(), DemError> {
        self.check_id(a)?;
        self.check_id(b)?;
        params.validate()?;
        let n = self.materials.len();
        let (a, b) = (a.index(), b.index());
        self.pairs[a * n + b] = params;
        self.pairs[b * n + a] = params;
        Ok(())
    }

    /// The material `id` names.
    ///
    /// # Errors
    /// [`DemError::UnknownMaterial`] for an id past the table.
    pub fn material(&self, id: MaterialId) -> Result<&SolidMaterial, DemError> {
        self.check_id(id)?;
        Ok(&self.materials[id.index()])
    }

    /// `Ok` if `id` names a material of the table.
    ///
    /// # Errors
    /// [`DemError::UnknownMaterial`].
    pub fn check_id(&self, id: MaterialId) -> Result<(), DemError> {
        let index = id.index();
        if index < self.materials.len() {
            Ok(())
        } else {
            Err(DemError::UnknownMaterial {
                index,
                count: self.materials.len(),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn single_material_effective_moduli() {
        // validation-data §6c: Y* = E/(2(1−ν²)), G* = E/(4(2−ν)(1+ν)).
        let mut m = SolidMaterial::coke_table1();
        m.youngs_modulus = 5e7;
        m.poisson_ratio = 0.3;
        let p = PairParameters::from_materials(&m, &m);
        assert_relative_eq!(
            p.effective_youngs_modulus,
            5e7 / (2.0 * 0.91),
            max_relative = 1e-14
        );
        assert_relative_eq!(
            p.effective_shear_modulus,
            5e7 / (4.0 * 1.7 * 1.3),
            max_relative = 1e-14
        );
        assert_relative_eq!(beta_from_restitution(1.0), 0.0);
        // ζ of §6a equals −β: e = 0.5 → ζ = 0.215454.
        assert_relative_eq!(-beta_from_restitution(0.5), 0.215454, epsilon = 1e-6);
    }

    #[test]
    fn bad_restitution_is_named() {
        let mut m = SolidMaterial::coke_table1();
        m.restitution = 1.5;
        assert!(matches!(
            MaterialTable::single(m),
            Err(DemError::Core(CoreError::InvalidParameter { ref name, .. })) if name == "restitution"
        ));
        let table = MaterialTable::single(SolidMaterial::coke_table1()).unwrap();
        assert!(matches!(
            table.check_id(MaterialId::new(3)),
            Err(DemError::UnknownMaterial { index: 3, count: 1 })
        ));
    }
}
