//! The geometry of a 6-6 synergistic motion base: six upper joints `D_i` (cab frame), six
//! lower joints `F_i` (base-fixed frame), the actuator length range and the neutral point
//! (seed Appendix A, fig. 7; the joint values are not in the seed: see [`Geometry::langley`]).
//!
//! Frames: the cab origin ("centroid") is the centre of the upper joint plane; the fixed
//! frame's origin is where the centroid sits at the neutral point, so the zero pose *is* the
//! neutral point and `F_i` lie `hz` below it (z down).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::kinematics;
use crate::pose::Pose;

/// Smallest distance between two joints of the same plane, m, below which they are
/// "coincident".
pub const MIN_JOINT_SPACING_M: f64 = 1e-3;

/// Largest acceptable condition number of the Jacobian at the neutral point; above it the
/// geometry is degenerate (e.g. all legs parallel, or joints collinear).
pub const MAX_NEUTRAL_CONDITION: f64 = 1e6;

/// Why a geometry is rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    #[error("{what} is not finite")]
    NotFinite { what: &'static str },
    #[error("actuator length range is empty or negative: l_min = {l_min} m, l_max = {l_max} m")]
    BadStroke { l_min: f64, l_max: f64 },
    #[error("{plane} joints {a} and {b} coincide (closer than {MIN_JOINT_SPACING_M} m)")]
    CoincidentJoints {
        plane: &'static str,
        a: usize,
        b: usize,
    },
    #[error(
        "neutral extension {z_neut} m is outside the stroke [0, {stroke}] m \
         (actuator length at neutral must lie in [l_min, l_max])"
    )]
    NeutralOutsideStroke { z_neut: f64, stroke: f64 },
    #[error(
        "leg {leg} cannot reach the neutral length {length} m: its joints are {span} m apart \
         horizontally"
    )]
    NeutralUnreachable { leg: usize, length: f64, span: f64 },
    #[error("joint-plane gap {gap} m must be positive")]
    BadGap { gap: f64 },
    #[error("leg {leg} is {length} m long at the neutral point, outside [{l_min}, {l_max}] m")]
    NeutralLegOutOfRange {
        leg: usize,
        length: f64,
        l_min: f64,
        l_max: f64,
    },
    #[error("degenerate legs: the Jacobian at the neutral point is singular (condition {condition:.3e})")]
    Degenerate { condition: f64 },
}

/// How the neutral point is given.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Neutral {
    /// The seed's `z_neut`: actuator extension beyond `l_min` at the zero pose, m.
    Extension(f64),
    /// Vertical gap from the upper joint plane down to the lower joint plane at the zero
    /// pose, m.
    JointPlaneGap(f64),
}

/// Symmetric 6-6 base: three pairs of upper joints centred on 0°, 120°, 240° and three pairs
/// of lower joints centred on 60°, 180°, 300° (azimuth from +x towards +y). The upper joint at
/// `120°k − α_u` is joined to the lower joint at `120°k − 60° + α_l`, the one at `120°k + α_u`
/// to the one at `120°k + 60° − α_l`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SymmetricParams {
    /// Upper joint circle radius, m.
    pub r_upper_m: f64,
    /// Lower joint circle radius, m.
    pub r_lower_m: f64,
    /// Half the angle between the two joints of an upper pair, rad.
    pub upper_half_angle_rad: f64,
    /// Half the angle between the two joints of a lower pair, rad.
    pub lower_half_angle_rad: f64,
    /// Shortest actuator length, m.
    pub l_min_m: f64,
    /// Longest actuator length, m.
    pub l_max_m: f64,
}

/// A validated base geometry. Construct with [`Geometry::new`], [`Geometry::symmetric`] or
/// [`Geometry::langley`].
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    upper: [Vector3<f64>; 6],
    lower: [Vector3<f64>; 6],
    /// `upper` and `lower` by coordinate (`[x₁…x₆], [y₁…y₆], [z₁…z₆]`), so eq. (A1) runs
    /// over the six legs in SIMD lanes.
    upper_columns: [[f64; 6]; 3],
    lower_columns: [[f64; 6]; 3],
    l_min: f64,
    l_max: f64,
    z_neut: f64,
    gap: f64,
}

