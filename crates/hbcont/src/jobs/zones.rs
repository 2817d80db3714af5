//! The map of zones: over the whole range, where which HB orbits are stable, and inside the
//! danger zones (no stable orbit up to the highest period followed) what the time domain does.

use crate::error::Result;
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

/// A chaotic window inside a danger zone: an interval whose sampled motion is chaotic, with
/// each edge bracketed to the resolution asked for. `from` is `[last speed not chaotic, first
/// chaotic]`, `to` is `[last chaotic, first not chaotic]`; a zone's own edge counts as not
/// chaotic (an HB orbit is stable just outside it).
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Bracket of the lower edge.
    pub from: [f64; 2],
    /// Bracket of the upper edge.
    pub to: [f64; 2],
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
    /// Time-domain samples (danger zones, when asked for), by speed: the evenly spread ones
    /// and those of the edge bisections.
    pub samples: Vec<Sample>,
    /// The chaotic windows found among the samples, edges located by bisection.
    pub windows: Vec<Window>,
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

/// The time-domain settings of a zone sample: 300 transient periods grown until settled (up
/// to 3000), 100 to 2000 sampled until the exponent's error is 1 1/s or 1 %, 128 RK4 steps per
/// period, periods up to 16 recognised.
pub const SAMPLE_SETTINGS: Settings = Settings {
    steps_per_period: 128,
    transient: 300,
    periods: 100,
    max_periods: 2000,
    lyapunov_absolute: 1.0,
    lyapunov_relative: 0.01,
    spectrum: false,
    max_transient: 3000,
    max_motion_period: 16,
};

/// What the time domain is asked for inside the danger zones.
#[derive(Debug, Clone, Copy)]
pub struct Sampling {
    /// Speeds spread evenly inside each zone (0: none).
    pub samples: usize,
    /// Width to which each edge of a chaotic window is bracketed (rad/s).
    pub resolution: f64,
    /// The time-domain settings of every sample.
    pub settings: Settings,
}

/// The zones covering `[lo, hi]`, merged where the same orbits are stable. In the danger
/// zones, `sampling.samples` speeds spread evenly inside each are integrated in the time domain
/// (none without a model: continuation in a model parameter), and every change between a
/// chaotic sample and a non-chaotic one (or the zone's edge) is bisected until its bracket is
/// at most `sampling.resolution` wide. A periodic window inside chaos (or a chaotic one between
/// two non-chaotic samples) narrower than the sample spacing can be missed: more samples find it.
///
/// # Errors
/// A time-domain failure at a sample.
pub fn zones(
    d: &Diagram,
    lo: f64,
    hi: f64,
    model: Option<&Model>,
    sampling: Sampling,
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
                windows: vec![],
            }),
        }
    }
    if let Some(model) = model {
        for z in out.iter_mut().filter(|z| z.stable.is_empty()) {
            sample_zone(model, z, sampling)?;
        }
    }
    Ok(out)
}

fn sample_at(model: &Model, omega: f64, settings: Settings) -> Result<Sample> {
    let s = simulate(model, omega, settings)?;
    Ok(Sample {
        omega,
        motion: s.motion,
        lyapunov: s.poincare.lyapunov,
        lyapunov_error: s.poincare.lyapunov_error,
    })
}

fn chaotic(s: &Sample) -> bool {
    s.motion == "chaotic"
}

/// The evenly spread samples of a danger zone, then its chaotic windows' edges by bisection.
fn sample_zone(model: &Model, z: &mut Zone, sampling: Sampling) -> Result<()> {
    let n = sampling.samples;
    for j in 0..n {
        let omega = z.from + (j as f64 + 0.5) / n as f64 * (z.to - z.from);
        z.samples.push(sample_at(model, omega, sampling.settings)?);
    }
    if !z.samples.iter().any(chaotic) {
        return Ok(());
    }
    // The sequence zone edge, samples, zone edge: each change of chaoticity is bisected.
    let mut marks: Vec<(f64, bool)> = vec![(z.from, false)];
    marks.extend(z.samples.iter().map(|s| (s.omega, chaotic(s))));
    marks.push((z.to, false));
    let mut edges: Vec<[f64; 2]> = Vec::new();
    for w in marks.windows(2) {
        let ((mut a, ca), (mut b, cb)) = (w[0], w[1]);
        if ca == cb {
            continue;
        }
        while b - a > sampling.resolution {
            let m = 0.5 * (a + b);
            let s = sample_at(model, m, sampling.settings)?;
            log::info!("chaotic window edge in [{a}, {b}]: {} at {m}", s.motion);
            if chaotic(&s) == ca {
                a = m;
            } else {
                b = m;
            }
            z.samples.push(s);
        }
        edges.push([a, b]);
    }
    // Edges alternate: into chaos, out of it.
    z.windows = edges
        .chunks(2)
        .map(|e| Window {
            from: e[0],
            to: e[1],
        })
        .collect();
    z.samples.sort_by(|x, y| x.omega.total_cmp(&y.omega));
    Ok(())
}
