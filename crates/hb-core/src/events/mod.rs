//! The contact-aware AFT: Fourier coefficients of a non-smooth force computed exactly (to
//! round-off) by quadrature on the pieces between its switching instants.
//!
//! A sampled AFT of a force with a kink (a contact gained or lost, a gap closing) converges only
//! algebraically in the samples `N` (`N^-5/2` for Hertz contact, whose force grows as
//! `(t - t0)^(3/2)`). Here the switching functions of the model ([`System::switching`]) are
//! scanned along the current series and their roots located ([`switching_roots`]); between two
//! roots the force is smooth, and each piece `[a, b]` is integrated by Gauss-Legendre in a
//! variable `u` of `tau = a + (b - a) psi(u)` ([`piece_rule`]) whose map is quadratic at both
//! ends: `(tau - a)^(3/2)` becomes `u^3` times a smooth function, `(tau - a)` becomes `u^2`,
//! so the integrand is smooth and the rule converges spectrally. Over most of the piece the
//! map undoes Gauss-Legendre's clustering towards the ends, so that the nodes are nearly
//! evenly spaced in `tau` where the oscillating factors `cos m tau` need them; the cubic
//! `u^2 (3 - 2u)` of earlier versions needed 160 nodes where this map needs 100 for the same
//! accuracy (the converged bearing at 500 rad/s: the force's coefficients and the tangents'
//! Galerkin coefficients to round-off, against a rule five times as fine;
//! `tests/events.rs`).
//! The Jacobian's Galerkin coefficients of the tangent use the same nodes. The
//! dependence of the pieces' ends on the unknowns drops out because every force the element
//! library has is continuous at its switching instants (the boundary terms of neighbouring
//! pieces cancel), so the analytic Jacobian is the integral of the tangent alone.
//!
//! Each piece's rule is symmetric about the piece's centre, so the projections and the series
//! at the nodes fold each pair of nodes into an even and an odd part ([`EventPlan`]): half the
//! products. A piece on which the model's force vanishes identically (every ball out of
//! contact, [`FastPaths::vanishes_on`](crate::FastPaths::vanishes_on)) gets no nodes, and a model may evaluate a piece's nodes
//! at once knowing the sign of every switching function there ([`FastPaths::piece_forces`](crate::FastPaths::piece_forces)).
//!
//! The rule on a piece of length `L` (of the period `2 pi`) has
//! `BASE_NODES + ceil(NODES_PER_HARMONIC K L / (2 pi))` nodes rounded up by [`rule_size`],
//! `K = 2H` the highest frequency
//! the Jacobian projects; an orbit without switching is integrated by the trapezoidal rule.

use crate::aft::AftPlan;
use crate::roots::{illinois, End};
use crate::{Layout, System};

/// Nodes per piece that do not depend on its length.
pub const BASE_NODES: usize = 16;
/// Nodes per harmonic of the highest projected frequency and per period.
pub const NODES_PER_HARMONIC: f64 = 2.0;
/// The width of the pieces' map at their ends, `e = (MAP_WIDTH / n)^2` for a rule of `n`
/// nodes ([`piece_rule`]).
pub const MAP_WIDTH: f64 = 12.0;

mod rules;
mod scan;
pub use rules::*;
pub use scan::*;