/// Six points by coordinate.
fn columns(points: &[Vector3<f64>; 6]) -> [[f64; 6]; 3] {
    std::array::from_fn(|axis| std::array::from_fn(|i| points[i][axis]))
}

impl Geometry {
    /// A geometry from explicit joints.
    ///
    /// `upper`: `D_i` in the cab frame, m. `floor`: lower joints in a floor frame whose z is
    /// measured (down positive) from the lower joint plane, m. The neutral point fixes the
    /// height of the cab above the floor: for [`Neutral::Extension`] the gap is chosen so the
    /// mean over the legs of the per-leg height giving `l_min + z_neut` is used (for a
    /// symmetric base all legs are then exactly `l_min + z_neut` long).
    pub fn new(
        upper: [[f64; 3]; 6],
        floor: [[f64; 3]; 6],
        l_min: f64,
        l_max: f64,
        neutral: Neutral,
    ) -> Result<Geometry, GeometryError> {
        let all_finite = upper
            .iter()
            .chain(floor.iter())
            .flatten()
            .all(|v| v.is_finite());
        if !all_finite {
            return Err(GeometryError::NotFinite {
                what: "a joint coordinate",
            });
        }
        if !(l_min.is_finite() && l_max.is_finite()) {
            return Err(GeometryError::NotFinite {
                what: "the actuator length range",
            });
        }
        if !(l_min > 0.0 && l_max > l_min) {
            return Err(GeometryError::BadStroke { l_min, l_max });
        }
        let upper = upper.map(Vector3::from);
        let floor = floor.map(Vector3::from);
        check_spacing("upper", &upper)?;
        check_spacing("lower", &floor)?;

        let stroke = l_max - l_min;
        let gap = match neutral {
            Neutral::Extension(z_neut) => {
                if !z_neut.is_finite() {
                    return Err(GeometryError::NotFinite {
                        what: "the neutral extension",
                    });
                }
                if !(0.0..=stroke).contains(&z_neut) {
                    return Err(GeometryError::NeutralOutsideStroke { z_neut, stroke });
                }
                let length = l_min + z_neut;
                let mut sum = 0.0;
                for (i, (d, f)) in upper.iter().zip(floor.iter()).enumerate() {
                    let span = ((d.x - f.x).powi(2) + (d.y - f.y).powi(2)).sqrt();
                    if span >= length {
                        return Err(GeometryError::NeutralUnreachable {
                            leg: i + 1,
                            length,
                            span,
                        });
                    }
                    // Leg i at the zero pose: (D_i − F_i) with F_i,z = floor_z + gap.
                    // Its vertical part is d.z − f.z − gap = −√(length² − span²).
                    sum += (length * length - span * span).sqrt() + d.z - f.z;
                }
                sum / 6.0
            }
            Neutral::JointPlaneGap(gap) => {
                if !gap.is_finite() {
                    return Err(GeometryError::NotFinite {
                        what: "the joint-plane gap",
                    });
                }
                if gap <= 0.0 {
                    return Err(GeometryError::BadGap { gap });
                }
                gap
            }
        };
        let lower = floor.map(|f| Vector3::new(f.x, f.y, f.z + gap));
        let mut geometry = Geometry {
            upper,
            lower,
            upper_columns: columns(&upper),
            lower_columns: columns(&lower),
            l_min,
            l_max,
            z_neut: 0.0,
            gap,
        };
        let neutral_lengths = kinematics::lengths(&geometry, &Pose::NEUTRAL);
        for (i, &length) in neutral_lengths.iter().enumerate() {
            if !(l_min..=l_max).contains(&length) {
                return Err(GeometryError::NeutralLegOutOfRange {
                    leg: i + 1,
                    length,
                    l_min,
                    l_max,
                });
            }
        }
        geometry.z_neut = neutral_lengths.iter().sum::<f64>() / 6.0 - l_min;
        let condition =
            kinematics::condition_number(&kinematics::jacobian(&geometry, &Pose::NEUTRAL));
        if !(condition.is_finite() && condition < MAX_NEUTRAL_CONDITION) {
            return Err(GeometryError::Degenerate { condition });
        }
        Ok(geometry)
    }

