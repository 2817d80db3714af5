//! The map of zones: over the whole range, where which HB orbits are stable, and inside the
//! danger zones (no stable orbit up to the highest period followed) what the time domain does.

use anyhow::Result;
use cont::branches::Diagram;
use hb_core::models::Model;

use super::simulate::{simulate, Settings};

/// An orbit stable over a zone.
#[derive(Debug, Clone, PartialEq)]
pub struct Stable {
    /// Its branch.
    pub branch: String,
    /// Its period.
    pub period: usize,
}

/// A time-domain sample inside a danger zone.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The speed (rad/s).
    pub omega: f64,
    /// The class of motion.
    pub motion: String,
    /// The largest Lyapunov exponent (1/s).
    pub lyapunov: f64,
    /// Its error (1/s).
    pub lyapunov_error: f64,
}

/// One interval of the parameter with the same stable HB orbits throughout.
#[derive(Debug, Clone, PartialEq)]
pub struct Zone {
    /// Start of the interval.
    pub from: f64,
    /// End of the interval.
    pub to: f64,
    /// The stable HB orbits there (empty: a danger zone).
    pub stable: Vec<Stable>,
    /// Time-domain samples (danger zones, when asked for).
    pub samples: Vec<Sample>,
}

/// The intervals of the parameter over which each branch is stable: between two stable
/// neighbours, and from a stable point to where stability is lost: the special point located
/// between it and its unstable neighbour; for a switched branch's first step, its birth (the
/// parent's PD point, where its multiplier is exactly 1); else their midpoint.
pub fn stable_intervals(d: &Diagram) -> Vec<(String, usize, f64, f64)> {
    let mut out = Vec::new();
    for b in &d.branches {
        let pts = &b.branch.points;
        for (k, w) in pts.windows(2).enumerate() {
            let (sa, sb) = (w[0].stability.stable(), w[1].stability.stable());
            let (la, lb) = (w[0].parameter(), w[1].parameter());
            let edge = || {
                b.branch
                    .specials
                    .iter()
                    .filter(|s| s.after == k)
                    .map(|s| s.parameter)
                    .min_by(|x, y| (x - la).abs().total_cmp(&(y - la).abs()))
                    .unwrap_or(if k == 0 && b.parent.is_some() {
                        la
                    } else {
                        0.5 * (la + lb)
                    })
            };
            let span = match (sa, sb) {
                (true, true) => Some((la, lb)),
                (true, false) => Some((la, edge())),
                (false, true) => Some((edge(), lb)),
                (false, false) => None,
            };
            if let Some((a, z)) = span {
                out.push((b.id.clone(), b.branch.period, a.min(z), a.max(z)));
            }
        }
    }
    out
}

/// The zones covering `[lo, hi]`, merged where the same orbits are stable; in the danger
/// zones, `samples` speeds spread evenly inside each are integrated in the time domain with
/// `settings` (none for 0, or without a model: continuation in a model parameter).
///
/// # Errors
/// A time-domain failure at a sample.
pub fn zones(
    d: &Diagram,
    lo: f64,
    hi: f64,
    model: Option<&Model>,
    samples: usize,
    settings: Settings,
) -> Result<Vec<Zone>> {
    let spans = stable_intervals(d);
    let mut edges: Vec<f64> = vec![lo, hi];
    for (_, _, a, z) in &spans {
        edges.extend([a.clamp(lo, hi), z.clamp(lo, hi)]);
    }
    edges.sort_by(f64::total_cmp);
    edges.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * hi.abs().max(1.0));
    let mut out: Vec<Zone> = Vec::new();
    for e in edges.windows(2) {
        let mid = 0.5 * (e[0] + e[1]);
        let mut stable: Vec<Stable> = Vec::new();
        for (id, period, a, z) in &spans {
            if *a <= mid && mid <= *z && !stable.iter().any(|s| &s.branch == id) {
                stable.push(Stable {
                    branch: id.clone(),
                    period: *period,
                });
            }
        }
        stable.sort_by(|a, b| a.branch.cmp(&b.branch));
        match out.last_mut() {
            Some(last) if last.stable == stable => last.to = e[1],
            _ => out.push(Zone {
                from: e[0],
                to: e[1],
                stable,
                samples: vec![],
            }),
        }
    }
    if let Some(model) = model {
        for z in out.iter_mut().filter(|z| z.stable.is_empty()) {
            for j in 0..samples {
                let omega = z.from + (j as f64 + 0.5) / samples as f64 * (z.to - z.from);
                let s = simulate(model, omega, settings)?;
                z.samples.push(Sample {
                    omega,
                    motion: s.motion,
                    lyapunov: s.poincare.lyapunov,
                    lyapunov_error: s.poincare.lyapunov_error,
                });
            }
        }
    }
    Ok(out)
}