/// A quadrature of one period `tau in [0, 2 pi)` split at the switching instants of the current
/// orbit: nodes `tau_i`, weights `w_i` (summing to 1, so `sum w_i f(tau_i)` is the mean of `f`).
///
/// Every piece's rule is symmetric about the piece's centre `c`, so its nodes come in pairs
/// `c -+ s_j` of the same weight, and a harmonic splits into the piece's phase and a part even
/// or odd in `s`: `cos m (c -+ s) = cos mc cos ms +- sin mc sin ms`. The sums over a piece are
/// then `A_m = sum w_j (f_+ + f_-) cos m s_j` and `B_m = sum w_j (f_+ - f_-) sin m s_j`, half
/// as many terms as the nodes for both `<f cos m tau>` (`cos mc A_m - sin mc B_m`) and `<f sin
/// m tau>` (`sin mc A_m + cos mc B_m`); a series at the nodes the same way round. The tables
/// hold `cos m s_j`, `sin m s_j` for `m = 0..=2H` (row `m`, one column per pair, so that every
/// sum runs along contiguous memory) and `cos m c`, `sin m c` (one column per piece). The
/// nodes are stored as the pairs' `c - s_j` first, then their `c + s_j` in the same order.
#[derive(Debug, Clone)]
pub struct EventPlan {
    /// Nodes per piece: a base and per harmonic of the highest frequency and per period.
    density: (usize, f64),
    layout: Layout,
    events: Vec<f64>,
    tau: Vec<f64>,
    weight: Vec<f64>,
    /// The pieces' starts and lengths (those given nodes).
    bounds: Vec<(f64, f64)>,
    /// Each piece's pairs (`start..end` of the pair index) and its centre `c` (in `[0, 4
    /// pi)`: a piece that wraps around the period is not split, since the switching functions
    /// are periodic in `tau` only as a set, a ball in a bearing taking the next one's place).
    pieces: Vec<(usize, usize)>,
    centre: Vec<f64>,
    /// The pairs' half-distances `s_j`.
    half: Vec<f64>,
    cos: Vec<f64>,
    sin: Vec<f64>,
    piece_cos: Vec<f64>,
    piece_sin: Vec<f64>,
    /// The scan of the switching functions: a real FFT on `4 max(H, 8)` samples.
    scan: AftPlan,
    scan_q: Vec<f64>,
    table: Vec<f64>,
    q: Vec<f64>,
    /// The current series as an orbit of unit fundamental (`t = tau`), for the roots.
    series: crate::Orbit,
    /// Scratch: up to [`GROUP`] weighted signals, each as its even row `w_j (f_+ + f_-)` and
    /// its odd row `w_j (f_+ - f_-)` (one column per pair), and the pieces where one of them
    /// does not vanish.
    weighted: Vec<f64>,
    live: Vec<usize>,
    /// The phases `phi_i = phase_per_tau tau_i` at the nodes and their sines and cosines (by
    /// [`EventPlan::place`]).
    phi: Vec<f64>,
    phi_sin: Vec<f64>,
    phi_cos: Vec<f64>,
    /// `phase_per_tau` and the sines and cosines of the scan's phases (the library's, as the
    /// model's own would be), kept while `phase_per_tau` stays.
    scan_phases: (f64, Vec<(f64, f64)>),
    /// Rows `0..rows` of the trigonometric tables are built (harmonics `0..=H` by
    /// [`EventPlan::place`], up to `2H` when a Galerkin projection asks).
    rows: usize,
    /// Whether each switching function is positive on each piece (`count` per piece, at its
    /// centre, by [`EventPlan::place`]; empty after [`EventPlan::place_at`]), and scratch for
    /// their values.
    positive: Vec<bool>,
    switching: Vec<f64>,
    root_scratch: RootScratch,
}

/// Signals projected together in one pass over the trigonometric tables ([`EventPlan::to_freq_group`],
/// [`EventPlan::galerkin_group`]) (the tables of a
/// converged orbit, 33 rows of some 50 pairs each, fill the first-level cache; each pass
/// streams them once).
pub const GROUP: usize = 3;

impl EventPlan {
    /// A plan for series of `layout`.
    ///
    /// # Panics
    /// If the layout has no dof or no harmonic.
    pub fn new(layout: Layout) -> Self {
        Self::with_density(layout, BASE_NODES, NODES_PER_HARMONIC)
    }

    /// A plan whose pieces get `base + ceil(per_harmonic K L / (2 pi))` nodes instead of the
    /// defaults' ([`BASE_NODES`], [`NODES_PER_HARMONIC`]): finer rules to check the defaults
    /// against.
    ///
    /// # Panics
    /// If the layout has no dof or no harmonic, or `per_harmonic` is not finite and positive.
    pub fn with_density(layout: Layout, base: usize, per_harmonic: f64) -> Self {
        assert!(
            per_harmonic.is_finite() && per_harmonic > 0.0,
            "nodes per harmonic"
        );
        let scan = 4 * layout.harmonics.max(8);
        Self {
            density: (base, per_harmonic),
            layout,
            events: Vec::new(),
            tau: Vec::new(),
            weight: Vec::new(),
            bounds: Vec::new(),
            pieces: Vec::new(),
            centre: Vec::new(),
            half: Vec::new(),
            cos: Vec::new(),
            sin: Vec::new(),
            piece_cos: Vec::new(),
            piece_sin: Vec::new(),
            scan: AftPlan::new(layout.ndof, layout.harmonics, scan)
                .expect("4 max(H, 8) samples exceed 2H"),
            scan_q: vec![0.0; layout.ndof * scan],
            table: Vec::new(),
            q: vec![0.0; layout.ndof],
            series: crate::Orbit {
                omega: 1.0,
                period: 1,
                layout,
                coeffs: vec![0.0; layout.len()],
                rho: 1.0,
            },
            weighted: Vec::new(),
            live: Vec::new(),
            phi: Vec::new(),
            phi_sin: Vec::new(),
            phi_cos: Vec::new(),
            scan_phases: (f64::NAN, Vec::new()),
            rows: 0,
            positive: Vec::new(),
            switching: Vec::new(),
            root_scratch: RootScratch::default(),
        }
    }

