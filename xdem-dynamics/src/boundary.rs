//! Periodic and rotational cyclic boundaries, and the image transforms that implement them.
//!
//! A particle interacts with the *images* of its neighbours across a boundary. An image is the
//! rigid transform x ↦ R x + t where R is a rotation about the z axis by a multiple of the
//! cyclic sector angle and t a sum of periodic lengths. The pipeline wraps particles back into
//! the primary domain at neighbour-list rebuilds (rotating velocity, angular velocity and
//! orientation as well) and finds contacts across the seams through ghost images.

use crate::error::DemError;
use xdem_core::{Mat3, Real, UnitQuat, Vec3};

/// A rotational cyclic sector around the z axis: the domain is 0 ≤ φ ≤ `angle`
/// (φ = atan2(y, x)); a particle leaving through φ = 0 re-enters through φ = `angle` and vice
/// versa, rotated about z.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CyclicSector {
    /// Sector opening angle, rad, in (0, π] (π/2 for the paper's quarter cylinder).
    pub angle: Real,
}

/// Boundary conditions other than walls.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Boundaries {
    /// Translational periodicity per axis x, y, z: `Some((lo, hi))` wraps [lo, hi), m.
    pub periodic: [Option<(Real, Real)>; 3],
    /// Rotational cyclic sector around z (combinable with periodicity in z only).
    pub cyclic: Option<CyclicSector>,
}

impl Boundaries {
    /// Checks ranges and combinations.
    ///
    /// # Errors
    /// [`DemError::InvalidBoundary`] describing the problem.
    pub fn validate(&self) -> Result<(), DemError> {
        for (axis, p) in self.periodic.iter().enumerate() {
            if let Some((lo, hi)) = p
                && !(lo.is_finite() && hi.is_finite() && hi > lo)
            {
                return Err(DemError::InvalidBoundary(format!(
                    "periodic axis {axis}: need finite lo < hi, got [{lo}, {hi})"
                )));
            }
        }
        if let Some(sector) = self.cyclic {
            if !(sector.angle > 0.0 && sector.angle <= std::f64::consts::PI) {
                return Err(DemError::InvalidBoundary(format!(
                    "cyclic sector angle {} rad: expected a value in (0, pi]",
                    sector.angle
                )));
            }
            if self.periodic[0].is_some() || self.periodic[1].is_some() {
                return Err(DemError::InvalidBoundary(
                    "a cyclic sector around z combines with periodicity in z only".into(),
                ));
            }
        }
        Ok(())
    }

    /// Whether any boundary creates images.
    pub fn has_images(&self) -> bool {
        self.cyclic.is_some() || self.periodic.iter().any(Option::is_some)
    }
}

/// One image transform x ↦ R x + t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageTransform {
    /// Rotation about z (identity for translational images).
    pub rotation: Mat3,
    /// The same rotation as a quaternion (for orientations).
    pub rotation_quat: UnitQuat,
    /// Translation, m.
    pub translation: Vec3,
    /// Whether `rotation` is not the identity.
    pub rotates: bool,
}

/// Code of the identity image.
pub const IDENTITY_IMAGE: u16 = 0;

/// Components (rotation steps, shifts along x, y, z), each in {−1, 0, 1}.
type ImageSteps = [i8; 4];

fn encode(steps: ImageSteps) -> u16 {
    steps
        .iter()
        .fold(0u16, |code, &s| code * 3 + ((s + 3) % 3) as u16)
}

fn decode(code: u16) -> ImageSteps {
    let mut out = [0i8; 4];
    let mut c = code;
    for k in (0..4).rev() {
        out[k] = match c % 3 {
            0 => 0,
            1 => 1,
            _ => -1,
        };
        c /= 3;
    }
    out
}

/// All image transforms a boundary setup can produce, indexed by a small code
/// ([`IDENTITY_IMAGE`] = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct ImageTable {
    transforms: Vec<ImageTransform>,
    boundaries: Boundaries,
}

impl ImageTable {
    /// Builds the table for `boundaries`.
    ///
    /// # Errors
    /// [`DemError::InvalidBoundary`] as [`Boundaries::validate`].
    pub fn new(boundaries: Boundaries) -> Result<Self, DemError> {
        boundaries.validate()?;
        let angle = boundaries.cyclic.map_or(0.0, |c| c.angle);
        let transforms = (0..81u16)
            .map(|code| {
                let s = decode(code);
                let rotation_quat =
                    UnitQuat::from_axis_angle(&Vec3::z_axis(), angle * Real::from(s[0]));
                let mut translation = Vec3::zeros();
                for axis in 0..3 {
                    if let Some((lo, hi)) = boundaries.periodic[axis] {
                        translation[axis] = (hi - lo) * Real::from(s[axis + 1]);
                    }
                }
                ImageTransform {
                    rotation: rotation_quat.to_rotation_matrix().into_inner(),
                    rotation_quat,
                    translation,
                    rotates: s[0] != 0,
                }
            })
            .collect();
        Ok(Self {
            transforms,
            boundaries,
        })
    }

    /// The boundaries the table was built for.
    pub fn boundaries(&self) -> &Boundaries {
        &self.boundaries
    }

    /// The transform with code `code`.
    #[inline]
    pub fn get(&self, code: u16) -> &ImageTransform {
        &self.transforms[code as usize]
    }

