//! The element library of the general model: the force laws along a direction, the ball
//! bearing, and their kernels (the ball-bearing sums shared with the dedicated
//! [`crate::models::Bearing`]). A leaf: it knows nothing of the model that sums them.

use crate::PieceNodes;

/// A force law along one direction, `g(u, u', phi)`.
#[derive(Debug, Clone, PartialEq)]
pub enum Law {
    /// `k(phi) u`.
    Linear {
        /// Stiffness `k`.
        stiffness: f64,
    },
    /// `k(phi) max(u - gap, 0)`.
    Unilateral {
        /// Gap.
        gap: f64,
        /// Stiffness.
        stiffness: f64,
    },
    /// `k max(u - gap, 0)^exponent`.
    Hertz {
        /// Gap.
        gap: f64,
        /// Stiffness.
        stiffness: f64,
        /// Exponent (`>= 1`).
        exponent: f64,
    },
    /// `k(phi) (u - gap)` for `u > gap`, `k(phi) (u + gap)` for `u < -gap`, zero between.
    DeadZone {
        /// Half-width of the dead zone (`>= 0`).
        gap: f64,
        /// Stiffness.
        stiffness: f64,
    },
    /// `k u^3`.
    Cubic {
        /// Stiffness.
        stiffness: f64,
    },
    /// `limit tanh(u' / velocity_scale)` (regularised Coulomb friction).
    TanhFriction {
        /// Friction force limit.
        limit: f64,
        /// Velocity scale of the regularisation (`> 0`).
        velocity_scale: f64,
    },
}

