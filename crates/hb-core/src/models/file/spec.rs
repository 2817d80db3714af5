//! The serde types of the model file (`hbcont.model`, schema version 1), from which its JSON
//! Schema is derived.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A matrix in one of the file's forms.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum MatrixSpec {
    /// `n` rows of `n` values.
    Dense(Vec<Vec<f64>>),
    /// `n` diagonal values.
    Diagonal(Vec<f64>),
    /// `[i, j, value]`, 0-based, duplicates summed.
    Triplets(Vec<(f64, f64, f64)>),
    /// A Matrix Market file (coordinate real general or symmetric), relative to the model file.
    MatrixMarket(String),
}

/// How a harmonic's amplitude scales with Omega.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// Independent of Omega.
    #[default]
    Constant,
    /// Multiplied by `Omega^2` (unbalance).
    OmegaSquared,
}

/// One harmonic of the excitation.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct HarmonicSpec {
    /// Order `k >= 1` (of `phi`).
    pub k: f64,
    /// Cosine amplitude per dof name.
    #[serde(default)]
    pub cos: BTreeMap<String, f64>,
    /// Sine amplitude per dof name.
    #[serde(default)]
    pub sin: BTreeMap<String, f64>,
    /// Scaling with Omega.
    #[serde(default)]
    pub scale: Scale,
}

/// The excitation.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ExcitationSpec {
    /// Static force per dof name.
    #[serde(default)]
    pub constant: BTreeMap<String, f64>,
    /// Harmonic terms.
    #[serde(default)]
    pub harmonics: Vec<HarmonicSpec>,
}

/// One stiffness-modulation term.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ModulationSpec {
    /// Order `k` (an integer >= 1): the term varies as `cos(k phi)`, `sin(k phi)` with the
    /// excitation angle `phi = Omega t`.
    pub k: f64,
    /// Relative cosine amplitude: `k(phi) = stiffness (1 + sum (cos cos(k phi) + sin sin(k
    /// phi)))` (default 0).
    #[serde(default)]
    pub cos: f64,
    /// Relative sine amplitude (default 0).
    #[serde(default)]
    pub sin: f64,
}

fn default_exponent() -> f64 {
    1.5
}

/// An element of the library (version 1), tagged by `type`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ElementSpec {
    /// A ball bearing on two dofs `(x, y)`: ball `i` at `theta_i = 2 pi (i-1)/balls + phi`,
    /// compression `d_i = x cos theta_i + y sin theta_i - clearance`, force
    /// `contact_stiffness max(d_i, 0)^exponent` along `(cos theta_i, sin theta_i)`.
    BallBearing(BallBearingSpec),
    /// A linear spring along `u = w . q`: force `k(phi) u` along `w` (with `modulation`, a
    /// parametric spring or a gear mesh).
    LinearSpring(LinearSpringSpec),
    /// A one-sided spring (a stop): force `k(phi) max(u - gap, 0)` along `w`.
    UnilateralSpring(UnilateralSpringSpec),
    /// A Hertz contact: force `stiffness max(u - gap, 0)^exponent` along `w`.
    HertzContact(HertzContactSpec),
    /// Backlash (a dead zone of half-width `gap`): force `k(phi) (u - gap)` for `u > gap`,
    /// `k(phi) (u + gap)` for `u < -gap`, 0 between.
    DeadZoneSpring(DeadZoneSpringSpec),
    /// A cubic spring: force `stiffness u^3` along `w` (hardening for stiffness > 0).
    CubicSpring(CubicSpringSpec),
    /// Smoothed Coulomb friction: force `limit tanh(u' / velocity_scale)` along `w`.
    TanhFriction(TanhFrictionSpec),
}

/// A ball bearing on two dofs (the flagship's element; `model.md`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct BallBearingSpec {
    /// The names of the `x` and `y` dofs (the bearing's centre displacements, m).
    pub(super) dofs: Vec<String>,
    /// Number of balls: an integer from 1 to 1000. The ball-passage period is
    /// `2 pi / (balls Omega)`.
    pub(super) balls: f64,
    /// Radial clearance (m), >= 0.
    pub(super) clearance: f64,
    /// Contact stiffness (N/m^exponent), > 0.
    pub(super) contact_stiffness: f64,
    /// Contact exponent, >= 1 (default 1.5, Hertz point contact).
    #[serde(default = "default_exponent")]
    pub(super) exponent: f64,
}

/// `k(phi) u`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct LinearSpringSpec {
    /// The direction `w`: dof name -> weight; the element acts on `u = w . q` (for example
    /// `{"q1": 1, "q3": -1}`, the relative displacement of q1 and q3) and its force `w f`.
    pub(super) direction: BTreeMap<String, f64>,
    /// Stiffness `k` (N/m in SI units), any finite number (negative: a softening spring).
    pub(super) stiffness: f64,
    /// Stiffness modulation terms (default none): `k(phi) = stiffness (1 + sum (cos_k cos(k
    /// phi) + sin_k sin(k phi)))`.
    #[serde(default)]
    pub(super) modulation: Vec<ModulationSpec>,
}