    /// The nodes `tau_i` of the current quadrature (the pairs' `c - s_j`, then their `c + s_j`),
    /// in `[t_0, t_0 + 2 pi)` from the first switching instant `t_0` (in `(0, 2 pi)` without
    /// one).
    pub fn nodes(&self) -> &[f64] {
        &self.tau
    }
    /// The weights of the current quadrature (summing to 1).
    pub fn weights(&self) -> &[f64] {
        &self.weight
    }
    /// The switching instants (in `tau`, sorted) the current quadrature is split at.
    pub fn events(&self) -> &[f64] {
        &self.events
    }
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.tau.len()
    }
    /// Whether there is no node: after [`EventPlan::place`] only where the model's force
    /// vanishes along the whole orbit ([`FastPaths::vanishes_on`](crate::FastPaths::vanishes_on) on every piece).
    pub fn is_empty(&self) -> bool {
        self.tau.is_empty()
    }
    /// Number of pairs of nodes (half the nodes).
    fn pairs(&self) -> usize {
        self.half.len()
    }

    /// Finds the switching instants of `system` along the series `p` (phase
    /// `phi = phase_per_tau tau`) and lays out the nodes and the trigonometric tables.
    pub fn place<S: System>(&mut self, system: &S, p: &[f64], phase_per_tau: f64) {
        let lay = self.layout;
        let (n, bl) = (lay.ndof, lay.block());
        let tau_period = std::f64::consts::TAU;
        let scale = p.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
        let count = system.switching_count();
        let scan = self.scan.samples();
        for d in 0..n {
            self.scan.to_time(
                &p[d * bl..(d + 1) * bl],
                &mut self.scan_q[d * scan..(d + 1) * scan],
            );
        }
        self.table.resize((scan + 1) * count, 0.0);
        let dt = tau_period / scan as f64;
        let phase = |i: usize| phase_per_tau * (i as f64 * dt);
        if self.scan_phases.0.to_bits() != phase_per_tau.to_bits() {
            self.scan_phases = (
                phase_per_tau,
                (0..=scan).map(|i| phase(i).sin_cos()).collect(),
            );
        }
        let fast = system.fast_paths();
        for i in 0..=scan {
            for d in 0..n {
                self.q[d] = self.scan_q[d * scan + i % scan];
            }
            let out = &mut self.table[i * count..(i + 1) * count];
            match fast {
                Some(m) => m.switching_at(phase(i), self.scan_phases.1[i], &self.q, out),
                None => system.switching(phase(i), &self.q, out),
            }
        }
        self.series.coeffs.copy_from_slice(p);
        let (series, q) = (&self.series, &mut self.q);
        let events = &mut self.events;
        roots_into(
            count,
            (tau_period, scan, scale),
            &self.table,
            |tau, out| {
                series.eval_positions(tau, q);
                system.switching(phase_per_tau * tau, q, out);
            },
            &mut self.root_scratch,
            events,
        );
        events.retain(|t| t.is_finite());
        events.sort_by(f64::total_cmp);
        events.dedup_by(|a, b| (*a - *b).abs() <= 1e-14 * tau_period);
        // The signs on each piece, at its centre; the pieces where the model's force and
        // tangents vanish (every contact open) get no nodes.
        self.find_bounds();
        self.switching.resize(count, 0.0);
        self.positive.clear();
        let mut kept = 0;
        for k in 0..self.bounds.len() {
            let (a, len) = self.bounds[k];
            let c = a + 0.5 * len;
            self.series.eval_positions(c, &mut self.q);
            system.switching(phase_per_tau * c, &self.q, &mut self.switching);
            let signs = self.switching.iter().map(|v| *v > 0.0);
            self.positive.extend(signs);
            let at = self.positive.len() - count;
            if fast.is_some_and(|m| m.vanishes_on(&self.positive[at..])) {
                self.positive.truncate(at);
            } else {
                self.bounds[kept] = self.bounds[k];
                kept += 1;
            }
        }
        self.bounds.truncate(kept);
        self.lay_out_nodes();
        let (m, p) = (self.tau.len(), self.pairs());
        self.phi.clear();
        self.phi.extend(self.tau.iter().map(|t| phase_per_tau * t));
        // The sines and cosines of the phases `phase_per_tau (c -+ s)` from those of the
        // pieces' and the pairs' parts (half as many evaluations; the parts' phases in the
        // projections' scratch, free until the next projection).
        let np = self.pieces.len();
        self.phi_sin.resize(m + np, 0.0);
        self.phi_cos.resize(m + np, 0.0);
        let parts = &mut self.weighted[..p + np];
        for (o, s) in parts.iter_mut().zip(self.half.iter().chain(&self.centre)) {
            *o = phase_per_tau * s;
        }
        let (sin, cos) = (&mut self.phi_sin, &mut self.phi_cos);
        crate::trig::sin_cos_slice(parts, &mut sin[m - p..], &mut cos[m - p..]);
        let (sin_minus, sin_rest) = sin.split_at_mut(p);
        let (cos_minus, cos_rest) = cos.split_at_mut(p);
        for (q, &(lo, hi)) in self.pieces.iter().enumerate() {
            let (sc, cc) = (sin_rest[p + q], cos_rest[p + q]);
            for j in lo..hi {
                let (ss, cs) = (sin_rest[j], cos_rest[j]);
                (sin_minus[j], cos_minus[j]) = (sc * cs - cc * ss, cc * cs + sc * ss);
                (sin_rest[j], cos_rest[j]) = (sc * cs + cc * ss, cc * cs - sc * ss);
            }
        }
        self.phi_sin.truncate(m);
        self.phi_cos.truncate(m);
    }

    /// The phases `phi_i` of the nodes, and their sines and cosines (within a few ulps: from
    /// those of the pieces' centres and of the pairs' half-distances, [`crate::trig`]), as of
    /// the last [`EventPlan::place`].
    pub fn phases(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.phi, &self.phi_sin, &self.phi_cos)
    }

    /// Uses the given switching instants (sorted, in `[0, 2 pi)`) instead of locating them.
    pub fn place_at(&mut self, events: &[f64]) {
        self.events.clear();
        self.events.extend_from_slice(events);
        self.positive.clear();
        self.find_bounds();
        self.lay_out_nodes();
    }

    /// Number of pieces (one without switching instants).
    pub fn piece_count(&self) -> usize {
        self.pieces.len()
    }

    /// Piece `k`: the indices of its nodes (the pairs' `c - s_j`, and their `c + s_j`) and,
    /// after [`EventPlan::place`], whether each switching function is positive on it.
    pub fn piece(&self, k: usize) -> ([std::ops::Range<usize>; 2], Option<&[bool]>) {
        let ((lo, hi), p) = (self.pieces[k], self.pairs());
        let count = self.switching.len();
        let positive = (!self.positive.is_empty()).then(|| &self.positive[k * count..][..count]);
        ([lo..hi, p + lo..p + hi], positive)
    }

    fn nodes_for(&self, length: f64) -> usize {
        let k = 2 * self.layout.harmonics;
        let (base, per_harmonic) = self.density;
        let n = base + (per_harmonic * k as f64 * length / std::f64::consts::TAU).ceil() as usize;
        rule_size(n)
    }

    /// The pieces' pairs of nodes and the tables' rows `0..=H`.
    /// The pieces between the switching instants, `(start, length)` (the whole period without
    /// one), into `bounds`.
    fn find_bounds(&mut self) {
        let tau_period = std::f64::consts::TAU;
        self.bounds.clear();
        if self.events.is_empty() {
            self.bounds.push((0.0, tau_period));
            return;
        }
        let ne = self.events.len();
        for e in 0..ne {
            let a = self.events[e];
            let b = if e + 1 < ne {
                self.events[e + 1]
            } else {
                self.events[0] + tau_period
            };
            if b - a > 1e-14 * tau_period {
                self.bounds.push((a, b - a));
            }
        }
    }

    /// The nodes of the pieces in `bounds`.
    fn lay_out_nodes(&mut self) {
        let tau_period = std::f64::consts::TAU;
        self.pieces.clear();
        self.centre.clear();
        self.half.clear();
        self.weight.clear();
        for &(a, len) in &self.bounds {
            let start = self.half.len();
            if self.events.is_empty() {
                // Smooth over the whole period: the midpoint rule (spectral for periodic
                // integrands), twice the nodes of a piece as long as the period, in pairs about
                // pi.
                let m = 2 * self.nodes_for(tau_period);
                for j in 0..m / 2 {
                    self.half.push(tau_period * (j as f64 + 0.5) / m as f64);
                    self.weight.push(1.0 / m as f64);
                }
            } else {
                // The rules have an even number of nodes, the first half mirroring the second.
                let rule = shared_rule(self.nodes_for(len));
                let (x, w) = (&rule.0, &rule.1);
                for (&x, &w) in x.iter().zip(w.iter()).take(x.len() / 2) {
                    self.half.push(len * (0.5 - x));
                    self.weight.push(len * w / tau_period);
                }
            }
            self.pieces.push((start, self.half.len()));
            self.centre.push(a + 0.5 * len);
        }
        let p = self.half.len();
        self.weight.extend_from_within(..p);
        self.tau.resize(2 * p, 0.0);
        let (minus, plus) = self.tau.split_at_mut(p);
        for (&(lo, hi), &c) in self.pieces.iter().zip(&self.centre) {
            for j in lo..hi {
                minus[j] = c - self.half[j];
                plus[j] = c + self.half[j];
            }
        }
        let (mm, np) = (2 * self.layout.harmonics + 1, self.pieces.len());
        self.cos.resize(mm * p, 0.0);
        self.sin.resize(mm * p, 0.0);
        self.piece_cos.resize(mm * np, 0.0);
        self.piece_sin.resize(mm * np, 0.0);
        self.weighted.resize(2 * GROUP * p, 0.0);
        for (cos, sin, angles) in [
            (&mut self.cos, &mut self.sin, &self.half),
            (&mut self.piece_cos, &mut self.piece_sin, &self.centre),
        ] {
            let n = angles.len();
            cos[..n].fill(1.0);
            sin[..n].fill(0.0);
            crate::trig::sin_cos_slice(angles, &mut sin[n..2 * n], &mut cos[n..2 * n]);
        }
        self.rows = 2;
        self.build_rows(self.layout.harmonics + 1);
    }

    /// Extends the tables to rows `0..rows`: row `k` from row `k - 1` and row 1 (independent
    /// across columns: vectorised), the same whenever it is built.
    fn build_rows(&mut self, rows: usize) {
        let from = self.rows;
        extend_rows(&mut self.cos, &mut self.sin, self.half.len(), from, rows);
        let np = self.pieces.len();
        extend_rows(&mut self.piece_cos, &mut self.piece_sin, np, from, rows);
        self.rows = self.rows.max(rows);
    }

    fn row(table: &[f64], k: usize, m: usize) -> &[f64] {
        &table[k * m..(k + 1) * m]
    }

    /// The series `coeffs` (one dof, `2H + 1` numbers) at the nodes, into `out`.
    pub fn to_nodes(&self, coeffs: &[f64], out: &mut [f64]) {
        self.series_to_nodes(coeffs, Some(out), None);
    }

    /// `d/dtau` of the series `coeffs` at the nodes, times `scale`, into `out`.
    pub fn derivative_to_nodes(&self, coeffs: &[f64], scale: f64, out: &mut [f64]) {
        self.series_to_nodes(coeffs, None, Some((scale, out)));
    }

    /// Several dofs' series (`coeffs`: blocks of `2H + 1` numbers) at the nodes, into
    /// `positions` (one row of nodes per dof) and, with a `scale`, their `d/dtau` times `scale`
    /// into the second rows: the tables' rows read once for every dof (each value the same as
    /// one dof at a time, [`Self::to_nodes`], [`Self::derivative_to_nodes`]).
    ///
    /// On a piece, `a cos k tau + b sin k tau` at `c -+ s` is `alpha cos ks -+ beta sin ks`
    /// with `alpha = a cos kc + b sin kc`, `beta = b cos kc - a sin kc`: the even sums go to
    /// the first half of a row, the odd ones to the second, and are unfolded at the end.
    pub fn series_to_nodes(
        &self,
        coeffs: &[f64],
        mut positions: Option<&mut [f64]>,
        mut derivatives: Option<(f64, &mut [f64])>,
    ) {
        let (p, bl, np) = (self.pairs(), self.layout.block(), self.pieces.len());
        let m = 2 * p;
        let dofs = coeffs.len() / bl;
        if m == 0 {
            // Every piece dropped (no contact anywhere): no nodes.
            return;
        }
        if let Some(out) = positions.as_deref_mut() {
            for (d, row) in out[..dofs * m].chunks_exact_mut(m).enumerate() {
                row[..p].fill(coeffs[d * bl]);
                row[p..].fill(0.0);
            }
        }
        if let Some((_, out)) = derivatives.as_mut() {
            out[..dofs * m].fill(0.0);
        }
        for k in 1..=self.layout.harmonics {
            let (c, s) = (Self::row(&self.cos, k, p), Self::row(&self.sin, k, p));
            let phase = (
                Self::row(&self.piece_cos, k, np),
                Self::row(&self.piece_sin, k, np),
            );
            for d in 0..dofs {
                let (a, b) = (coeffs[d * bl + 2 * k - 1], coeffs[d * bl + 2 * k]);
                if let Some(out) = positions.as_deref_mut() {
                    let (even, odd) = out[d * m..(d + 1) * m].split_at_mut(p);
                    self.add_folded(phase, (a, b), (c, s), even, odd);
                }
                if let Some((scale, out)) = derivatives.as_mut() {
                    let kf = *scale * k as f64;
                    let (even, odd) = out[d * m..(d + 1) * m].split_at_mut(p);
                    self.add_folded(phase, (kf * b, -kf * a), (c, s), even, odd);
                }
            }
        }
        for out in [positions, derivatives.map(|(_, out)| out)]
            .into_iter()
            .flatten()
        {
            for row in out[..dofs * m].chunks_exact_mut(m) {
                let (minus, plus) = row.split_at_mut(p);
                for (x, y) in minus.iter_mut().zip(plus) {
                    let (e, o) = (*x, *y);
                    (*x, *y) = (e - o, e + o);
                }
            }
        }
    }

    /// One harmonic `(a, b)` of a series, folded on each piece: `alpha cos ks` added to
    /// `even`, `beta sin ks` to `odd`.
    fn add_folded(
        &self,
        (pc, ps): (&[f64], &[f64]),
        (a, b): (f64, f64),
        (c, s): (&[f64], &[f64]),
        even: &mut [f64],
        odd: &mut [f64],
    ) {
        for (q, &(lo, hi)) in self.pieces.iter().enumerate() {
            let (alpha, beta) = (a * pc[q] + b * ps[q], b * pc[q] - a * ps[q]);
            for ((e, o), (c, s)) in even[lo..hi]
                .iter_mut()
                .zip(&mut odd[lo..hi])
                .zip(c[lo..hi].iter().zip(&s[lo..hi]))
            {
                *e += alpha * c;
                *o += beta * s;
            }
        }
    }

    /// The even and odd weighted rows of each signal into its scratch rows.
    fn weigh(&mut self, values: &[&[f64]]) {
        let p = self.pairs();
        self.live.clear();
        if p == 0 {
            return;
        }
        for (rows, v) in self.weighted.chunks_exact_mut(2 * p).zip(values) {
            let (even, odd) = rows.split_at_mut(p);
            let (minus, plus) = v[..2 * p].split_at(p);
            for ((((e, o), a), b), w) in even
                .iter_mut()
                .zip(odd)
                .zip(minus)
                .zip(plus)
                .zip(&self.weight)
            {
                *e = w * (b + a);
                *o = w * (b - a);
            }
        }
        // The pieces where some signal does not vanish (a contact force off contact does):
        // the others add nothing to any sum.
        let rows = &self.weighted[..2 * p * values.len()];
        self.live.extend((0..self.pieces.len()).filter(|&q| {
            let (a, b) = self.pieces[q];
            rows.chunks_exact(p)
                .any(|row| row[a..b].iter().any(|x| *x != 0.0))
        }));
    }

    /// `2 <w cos k tau>` and `2 <w sin k tau>` of the `V` weighted signals in the scratch rows,
    /// for `k` in `ks` (tables built that far), into `put(v, k, cos, sin)`: each piece's even
    /// and odd sums turned by its phase and added up. One signal two harmonics at a time,
    /// several one harmonic at a time (fewer live partial sums: SSE2 has 16 registers).
    fn cos_sin_sums<'a, const V: usize>(
        &'a self,
        ks: std::ops::RangeInclusive<usize>,
        mut put: impl FnMut(usize, usize, f64, f64),
    ) {
        let (p, np) = (self.pairs(), self.pieces.len());
        let even: [&[f64]; V] = std::array::from_fn(|v| &self.weighted[2 * v * p..][..p]);
        let odd: [&[f64]; V] = std::array::from_fn(|v| &self.weighted[(2 * v + 1) * p..][..p]);
        let (lo, hi) = (*ks.start(), *ks.end());
        let (cos, sin) = (&self.cos, &self.sin);
        let turn = |k: usize, q: usize, a: f64, b: f64| {
            let (pc, ps) = (self.piece_cos[k * np + q], self.piece_sin[k * np + q]);
            (pc * a - ps * b, ps * a + pc * b)
        };
        let mut k = lo;
        if V == 1 {
            while k < hi {
                let (mut c0, mut s0, mut c1, mut s1) = (0.0, 0.0, 0.0, 0.0);
                for &q in &self.live {
                    let (a, b) = self.pieces[q];
                    let rows = |t: &'a [f64], k: usize| &Self::row(t, k, p)[a..b];
                    let [[e0, e1]] = dots([&even[0][a..b]], [rows(cos, k), rows(cos, k + 1)]);
                    let [[o0, o1]] = dots([&odd[0][a..b]], [rows(sin, k), rows(sin, k + 1)]);
                    let (x0, y0) = turn(k, q, e0, o0);
                    let (x1, y1) = turn(k + 1, q, e1, o1);
                    (c0, s0, c1, s1) = (c0 + x0, s0 + y0, c1 + x1, s1 + y1);
                }
                put(0, k, 2.0 * c0, 2.0 * s0);
                put(0, k + 1, 2.0 * c1, 2.0 * s1);
                k += 2;
            }
        }
        while k <= hi {
            let (mut c, mut s) = ([0.0; V], [0.0; V]);
            for &q in &self.live {
                let (a, b) = self.pieces[q];
                let e = dots(even.map(|x| &x[a..b]), [&Self::row(cos, k, p)[a..b]]);
                let o = dots(odd.map(|x| &x[a..b]), [&Self::row(sin, k, p)[a..b]]);
                for v in 0..V {
                    let (x, y) = turn(k, q, e[v][0], o[v][0]);
                    (c[v], s[v]) = (c[v] + x, s[v] + y);
                }
            }
            for v in 0..V {
                put(v, k, 2.0 * c[v], 2.0 * s[v]);
            }
            k += 1;
        }
    }

    /// [`Self::cos_sin_sums`] for 1 to [`GROUP`] signals.
    fn group_sums(
        &self,
        signals: usize,
        ks: std::ops::RangeInclusive<usize>,
        put: impl FnMut(usize, usize, f64, f64),
    ) {
        match signals {
            1 => self.cos_sin_sums::<1>(ks, put),
            2 => self.cos_sin_sums::<2>(ks, put),
            3 => self.cos_sin_sums::<3>(ks, put),
            _ => unreachable!("groups of 1 to {GROUP} signals"),
        }
    }

    /// Fourier coefficients of harmonics `0..H` of `values` (at the nodes), in the layout's
    /// convention (mean; `2 <f cos>`, `2 <f sin>`), into `coeffs`.
    pub fn to_freq(&mut self, values: &[f64], coeffs: &mut [f64]) {
        self.to_freq_many(&[values], &mut [coeffs]);
    }

    /// [`Self::to_freq`] of several signals, projected three at a time in one pass over
    /// the tables (the same numbers as one at a time).
    pub fn to_freq_many(&mut self, values: &[&[f64]], coeffs: &mut [&mut [f64]]) {
        assert_eq!(values.len(), coeffs.len(), "one output per signal");
        for (values, coeffs) in values.chunks(GROUP).zip(coeffs.chunks_mut(GROUP)) {
            self.to_freq_group(values, |v, i, x| coeffs[v][i] = x);
        }
    }

    /// [`Self::to_freq`] of up to [`GROUP`] signals in one pass over the tables, coefficient
    /// `i` (layout order) of signal `v` into `put(v, i, value)`.
    ///
    /// # Panics
    /// If there are more than [`GROUP`] signals.
    pub fn to_freq_group(&mut self, values: &[&[f64]], mut put: impl FnMut(usize, usize, f64)) {
        assert!(values.len() <= GROUP, "at most {GROUP} signals");
        let p = self.pairs();
        self.weigh(values);
        for v in 0..values.len() {
            put(v, 0, self.weighted[2 * v * p..][..p].iter().sum());
        }
        self.group_sums(values.len(), 1..=self.layout.harmonics, |v, k, c, s| {
            put(v, 2 * k - 1, c);
            put(v, 2 * k, s);
        });
    }

    /// The doubled cosine/sine coefficients `a_m = 2 <K cos m tau>`, `b_m = 2 <K sin m tau>` of
    /// `values` for `m = 0..=2H` (what [`crate::aft::AftPlan::galerkin_coefficients`] gives on
    /// samples).
    pub fn galerkin_coefficients(&mut self, values: &[f64], a: &mut [f64], b: &mut [f64]) {
        self.galerkin_sums(&[values], |_, k, c, s| {
            a[k] = c;
            b[k] = s;
        });
    }

    /// [`Self::galerkin_coefficients`] of several signals, projected three at a time in one
    /// pass over the tables (the same numbers as one at a time): `out[v]` holds signal `v`'s
    /// `a_0..a_2H` and then `b_0..b_2H`.
    pub fn galerkin_many(&mut self, values: &[&[f64]], out: &mut [&mut [f64]]) {
        assert_eq!(values.len(), out.len(), "one output per signal");
        let mm = 2 * self.layout.harmonics + 1;
        self.galerkin_sums(values, |v, k, c, s| {
            out[v][k] = c;
            out[v][mm + k] = s;
        });
    }

    /// `a_m`, `b_m` (`m = 0..=2H`) of each signal into `put(signal, m, a_m, b_m)`.
    fn galerkin_sums(&mut self, values: &[&[f64]], mut put: impl FnMut(usize, usize, f64, f64)) {
        for (g, values) in values.chunks(GROUP).enumerate() {
            self.galerkin_group(values, |v, k, c, s| put(g * GROUP + v, k, c, s));
        }
    }

    /// [`Self::galerkin_coefficients`] of up to [`GROUP`] signals in one pass over the tables,
    /// `a_m`, `b_m` of signal `v` into `put(v, m, a_m, b_m)`.
    ///
    /// # Panics
    /// If there are more than [`GROUP`] signals.
    pub fn galerkin_group(&mut self, values: &[&[f64]], put: impl FnMut(usize, usize, f64, f64)) {
        assert!(values.len() <= GROUP, "at most {GROUP} signals");
        let mm = 2 * self.layout.harmonics + 1;
        self.build_rows(mm);
        self.weigh(values);
        self.group_sums(values.len(), 0..=mm - 1, put);
    }
}