impl Law {
    /// `(g, dg/du, dg/du')` at `(u, v)` with the modulation factor `m` (1 when unmodulated).
    pub(crate) fn eval(&self, u: f64, v: f64, m: f64) -> (f64, f64, f64) {
        match *self {
            Law::Linear { stiffness } => (stiffness * m * u, stiffness * m, 0.0),
            Law::Unilateral { gap, stiffness } => {
                let d = u - gap;
                if d > 0.0 {
                    (stiffness * m * d, stiffness * m, 0.0)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
            Law::Hertz {
                gap,
                stiffness,
                exponent,
            } => {
                let d = u - gap;
                if d > 0.0 {
                    let p = d.powf(exponent - 1.0);
                    (stiffness * p * d, stiffness * exponent * p, 0.0)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
            Law::DeadZone { gap, stiffness } => {
                let k = stiffness * m;
                if u > gap {
                    (k * (u - gap), k, 0.0)
                } else if u < -gap {
                    (k * (u + gap), k, 0.0)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
            Law::Cubic { stiffness } => (stiffness * u * u * u, 3.0 * stiffness * u * u, 0.0),
            Law::TanhFriction {
                limit,
                velocity_scale,
            } => {
                let t = (v / velocity_scale).tanh();
                (limit * t, 0.0, limit * (1.0 - t * t) / velocity_scale)
            }
        }
    }

    /// Switching functions of the law at `u` (where the force is not smooth).
    pub(crate) fn switching(&self, u: f64, out: &mut [f64]) {
        match *self {
            Law::Unilateral { gap, .. } | Law::Hertz { gap, .. } => out[0] = u - gap,
            Law::DeadZone { gap, .. } => {
                out[0] = u - gap;
                out[1] = u + gap;
            }
            _ => {}
        }
    }

    pub(crate) fn switching_count(&self) -> usize {
        match self {
            Law::Unilateral { .. } | Law::Hertz { .. } => 1,
            Law::DeadZone { .. } => 2,
            _ => 0,
        }
    }
}

/// One nonlinear element of a [`Model`].
#[derive(Debug, Clone, PartialEq)]
pub enum Element {
    /// A ball bearing on the dofs `(x, y)`: ball `i` at `theta_i = 2 pi (i-1)/balls + phi`,
    /// `d_i = x cos theta_i + y sin theta_i - clearance`, force
    /// `contact_stiffness max(d_i, 0)^exponent` along `(cos theta_i, sin theta_i)`.
    BallBearing {
        /// Index of the `x` dof.
        x: usize,
        /// Index of the `y` dof.
        y: usize,
        /// Number of balls.
        balls: usize,
        /// cos and sin of the ball offsets `2 pi (i-1) / balls`.
        offsets: Vec<(f64, f64)>,
        /// Radial clearance.
        clearance: f64,
        /// Contact stiffness.
        contact_stiffness: f64,
        /// Contact exponent (1.5 for Hertz point contact).
        exponent: f64,
    },
    /// A force law along the direction `w` (sparse: `(dof, weight)`), optionally modulated.
    Directional {
        /// The direction `w`.
        direction: Vec<(usize, f64)>,
        /// The force law.
        law: Law,
        /// Stiffness modulation terms `(order, cos, sin)` (empty: none).
        modulation: Vec<(f64, f64, f64)>,
    },
}

impl Element {
    /// A ball bearing element.
    pub fn ball_bearing(
        x: usize,
        y: usize,
        balls: usize,
        clearance: f64,
        contact_stiffness: f64,
        exponent: f64,
    ) -> Self {
        let offsets = (0..balls)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / balls as f64;
                (a.cos(), a.sin())
            })
            .collect();
        Element::BallBearing {
            x,
            y,
            balls,
            offsets,
            clearance,
            contact_stiffness,
            exponent,
        }
    }

    /// The dofs the element acts on (`coupled`: only those of a nonzero weight).
    pub(crate) fn dofs(&self, coupled: bool) -> Vec<usize> {
        match self {
            Element::BallBearing { x, y, .. } => vec![*x, *y],
            Element::Directional { direction, .. } => direction
                .iter()
                .filter(|(_, w)| !coupled || *w != 0.0)
                .map(|(i, _)| *i)
                .collect(),
        }
    }

    pub(crate) fn switching_count(&self) -> usize {
        match self {
            Element::BallBearing { balls, .. } => *balls,
            Element::Directional { law, .. } => law.switching_count(),
        }
    }
}

/// The ball-bearing force and tangent sums `(fx, fy, kxx, kxy, kyy)` at the cage angle whose
/// `(sin, cos)` is given (the kernel of [`Element::BallBearing`] and of
/// [`crate::models::Bearing`]; `HERTZ` selects the exponent-1.5 path `d sqrt(d)`, and without
/// `TANGENTS` the tangent sums are zero).
///
/// Summed in the cage's frame: the journal's displacement turned by the cage angle, `X = x c +
/// y s`, `Y = y c - x s`, gives each ball's compression `delta_i = X cos a_i + Y sin a_i - d0`
/// (two products per ball, whether in contact or not); the force and tangent of the balls in
/// contact, summed along the balls' fixed directions `a_i`, are turned back once.
#[inline(always)]
pub(crate) fn bearing_sums<const HERTZ: bool, const TANGENTS: bool>(
    (s0, c0): (f64, f64),
    x: f64,
    y: f64,
    offsets: &[(f64, f64)],
    d0: f64,
    kb: f64,
    exponent: f64,
) -> (f64, f64, f64, f64, f64) {
    let (cx, cy) = (x * c0 + y * s0, y * c0 - x * s0);
    let (mut fx, mut fy, mut kxx, mut kxy, mut kyy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(ca, sa) in offsets {
        let d = cx * ca + cy * sa - d0;
        if d > 0.0 {
            let (fi, si) = if HERTZ {
                let g = d.sqrt();
                (kb * d * g, 1.5 * kb * g)
            } else {
                let p = d.powf(exponent - 1.0);
                (kb * p * d, exponent * kb * p)
            };
            fx += fi * ca;
            fy += fi * sa;
            if TANGENTS {
                let sc = si * ca;
                kxx += sc * ca;
                kxy += sc * sa;
                kyy += si * sa * sa;
            }
        }
    }
    let f = (c0 * fx - s0 * fy, s0 * fx + c0 * fy);
    if !TANGENTS {
        return (f.0, f.1, 0.0, 0.0, 0.0);
    }
    // R K R^T with R the rotation by the cage angle.
    let (cc, ss, cs) = (c0 * c0, s0 * s0, c0 * s0);
    let m = 2.0 * cs * kxy;
    (
        f.0,
        f.1,
        (cc * kxx + ss * kyy) - m,
        cs * (kxx - kyy) + (cc - ss) * kxy,
        (ss * kxx + cc * kyy) + m,
    )
}

/// Nodes of a piece [`bearing_piece`] takes at once: each ball's terms for a block of them in
/// one loop, which the compiler vectorises.
const LANES: usize = 8;

/// [`bearing_sums`] at every node of a piece of the event quadrature ([`System::piece_forces`])
/// for the balls `active` on it (the balls in contact there; the others are skipped), written
/// to the rows of `x` and `y`: `f[x stride + i]`, and the tangent entries `(x, x)`, `(x, y)`,
/// `(y, x)`, `(y, y)` of an `n`-dof model in `kq`. Node by node the same operations in the
/// same order as [`bearing_sums`], without its branch: a compression at or below zero (round-off
/// at the piece's ends) adds signed zeros, which leave every sum as it is.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn bearing_piece<const HERTZ: bool, const TANGENTS: bool>(
    nodes: &PieceNodes,
    (x, y, n): (usize, usize, usize),
    offsets: &[(f64, f64)],
    active: &[bool],
    (d0, kb, exponent): (f64, f64, f64),
    f: &mut [f64],
    kq: &mut [f64],
) {
    let (m, st) = (nodes.len(), nodes.stride);
    let (qx, qy) = (&nodes.q[x * st..][..m], &nodes.q[y * st..][..m]);
    let (sin, cos) = (&nodes.sin[..m], &nodes.cos[..m]);
    let [fx_row, fy_row] = rows_mut(f, st, m, [x, y]);
    let [kxx_row, kxy_row, kyx_row, kyy_row] = if TANGENTS {
        rows_mut(kq, st, m, [x * n + x, x * n + y, y * n + x, y * n + y])
    } else {
        [&mut [][..], &mut [], &mut [], &mut []]
    };
    for i0 in (0..m).step_by(LANES) {
        let len = (m - i0).min(LANES);
        let (mut s0, mut c0, mut cx, mut cy) =
            ([0.0; LANES], [1.0; LANES], [0.0; LANES], [0.0; LANES]);
        for j in 0..len {
            let (s, c, qx, qy) = (sin[i0 + j], cos[i0 + j], qx[i0 + j], qy[i0 + j]);
            (s0[j], c0[j]) = (s, c);
            (cx[j], cy[j]) = (qx * c + qy * s, qy * c - qx * s);
        }
        let [mut fx, mut fy, mut kxx, mut kxy, mut kyy] = [[0.0; LANES]; 5];
        for (&(ca, sa), _) in offsets.iter().zip(active).filter(|(_, a)| **a) {
            for j in 0..LANES {
                let d = cx[j] * ca + cy[j] * sa - d0;
                let (fi, si) = if HERTZ {
                    let g = d.max(0.0).sqrt();
                    (kb * d * g, 1.5 * kb * g)
                } else {
                    let p = if d > 0.0 { d.powf(exponent - 1.0) } else { 0.0 };
                    (kb * p * d, exponent * kb * p)
                };
                fx[j] += fi * ca;
                fy[j] += fi * sa;
                if TANGENTS {
                    let sc = si * ca;
                    kxx[j] += sc * ca;
                    kxy[j] += sc * sa;
                    kyy[j] += si * sa * sa;
                }
            }
        }
        for j in 0..len {
            let (s0, c0, i) = (s0[j], c0[j], i0 + j);
            fx_row[i] = c0 * fx[j] - s0 * fy[j];
            fy_row[i] = s0 * fx[j] + c0 * fy[j];
            if TANGENTS {
                let (cc, ss, cs) = (c0 * c0, s0 * s0, c0 * s0);
                let mm = 2.0 * cs * kxy[j];
                let xy = cs * (kxx[j] - kyy[j]) + (cc - ss) * kxy[j];
                kxx_row[i] = (cc * kxx[j] + ss * kyy[j]) - mm;
                kxy_row[i] = xy;
                kyx_row[i] = xy;
                kyy_row[i] = (ss * kxx[j] + cc * kyy[j]) + mm;
            }
        }
    }
}

/// Rows `rows` (distinct) of `len` numbers from `buf` holding rows `stride` apart, each
/// mutable on its own.
fn rows_mut<const N: usize>(
    buf: &mut [f64],
    stride: usize,
    len: usize,
    rows: [usize; N],
) -> [&mut [f64]; N] {
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    order.sort_by_key(|&i| rows[i]);
    let mut out: [Option<&mut [f64]>; N] = std::array::from_fn(|_| None);
    let (mut rest, mut base) = (buf, 0);
    for &i in &order {
        let (_, tail) = std::mem::take(&mut rest).split_at_mut(rows[i] * stride - base);
        let (row, tail) = tail.split_at_mut(len);
        (out[i], rest, base) = (Some(row), tail, rows[i] * stride + len);
    }
    out.map(|row| row.expect("distinct rows"))
}

/// The ball compressions `delta_i = x cos(phi + a_i) + y sin(phi + a_i) - d0` (the switching
/// functions of a ball bearing) at the cage angle whose `(sin, cos)` is given, in the cage's
/// frame as in [`bearing_sums`].
#[inline(always)]
pub(crate) fn ball_compressions(
    (s0, c0): (f64, f64),
    x: f64,
    y: f64,
    offsets: &[(f64, f64)],
    d0: f64,
    out: &mut [f64],
) {
    let (cx, cy) = (x * c0 + y * s0, y * c0 - x * s0);
    for (o, &(ca, sa)) in out.iter_mut().zip(offsets) {
        *o = cx * ca + cy * sa - d0;
    }
}

pub(crate) fn directional(direction: &[(usize, f64)], q: &[f64], qd: &[f64]) -> (f64, f64) {
    let (mut u, mut v) = (0.0, 0.0);
    for &(i, w) in direction {
        u += w * q[i];
        v += w * qd[i];
    }
    (u, v)
}

pub(crate) fn modulation_factor(modulation: &[(f64, f64, f64)], phi: f64) -> f64 {
    let mut m = 1.0;
    for &(k, c, s) in modulation {
        let (sn, cs) = (k * phi).sin_cos();
        m += c * cs + s * sn;
    }
    m
}