    /// A symmetric base (see [`SymmetricParams`]) with the upper and lower joints in planes.
    pub fn symmetric(p: &SymmetricParams, neutral: Neutral) -> Result<Geometry, GeometryError> {
        let mut upper = [[0.0; 3]; 6];
        let mut floor = [[0.0; 3]; 6];
        for k in 0..3 {
            let centre = (120.0 * k as f64).to_radians();
            let sixty = 60f64.to_radians();
            let pairs = [
                (
                    centre - p.upper_half_angle_rad,
                    centre - sixty + p.lower_half_angle_rad,
                ),
                (
                    centre + p.upper_half_angle_rad,
                    centre + sixty - p.lower_half_angle_rad,
                ),
            ];
            for (j, (au, al)) in pairs.into_iter().enumerate() {
                upper[2 * k + j] = [p.r_upper_m * au.cos(), p.r_upper_m * au.sin(), 0.0];
                floor[2 * k + j] = [p.r_lower_m * al.cos(), p.r_lower_m * al.sin(), 0.0];
            }
        }
        Geometry::new(upper, floor, p.l_min_m, p.l_max_m, neutral)
    }

    /// The NASA Langley synergistic base at the given neutral extension `z_neut` (m).
    ///
    /// The seed does not print the joints; these are the round-inch design values
    /// reconstructed from its Tables II–IV (`data/langley-geometry.toml`): upper joint
    /// `(48√3, ±3, 0)` in, its floor joint `(48√3 − 24, ±78)` in, the other four pairs by
    /// ±120° about z; actuators 103 in to 163 in.
    pub fn langley(z_neut: f64) -> Result<Geometry, GeometryError> {
        Geometry::new(
            LANGLEY_UPPER_M,
            LANGLEY_FLOOR_M,
            LANGLEY_L_MIN_M,
            LANGLEY_L_MAX_M,
            Neutral::Extension(z_neut),
        )
    }

    /// The Langley base at Table V's neutral point (0.6487 m), the default of motiond.
    pub fn langley_default() -> Geometry {
        // The joints are compile-time constants validated by the tests in this module, so
        // this cannot fail at run time; fall back to the Table II neutral if it ever did.
        match Geometry::langley(LANGLEY_Z_NEUT_TABLE_V) {
            Ok(g) => g,
            Err(_) => {
                let upper = LANGLEY_UPPER_M.map(Vector3::from);
                let lower = LANGLEY_FLOOR_M.map(|f| Vector3::new(f[0], f[1], f[2] + 2.54));
                Geometry {
                    upper,
                    lower,
                    upper_columns: columns(&upper),
                    lower_columns: columns(&lower),
                    l_min: LANGLEY_L_MIN_M,
                    l_max: LANGLEY_L_MAX_M,
                    z_neut: LANGLEY_Z_NEUT_TABLE_II,
                    gap: 2.54,
                }
            }
        }
    }

    /// Upper joints `D_i`, cab frame, m.
    #[inline]
    pub fn upper(&self) -> &[Vector3<f64>; 6] {
        &self.upper
    }

    /// Lower joints `F_i`, fixed frame (origin at the neutral centroid), m.
    #[inline]
    pub fn lower(&self) -> &[Vector3<f64>; 6] {
        &self.lower
    }

    /// Upper joints by coordinate: `[x₁…x₆], [y₁…y₆], [z₁…z₆]`, cab frame, m.
    #[inline]
    pub fn upper_columns(&self) -> &[[f64; 6]; 3] {
        &self.upper_columns
    }

    /// Lower joints by coordinate: `[x₁…x₆], [y₁…y₆], [z₁…z₆]`, fixed frame, m.
    #[inline]
    pub fn lower_columns(&self) -> &[[f64; 6]; 3] {
        &self.lower_columns
    }

    /// Shortest actuator length, m.
    #[inline]
    pub fn l_min(&self) -> f64 {
        self.l_min
    }

    /// Longest actuator length, m.
    #[inline]
    pub fn l_max(&self) -> f64 {
        self.l_max
    }

    /// Stroke `l_max − l_min`, m.
    #[inline]
    pub fn stroke(&self) -> f64 {
        self.l_max - self.l_min
    }

    /// The neutral extension `z_neut`, m (mean extension beyond `l_min` at the zero pose).
    #[inline]
    pub fn z_neut(&self) -> f64 {
        self.z_neut
    }