/// Rows `from..to` of the tables `cos k x_j`, `sin k x_j` (`columns` angles `x_j`, rows 0 and
/// 1 given): row `k` from row `k - 1` and row 1.
fn extend_rows(cos: &mut [f64], sin: &mut [f64], columns: usize, from: usize, to: usize) {
    let m = columns;
    for k in from..to {
        let (done_c, rest_c) = cos.split_at_mut(k * m);
        let (done_s, rest_s) = sin.split_at_mut(k * m);
        let (c1, prev_c) = (&done_c[m..2 * m], &done_c[(k - 1) * m..]);
        let (s1, prev_s) = (&done_s[m..2 * m], &done_s[(k - 1) * m..]);
        for ((((oc, os), (pc, ps)), a), b) in rest_c[..m]
            .iter_mut()
            .zip(&mut rest_s[..m])
            .zip(prev_c.iter().zip(prev_s))
            .zip(c1)
            .zip(s1)
        {
            *oc = pc * a - ps * b;
            *os = ps * a + pc * b;
        }
    }
}

/// The dot products of each of `V` vectors `a` with each of `R` rows, each as four partial
/// sums (every fourth term) added pairwise, then the remainder in order: `4 V R` independent
/// chains, so that the additions' latency overlaps, and each row read once for the `V`
/// vectors. A product's bits do not depend on `V`, `R` or the instruction set: the four
/// partial sums are one vector of the `wide` crate (two SSE2 registers on baseline x86-64,
/// one AVX register where the build enables it), which the compiler's own vectorisation of
/// the scalar form did not find (it spilled and shuffled).
fn dots<const V: usize, const R: usize>(a: [&[f64]; V], rows: [&[f64]; R]) -> [[f64; R]; V] {
    let len = a[0].len();
    let n = len / 4 * 4;
    let acc = partial_sums::<V, R>(a.map(|x| &x[..n]), rows.map(|y| &y[..n]));
    let mut out = [[0.0; R]; V];
    for v in 0..V {
        for r in 0..R {
            let c = &acc[v][r];
            let mut s = (c[0] + c[1]) + (c[2] + c[3]);
            for (x, y) in a[v][n..].iter().zip(&rows[r][n..len]) {
                s += x * y;
            }
            out[v][r] = s;
        }
    }
    out
}

/// The four partial sums of [`dots`] over vectors of a length divisible by 4, as vectors of
/// four lanes (`j` the lane of term `4 c + j`).
fn partial_sums<const V: usize, const R: usize>(
    a: [&[f64]; V],
    rows: [&[f64]; R],
) -> [[[f64; 4]; R]; V] {
    use wide::f64x4;
    let quad = |s: &[f64], i: usize| f64x4::new([s[i], s[i + 1], s[i + 2], s[i + 3]]);
    let mut acc = [[f64x4::ZERO; R]; V];
    for c in 0..a[0].len() / 4 {
        let i = 4 * c;
        let y: [f64x4; R] = std::array::from_fn(|r| quad(rows[r], i));
        for v in 0..V {
            let x = quad(a[v], i);
            for r in 0..R {
                acc[v][r] += x * y[r];
            }
        }
    }
    acc.map(|row| row.map(f64x4::to_array))
}

#[cfg(test)]
mod tests;
