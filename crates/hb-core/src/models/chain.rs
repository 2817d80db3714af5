//! The chain of point masses with the ball bearing on the last one: the large-model example
//! (`cargo xtask model chain --n N` writes it as a model file with Matrix Market matrices).

use super::general::{Element, Model, ModelParts};
use super::matrix::Matrix;
use super::BearingParams;

/// The chain's physical constants: the default bearing's rotor (0.6 kg, 200 N s/m to ground,
/// 6 N of load) split into `n` equal masses, neighbours joined by springs `1e7 n` N/m (so
/// that the chain's series stiffness stays about 1e7 N/m, near the bearing's contact
/// stiffness at its load) with dampers `1e-5` s times the spring. `n = 1` is the default
/// bearing itself.
#[derive(Debug, Clone, Copy)]
pub struct Chain {
    /// Masses.
    pub n: usize,
}

impl Chain {
    /// Total mass (kg).
    pub const MASS: f64 = 0.6;
    /// Total damping to ground (N s/m).
    pub const GROUND_DAMPING: f64 = 200.0;
    /// The load on the first mass, along x (N).
    pub const LOAD: f64 = 6.0;
    /// Coupling spring per mass count (N/m): `k = 1e7 n`.
    pub const COUPLING: f64 = 1e7;
    /// Coupling damper over spring (s).
    pub const COUPLING_DAMPING: f64 = 1e-5;

    /// Index of dof `x_i` (`i` from 0) and `y_i` is the next.
    fn x(i: usize) -> usize {
        2 * i
    }

    /// The lower triangle of the symmetric stiffness (`ground = 0`) or damping matrix:
    /// `(row, column, value)`, 0-based, row >= column, by row then column.
    pub fn lower(&self, coupling: f64, ground: f64) -> Vec<(usize, usize, f64)> {
        let n = self.n;
        let mut v = Vec::new();
        for i in 0..n {
            let neighbours = usize::from(i > 0) + usize::from(i + 1 < n);
            for axis in 0..2 {
                let d = Self::x(i) + axis;
                if i > 0 {
                    v.push((d, Self::x(i - 1) + axis, -coupling));
                }
                let diag = neighbours as f64 * coupling + ground;
                v.push((d, d, diag));
            }
        }
        v.retain(|e| e.2 != 0.0);
        v.sort_by_key(|&(r, c, _)| (r, c));
        v
    }

    /// `K` (N/m), lower triangle.
    pub fn stiffness(&self) -> Vec<(usize, usize, f64)> {
        self.lower(Self::COUPLING * self.n as f64, 0.0)
    }

    /// `C` (N s/m), lower triangle.
    pub fn damping(&self) -> Vec<(usize, usize, f64)> {
        let k = Self::COUPLING * self.n as f64;
        self.lower(
            Self::COUPLING_DAMPING * k,
            Self::GROUND_DAMPING / self.n as f64,
        )
    }

    /// Names of the dofs: `x1, y1, x2, ...`.
    pub fn dof_names(&self) -> Vec<String> {
        (1..=self.n)
            .flat_map(|i| [format!("x{i}"), format!("y{i}")])
            .collect()
    }

    /// The bearing on the last mass: the default one.
    pub fn bearing(&self) -> BearingParams {
        BearingParams::default()
    }

    /// The chain as a [`Model`] (the matrices from their triangles, as a file's reader fills
    /// them, stored sparse).
    pub fn model(&self) -> Model {
        let n = 2 * self.n;
        let full = |lower: Vec<(usize, usize, f64)>| {
            let mut entries = std::collections::BTreeMap::new();
            for (r, c, v) in lower {
                entries.insert((r, c), v);
                entries.insert((c, r), v);
            }
            Matrix::from_entries(n, entries)
        };
        let mass = Matrix::from_entries(n, (0..n).map(|d| ((d, d), Self::MASS / self.n as f64)));
        let mut constant = vec![0.0; n];
        constant[0] = Self::LOAD;
        let b = self.bearing();
        Model::new(ModelParts {
            name: format!("chain of {} masses", self.n),
            dofs: self.dof_names(),
            mass,
            damping: full(self.damping()),
            stiffness: Some(full(self.stiffness())),
            constant,
            elements: vec![Element::ball_bearing(
                n - 2,
                n - 1,
                b.balls as usize,
                b.clearance,
                b.contact_stiffness,
                1.5,
            )],
            omega_range: Some((480.0, 1000.0)),
            ..Default::default()
        })
        .expect("a bearing is periodic")
    }
}