    /// Vertical gap between the joint planes at the zero pose, m.
    #[inline]
    pub fn joint_plane_gap(&self) -> f64 {
        self.gap
    }

    /// The same base at another neutral extension.
    pub fn with_neutral(&self, z_neut: f64) -> Result<Geometry, GeometryError> {
        let upper = self.upper.map(|v| [v.x, v.y, v.z]);
        let floor = self.lower.map(|v| [v.x, v.y, v.z - self.gap]);
        Geometry::new(
            upper,
            floor,
            self.l_min,
            self.l_max,
            Neutral::Extension(z_neut),
        )
    }

    /// The park pose: the cab resting on fully retracted actuators (all legs at `l_min`),
    /// straight below the neutral point. For a symmetric base this is `z = +z_neut`-ish;
    /// it is solved exactly along z.
    pub fn park_pose(&self) -> Pose {
        // Along pure heave every leg has the same length for a symmetric base; solve the
        // quadratic of the longest leg reaching l_min (seed eq. A8 form, in z).
        let mut z_park = f64::INFINITY;
        for (d, f) in self.upper.iter().zip(self.lower.iter()) {
            let w = d - f;
            // |w + z e_z|² = l_min²  →  z² + 2 w_z z + |w|² − l_min² = 0, the root with z > 0.
            let disc = w.z * w.z - (w.norm_squared() - self.l_min * self.l_min);
            if disc >= 0.0 {
                z_park = z_park.min(-w.z - disc.sqrt());
            }
        }
        if !z_park.is_finite() {
            z_park = 0.0;
        }
        Pose {
            z: z_park,
            ..Pose::NEUTRAL
        }
    }
}

fn check_spacing(plane: &'static str, joints: &[Vector3<f64>; 6]) -> Result<(), GeometryError> {
    for a in 0..6 {
        for b in (a + 1)..6 {
            if (joints[a] - joints[b]).norm() < MIN_JOINT_SPACING_M {
                return Err(GeometryError::CoincidentJoints {
                    plane,
                    a: a + 1,
                    b: b + 1,
                });
            }
        }
    }
    Ok(())
}

const IN: f64 = 0.0254;
/// 48√3 in: distance of an upper pair's centre from the centroid.
const U_IN: f64 = 83.138_438_763_306_1;
/// Lower joint x before rotation: 48√3 − 24 in.
const L_IN: f64 = U_IN - 24.0;
const COS120: f64 = -0.5;
const SIN120: f64 = 0.866_025_403_784_438_6;

/// `v` (inches) rotated about z by ±120° (`sin = ±SIN120`), in metres, z = 0.
const fn rot_in(x: f64, y: f64, sin: f64) -> [f64; 3] {
    [
        (COS120 * x - sin * y) * IN,
        (sin * x + COS120 * y) * IN,
        0.0,
    ]
}

/// Langley upper joints `D_i`, cab frame, m (`data/langley-geometry.toml`, legs 1–6): the
/// pair `(48√3, ∓3, 0)` in, then the same pair rotated by +120° (legs 3, 4) and by −120°
/// (legs 5, 6).
pub const LANGLEY_UPPER_M: [[f64; 3]; 6] = [
    [U_IN * IN, -3.0 * IN, 0.0],
    [U_IN * IN, 3.0 * IN, 0.0],
    rot_in(U_IN, -3.0, SIN120),
    rot_in(U_IN, 3.0, SIN120),
    rot_in(U_IN, -3.0, -SIN120),
    rot_in(U_IN, 3.0, -SIN120),
];

/// Langley lower joints in the floor plane (z = 0), m (`F_floor` of the data file): the pair
/// `(48√3 − 24, ∓78)` in and its rotations, leg for leg as [`LANGLEY_UPPER_M`].
pub const LANGLEY_FLOOR_M: [[f64; 3]; 6] = [
    [L_IN * IN, -78.0 * IN, 0.0],
    [L_IN * IN, 78.0 * IN, 0.0],
    rot_in(L_IN, -78.0, SIN120),
    rot_in(L_IN, 78.0, SIN120),
    rot_in(L_IN, -78.0, -SIN120),
    rot_in(L_IN, 78.0, -SIN120),
];

