//! Boundary conditions on patches, in OpenFOAM's coefficient form.
//!
//! Every condition is expressed per face as `φ_f = vic ⊙ φ_P + vbc` (value) and
//! `(∂φ/∂n)_f = gic ⊙ φ_P + gbc` (surface-normal gradient), with `⊙` component-wise, so the
//! implicit operators put `vic`, `gic` on the diagonal and `vbc`, `gbc` in the source.

use crate::value::FieldValue;
use xdem_core::{Real, Vec3};

/// A boundary condition of one patch of a field of `T`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum BoundaryCondition<T> {
    /// Uniform fixed value (Dirichlet).
    FixedValue(T),
    /// Fixed value per face of the patch (a profile).
    FixedValues(Vec<T>),
    /// Zero normal gradient (Neumann, extrapolation from the cell).
    ZeroGradient,
    /// Fixed normal gradient (units of the field per metre), outward normal.
    FixedGradient(T),
    /// Fixed value where the flux enters the domain, zero gradient where it leaves
    /// (OpenFOAM's `inletOutlet`).
    InletOutlet {
        /// The value imposed on inflow faces.
        inlet_value: T,
    },
    /// Stationary wall: zero value (velocity).
    NoSlip,
    /// Wall moving tangentially with the given velocity (value) — the cavity lid.
    MovingWall(T),
    /// Symmetry plane: vectors lose their normal component, scalars have zero gradient.
    Symmetry,
    /// Front and back of a 2-D case: the patch does not take part (must be on `empty` patches).
    Empty,
    /// Periodic coupling to the partner patch (must be on `cyclic` patches).
    Cyclic,
    /// Processor face of a decomposed mesh (OpenFOAM's `processor`): a coupled face whose
    /// neighbour cell lives on another rank. The face value is the linear interpolate
    /// `w φ_P + w_N φ_N`. The serial operators give it no coefficients: the coupling is added
    /// by [`crate::parallel::assembly`].
    Processor {
        /// The neighbour cell's value per face (OpenFOAM's `patchNeighbourField`, filled by
        /// the halo exchange).
        neighbour: Vec<T>,
        /// The neighbour cell's interpolation weight per face (`1 − w` as the global mesh
        /// computes it).
        weights: Vec<Real>,
    },
}

impl<T: FieldValue> BoundaryCondition<T> {
    /// Name of the condition as an OpenFOAM user knows it.
    pub fn keyword(&self) -> &'static str {
        match self {
            BoundaryCondition::FixedValue(_) | BoundaryCondition::FixedValues(_) => "fixedValue",
            BoundaryCondition::ZeroGradient => "zeroGradient",
            BoundaryCondition::FixedGradient(_) => "fixedGradient",
            BoundaryCondition::InletOutlet { .. } => "inletOutlet",
            BoundaryCondition::NoSlip => "noSlip",
            BoundaryCondition::MovingWall(_) => "movingWallVelocity",
            BoundaryCondition::Symmetry => "symmetry",
            BoundaryCondition::Empty => "empty",
            BoundaryCondition::Cyclic => "cyclic",
            BoundaryCondition::Processor { .. } => "processor",
        }
    }

    /// Whether the value on the face is imposed (Dirichlet-type on this face).
    pub fn fixes_value(&self, face_flux: Real) -> bool {
        match self {
            BoundaryCondition::FixedValue(_)
            | BoundaryCondition::FixedValues(_)
            | BoundaryCondition::NoSlip
            | BoundaryCondition::MovingWall(_) => true,
            BoundaryCondition::InletOutlet { .. } => face_flux < 0.0,
            _ => false,
        }
    }

    /// The imposed value at local face `i` if any.
    fn imposed(&self, i: usize, face_flux: Real) -> Option<T> {
        match self {
            BoundaryCondition::FixedValue(v) | BoundaryCondition::MovingWall(v) => Some(*v),
            BoundaryCondition::FixedValues(v) => Some(v[i]),
            BoundaryCondition::NoSlip => Some(T::zero()),
            BoundaryCondition::InletOutlet { inlet_value } if face_flux < 0.0 => Some(*inlet_value),
            _ => None,
        }
    }

    /// Coefficients `(vic, vbc, gic, gbc)` at local face `i` of a non-coupled patch.
    ///
    /// `cell_value` is the current owner-cell value (used by conditions whose explicit part
    /// depends on it, like symmetry), `face_flux` the face flux (sign decides inlet/outlet),
    /// `delta` = 1/(n·d) (1/m) and `normal` the unit outward normal.
    pub fn coefficients(
        &self,
        i: usize,
        cell_value: T,
        face_flux: Real,
        delta: Real,
        normal: &Vec3,
    ) -> (T, T, T, T) {
        let one = T::splat(1.0);
        if let Some(v) = self.imposed(i, face_flux) {
            return (T::zero(), v, T::splat(-delta), v * delta);
        }
        match self {
            BoundaryCondition::FixedGradient(g) => (one, *g * (1.0 / delta), T::zero(), *g),
            BoundaryCondition::Symmetry => {
                let nn = T::normal_diagonal(normal);
                let vic = one - nn;
                let face = cell_value.tangential(normal);
                let vbc = face - vic.cmul(cell_value);
                let gic = nn * (-delta);
                let gbc = (face - cell_value) * delta - gic.cmul(cell_value);
                (vic, vbc, gic, gbc)
            }
            BoundaryCondition::Empty | BoundaryCondition::Processor { .. } => {
                (T::zero(), T::zero(), T::zero(), T::zero())
            }
            _ => (one, T::zero(), T::zero(), T::zero()),
        }
    }

    /// Face value at local face `i` of a non-coupled patch.
    pub fn face_value(
        &self,
        i: usize,
        cell_value: T,
        face_flux: Real,
        delta: Real,
        normal: &Vec3,
    ) -> T {
        let (vic, vbc, _, _) = self.coefficients(i, cell_value, face_flux, delta, normal);
        match self {
            BoundaryCondition::Empty => cell_value,
            _ => vic.cmul(cell_value) + vbc,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn symmetry_removes_normal_component() {
        let bc = BoundaryCondition::<Vec3>::Symmetry;
        let n = Vec3::new(0.0, 1.0, 0.0);
        let u = Vec3::new(1.0, 2.0, 3.0);
        let face = bc.face_value(0, u, 0.0, 10.0, &n);
        assert_relative_eq!(face, Vec3::new(1.0, 0.0, 3.0));
        let (_, _, gic, gbc) = bc.coefficients(0, u, 0.0, 10.0, &n);
        assert_relative_eq!(gic.cmul(u) + gbc, Vec3::new(0.0, -20.0, 0.0));
    }

    #[test]
    fn inlet_outlet_switches_on_flux_sign() {
        let bc = BoundaryCondition::InletOutlet { inlet_value: 5.0 };
        assert_relative_eq!(bc.face_value(0, 1.0, -1.0, 2.0, &Vec3::x()), 5.0);
        assert_relative_eq!(bc.face_value(0, 1.0, 1.0, 2.0, &Vec3::x()), 1.0);
    }
}