    /// Applies image `code` to a point.
    #[inline]
    pub fn apply_point(&self, code: u16, x: &Vec3) -> Vec3 {
        let t = self.get(code);
        if t.rotates {
            t.rotation * x + t.translation
        } else {
            x + t.translation
        }
    }

    /// Code of the image that brings `x` back into the primary domain (identity if inside).
    pub fn wrap_code(&self, x: &Vec3) -> u16 {
        let mut steps: ImageSteps = [0; 4];
        if let Some(sector) = self.boundaries.cyclic {
            let phi = x.y.atan2(x.x);
            if phi < 0.0 {
                steps[0] = 1;
            } else if phi > sector.angle {
                steps[0] = -1;
            }
        }
        for axis in 0..3 {
            if let Some((lo, hi)) = self.boundaries.periodic[axis] {
                if x[axis] < lo {
                    steps[axis + 1] = 1;
                } else if x[axis] >= hi {
                    steps[axis + 1] = -1;
                }
            }
        }
        encode(steps)
    }

    /// Codes of the ghost images of a particle at `x` that lie within `cutoff` of the primary
    /// domain (identity excluded), appended to `out`.
    pub fn ghost_codes(&self, x: &Vec3, cutoff: Real, out: &mut Vec<u16>) {
        let start = out.len();
        out.push(IDENTITY_IMAGE);
        if let Some(sector) = self.boundaries.cyclic {
            let (s, c) = sector.angle.sin_cos();
            // Near the seam φ = 0: the image rotated by +angle lies just beyond φ = angle.
            if x.y < cutoff && x.x > -cutoff {
                out.push(encode([1, 0, 0, 0]));
            }
            // Near the seam φ = angle.
            if x.x * s - x.y * c < cutoff && x.x * c + x.y * s > -cutoff {
                out.push(encode([-1, 0, 0, 0]));
            }
        }
        for axis in 0..3 {
            let Some((lo, hi)) = self.boundaries.periodic[axis] else {
                continue;
            };
            let existing = out.len();
            for k in start..existing {
                let code = out[k];
                let y = self.apply_point(code, x);
                let mut steps = decode(code);
                if y[axis] < lo + cutoff {
                    steps[axis + 1] = 1;
                    out.push(encode(steps));
                }
                if y[axis] >= hi - cutoff {
                    steps[axis + 1] = -1;
                    out.push(encode(steps));
                }
            }
        }
        out.remove(start);
    }

    /// Shortest period of the setup (periodic length, or the chord across the sector is not
    /// bounded), m; used to refuse domains smaller than two cut-offs.
    pub fn shortest_period(&self) -> Option<Real> {
        self.boundaries
            .periodic
            .iter()
            .flatten()
            .map(|(lo, hi)| hi - lo)
            .min_by(|a, b| a.total_cmp(b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn codes_round_trip_and_identity_is_zero() {
        assert_eq!(encode([0, 0, 0, 0]), IDENTITY_IMAGE);
        for code in 0..81 {
            assert_eq!(encode(decode(code)), code);
        }
    }

    #[test]
    fn periodic_wrap_and_ghosts() {
        let table = ImageTable::new(Boundaries {
            periodic: [Some((0.0, 1.0)), Some((0.0, 1.0)), None],
            cyclic: None,
        })
        .unwrap();
        let x = Vec3::new(1.05, 0.5, 0.0);
        assert_relative_eq!(
            table.apply_point(table.wrap_code(&x), &x),
            Vec3::new(0.05, 0.5, 0.0),
            epsilon = 1e-15
        );
        let mut ghosts = Vec::new();
        table.ghost_codes(&Vec3::new(0.05, 0.95, 0.0), 0.1, &mut ghosts);
        // x-image, y-image and the corner image.
        assert_eq!(ghosts.len(), 3);
        let images: Vec<Vec3> = ghosts
            .iter()
            .map(|&c| table.apply_point(c, &Vec3::new(0.05, 0.95, 0.0)))
            .collect();
        assert!(
            images
                .iter()
                .any(|p| (p - Vec3::new(1.05, -0.05, 0.0)).norm() < 1e-12)
        );
    }

    #[test]
    fn cyclic_wrap_rotates_into_sector() {
        let table = ImageTable::new(Boundaries {
            periodic: [None; 3],
            cyclic: Some(CyclicSector {
                angle: std::f64::consts::FRAC_PI_2,
            }),
        })
        .unwrap();
        let x = Vec3::new(1.0, -0.01, 0.3);
        let y = table.apply_point(table.wrap_code(&x), &x);
        assert_relative_eq!(y, Vec3::new(0.01, 1.0, 0.3), epsilon = 1e-12);
        let mut ghosts = Vec::new();
        table.ghost_codes(&Vec3::new(1.0, 0.01, 0.0), 0.05, &mut ghosts);
        assert_eq!(ghosts.len(), 1);
        assert_relative_eq!(
            table.apply_point(ghosts[0], &Vec3::new(1.0, 0.01, 0.0)),
            Vec3::new(-0.01, 1.0, 0.0),
            epsilon = 1e-12
        );
        assert!(
            ImageTable::new(Boundaries {
                periodic: [Some((0.0, 1.0)), None, None],
                cyclic: Some(CyclicSector { angle: 1.0 }),
            })
            .is_err()
        );
    }
}