/// Langley shortest actuator, m (103 in; seed Appendix A: 2.6162 m).
pub const LANGLEY_L_MIN_M: f64 = 103.0 * IN;
/// Langley longest actuator, m (163 in; seed Appendix A: 4.1402 m).
pub const LANGLEY_L_MAX_M: f64 = 163.0 * IN;
/// Neutral extension at which Table II was computed (joint planes 100 in apart), m.
pub const LANGLEY_Z_NEUT_TABLE_II: f64 = 0.616_792;
/// Neutral extension quoted with Table I, m (24.25 in).
pub const LANGLEY_Z_NEUT_TABLE_I: f64 = 0.615_95;
/// Neutral extension of Table V's sample flight, m: motiond's default.
pub const LANGLEY_Z_NEUT_TABLE_V: f64 = 0.6487;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn langley_table_ii_neutral_has_planes_100_in_apart() {
        let g = Geometry::langley(LANGLEY_Z_NEUT_TABLE_II).unwrap();
        assert!(
            (g.joint_plane_gap() - 2.54).abs() < 2e-6,
            "gap {}",
            g.joint_plane_gap()
        );
        let l = kinematics::lengths(&g, &Pose::NEUTRAL);
        for li in l {
            assert!((li - (LANGLEY_L_MIN_M + LANGLEY_Z_NEUT_TABLE_II)).abs() < 1e-12);
        }
    }

    #[test]
    fn symmetric_constructor_reproduces_langley() {
        let p = SymmetricParams {
            r_upper_m: (U_IN * U_IN + 9.0).sqrt() * IN,
            r_lower_m: (L_IN * L_IN + 78.0 * 78.0).sqrt() * IN,
            upper_half_angle_rad: (3.0 / U_IN).atan(),
            lower_half_angle_rad: 60f64.to_radians() - (78.0 / L_IN).atan(),
            l_min_m: LANGLEY_L_MIN_M,
            l_max_m: LANGLEY_L_MAX_M,
        };
        let s = Geometry::symmetric(&p, Neutral::Extension(0.6487)).unwrap();
        let l = Geometry::langley(0.6487).unwrap();
        for i in 0..6 {
            assert!((s.upper()[i] - l.upper()[i]).norm() < 1e-12, "upper {i}");
            assert!((s.lower()[i] - l.lower()[i]).norm() < 1e-12, "lower {i}");
        }
    }

    #[test]
    fn rejects_bad_geometries() {
        let mut upper = LANGLEY_UPPER_M;
        upper[1] = upper[0];
        assert!(matches!(
            Geometry::new(upper, LANGLEY_FLOOR_M, 2.6, 4.1, Neutral::Extension(0.6)),
            Err(GeometryError::CoincidentJoints {
                plane: "upper",
                a: 1,
                b: 2
            })
        ));
        assert!(matches!(
            Geometry::langley(1.6),
            Err(GeometryError::NeutralOutsideStroke { .. })
        ));
        assert!(matches!(
            Geometry::langley(-0.1),
            Err(GeometryError::NeutralOutsideStroke { .. })
        ));
        assert!(matches!(
            Geometry::new(
                LANGLEY_UPPER_M,
                LANGLEY_FLOOR_M,
                4.0,
                3.0,
                Neutral::Extension(0.1)
            ),
            Err(GeometryError::BadStroke { .. })
        ));
        assert!(matches!(
            Geometry::langley(f64::NAN),
            Err(GeometryError::NotFinite { .. })
        ));
        // All six legs vertical and the joints on one small circle: a degenerate base.
        let ring: [[f64; 3]; 6] = std::array::from_fn(|i| {
            let a = (60.0 * i as f64).to_radians();
            [a.cos(), a.sin(), 0.0]
        });
        assert!(matches!(
            Geometry::new(ring, ring, 2.0, 3.0, Neutral::Extension(0.5)),
            Err(GeometryError::Degenerate { .. })
        ));
    }

    #[test]
    fn park_pose_has_every_leg_at_l_min() {
        let g = Geometry::langley_default();
        let park = g.park_pose();
        // 3.2649 m legs spanning 2.0006 m horizontally drop from 2.5806 m to 1.6866 m tall.
        assert!((park.z - 0.894).abs() < 2e-3, "park z {}", park.z);
        for l in kinematics::lengths(&g, &park) {
            assert!((l - g.l_min()).abs() < 1e-9);
        }
    }
}