/// `k(phi) max(u - gap, 0)`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct UnilateralSpringSpec {
    /// The direction `w`: dof name -> weight; the element acts on `u = w . q` (for example
    /// `{"q1": 1, "q3": -1}`, the relative displacement of q1 and q3) and its force `w f`.
    pub(super) direction: BTreeMap<String, f64>,
    /// Gap (units of `u`): contact where `u > gap`; any finite number (negative: a
    /// preload).
    pub(super) gap: f64,
    /// Stiffness `k` (N/m in SI units), > 0.
    pub(super) stiffness: f64,
    /// Stiffness modulation terms (default none): `k(phi) = stiffness (1 + sum (cos_k cos(k
    /// phi) + sin_k sin(k phi)))`.
    #[serde(default)]
    pub(super) modulation: Vec<ModulationSpec>,
}

/// `k max(u - gap, 0)^exponent`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct HertzContactSpec {
    /// The direction `w`: dof name -> weight; the element acts on `u = w . q` (for example
    /// `{"q1": 1, "q3": -1}`, the relative displacement of q1 and q3) and its force `w f`.
    pub(super) direction: BTreeMap<String, f64>,
    /// Gap (units of `u`): contact where `u > gap`; any finite number (negative: a
    /// preload).
    pub(super) gap: f64,
    /// Stiffness (N/m^exponent in SI units), > 0.
    pub(super) stiffness: f64,
    /// Contact exponent, >= 1 (1.5: Hertz point contact).
    pub(super) exponent: f64,
}

/// Backlash.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct DeadZoneSpringSpec {
    /// The direction `w`: dof name -> weight; the element acts on `u = w . q` (for example
    /// `{"q1": 1, "q3": -1}`, the relative displacement of q1 and q3) and its force `w f`.
    pub(super) direction: BTreeMap<String, f64>,
    /// Half-width of the dead zone (units of `u`), >= 0.
    pub(super) gap: f64,
    /// Stiffness `k` (N/m in SI units), > 0.
    pub(super) stiffness: f64,
    /// Stiffness modulation terms (default none): `k(phi) = stiffness (1 + sum (cos_k cos(k
    /// phi) + sin_k sin(k phi)))`.
    #[serde(default)]
    pub(super) modulation: Vec<ModulationSpec>,
}

/// `k u^3`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct CubicSpringSpec {
    /// The direction `w`: dof name -> weight; the element acts on `u = w . q` (for example
    /// `{"q1": 1, "q3": -1}`, the relative displacement of q1 and q3) and its force `w f`.
    pub(super) direction: BTreeMap<String, f64>,
    /// Stiffness (N/m^3 in SI units), any finite number (negative: softening).
    pub(super) stiffness: f64,
}

/// `limit tanh(u' / velocity_scale)`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct TanhFrictionSpec {
    /// The direction `w`: dof name -> weight; the element acts on `u = w . q` (for example
    /// `{"q1": 1, "q3": -1}`, the relative displacement of q1 and q3) and its force `w f`.
    pub(super) direction: BTreeMap<String, f64>,
    /// The friction force's limit (N in SI units), >= 0.
    pub(super) limit: f64,
    /// The velocity of `u'` over which the force rises to about three quarters of `limit`
    /// (units of `u` per second), > 0: smaller is closer to Coulomb's law and stiffer.
    pub(super) velocity_scale: f64,
}

/// The default Omega range.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct OmegaSpec {
    /// Lower end.
    pub min: f64,
    /// Upper end.
    pub max: f64,
    /// Unit label (free text, default `rad/s`).
    #[serde(default)]
    pub unit: Option<String>,
}

/// The model file, version 1.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// `"hbcont.model"`.
    pub schema: String,
    /// `1`.
    pub schema_version: u32,
    /// Free text.
    #[serde(default)]
    pub name: Option<String>,
    /// Dof names.
    pub dofs: Vec<String>,
    /// `M` (required).
    pub mass: MatrixSpec,
    /// `C`.
    #[serde(default)]
    pub damping: Option<MatrixSpec>,
    /// `K`.
    #[serde(default)]
    pub stiffness: Option<MatrixSpec>,
    /// `G` (multiplied by Omega).
    #[serde(default)]
    pub gyroscopic: Option<MatrixSpec>,
    /// Excitation.
    #[serde(default)]
    pub excitation: ExcitationSpec,
    /// Nonlinear elements.
    #[serde(default)]
    pub elements: Vec<ElementSpec>,
    /// Default Omega range.
    #[serde(default)]
    pub omega: Option<OmegaSpec>,
}
