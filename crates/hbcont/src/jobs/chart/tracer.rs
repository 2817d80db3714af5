//! The tracer of the chart's curves: one curve from a start, both ways, with its tests.

use super::*;

/// What every curve of one chart shares.
#[derive(Clone)]
pub(super) struct Tracer<'a> {
    pub(super) req: &'a super::Plan,
    pub(super) build: cont::branches::Rebuild<hb_core::models::Model>,
    /// The model's value of the parameter.
    pub(super) value: f64,
    /// The curves' continuation settings.
    pub(super) settings: cont::engine::Settings,
    /// The diagram's Omega scale.
    pub(super) omega_scale: f64,
    pub(super) stability: StabilitySettings,
    pub(super) window: (f64, f64),
    pub(super) p_scale: f64,
    pub(super) marks: Vec<f64>,
    pub(super) report: Report<'a>,
}

/// Where a curve starts: a special point of the diagram with its orbit.
#[derive(Clone, Copy)]
pub(super) struct Start<'a> {
    pub(super) special: &'a str,
    /// The orbit's period.
    pub(super) period: usize,
    pub(super) hb: &'a HarmonicBalance<hb_core::models::Model>,
    pub(super) u: &'a [f64],
    pub(super) omega: f64,
}

/// The curves and the special points whose curve did not start, with the reason.
pub(super) type Curves = (Vec<Curve>, Vec<(String, String)>);

/// What became of one special point of the diagram.
pub(super) enum Traced {
    /// A new curve through it.
    New(Box<Curve>),
    /// It lies on the group's curve with this index.
    On(usize),
    /// Its curve did not start, for this reason.
    Failed(String),
}

impl Tracer<'_> {
    /// The curves of one group of special points (one kind and period), in order.
    pub(super) fn group(
        &self,
        base: &Computed,
        kind: CurveKind,
        period: usize,
        members: &[usize],
    ) -> Result<Vec<(usize, Traced)>> {
        let tol = 1e-4 * (self.window.1 - self.window.0);
        let mut curves: Vec<Curve> = Vec::new();
        let mut out = Vec::new();
        for &i in members {
            let s = &base.diagram.specials[i];
            if let Some(k) = curves.iter().position(|c| c.passes(s.special.omega, tol)) {
                out.push((i, Traced::On(k)));
                continue;
            }
            let b = base
                .diagram
                .branches
                .iter()
                .find(|b| b.id == s.branch)
                .expect("the special point's branch");
            let hb =
                HarmonicBalance::new(base.loaded.model.clone(), period, b.branch.discretisation)?;
            let (u, omega) = (&s.special.at.point.u, s.special.omega);
            let started = std::time::Instant::now();
            // Named by its special point until the chart numbers its curves.
            let label = s.id.clone();
            let start = Start {
                special: &s.id,
                period,
                hb: &hb,
                u,
                omega,
            };
            let curve = if kind == CurveKind::Fold {
                self.fold_curve(label, &start)?
            } else {
                self.floquet_curve(label, kind, &start)
            };
            match curve {
                Ok(c) => {
                    log::info!(
                        "the curve through {}: {} points in {:.1} s",
                        s.id,
                        c.points.len(),
                        started.elapsed().as_secs_f64()
                    );
                    curves.push(c.clone());
                    out.push((i, Traced::New(Box::new(c))));
                }
                Err(reason) => {
                    log::warn!("{reason}");
                    out.push((i, Traced::Failed(reason)));
                }
            }
        }
        Ok(out)
    }

    /// The codimension-2 points of a curve of `kind` (orbits of `hb`'s period and
    /// discretisation) with their critical multipliers: its turning points, resonances (and
    /// fold-flips), degenerate period doublings of the orbits of half the period (where a fold
    /// curve of period-2 orbits ends) and corners, in that order.
    ///
    /// # Errors
    /// A model that does not rebuild, or multipliers that fail.
    pub(super) fn codim2(
        &self,
        hb: &HarmonicBalance<hb_core::models::Model>,
        kind: CurveKind,
        turning: &[TurningPoint],
        resonances: &[Resonance],
        corners: &[Corner],
        halved: &[TurningPoint],
    ) -> Result<Vec<Codim2>> {
        let mut hb_at = hb.clone();
        let mut point = |what: Codim2Kind,
                         omega: f64,
                         p: f64,
                         located: bool,
                         orbit: &[f64],
                         switching: Option<[usize; 2]>| {
            let multipliers = if orbit.is_empty() {
                Vec::new()
            } else {
                hb_at.set_system((self.build)(p)?);
                let o = hb_core::newton::orbit(&hb_at, orbit, omega);
                let st =
                    orbit_stability(hb_at.system(), &o, &self.stability).with_context(|| {
                        format!(
                            "multipliers at the {} point at {} = {p}",
                            what.label(),
                            self.req.param
                        )
                    })?;
                critical(&st.multipliers, kind, what)
            };
            Ok::<_, crate::error::Error>(Codim2 {
                kind: what,
                omega,
                parameter: p,
                located,
                multipliers,
                switching,
            })
        };
        let mut out = Vec::new();
        for t in turning {
            out.push(point(
                Codim2Kind::Turning,
                t.omega,
                t.parameter,
                t.located,
                &t.orbit,
                None,
            )?);
        }
        for r in resonances {
            let what = if r.order == 0 {
                Codim2Kind::FoldFlip
            } else {
                Codim2Kind::Resonance(r.order)
            };
            out.push(point(
                what,
                r.omega,
                r.parameter,
                r.located,
                &r.orbit,
                None,
            )?);
        }
        for h in halved {
            out.push(point(
                Codim2Kind::DegeneratePd,
                h.omega,
                h.parameter,
                h.located,
                &h.orbit,
                None,
            )?);
        }
        for c in corners {
            out.push(point(
                Codim2Kind::Corner,
                c.omega,
                c.parameter,
                false,
                &c.orbit,
                c.switching,
            )?);
        }
        Ok(out)
    }

    /// The parameter values at which a curve gets a point exactly: the requested marks and
    /// the tracer's own value (where the group's later special points are matched against
    /// the curve's exact crossings).
    pub(super) fn curve_marks(&self) -> Vec<f64> {
        let mut marks = self.marks.clone();
        if !marks.contains(&self.value) {
            marks.push(self.value);
        }
        marks
    }

    /// The curve's marked points without those at the tracer's value that were not asked
    /// for, and the curve's crossings of that value: its start `omega`, its points located
    /// exactly there, and, where such a location failed, the crossings of `path` (`(p,
    /// Omega)`) interpolated between its points.
    pub(super) fn split_crossings(
        &self,
        marked: Vec<Point>,
        omega: f64,
        path: &[(f64, f64)],
    ) -> (Vec<Point>, Vec<f64>) {
        let at_value =
            |q: &Point| (q.parameter - self.value).abs() <= 1e-9 * self.value.abs().max(1.0);
        let mut crossings = vec![omega];
        crossings.extend(marked.iter().filter(|q| at_value(q)).map(|q| q.omega));
        crossings.extend(crossings_of(path, self.value));
        let asked = self
            .marks
            .iter()
            .any(|m| (m - self.value).abs() <= 1e-9 * self.value.abs().max(1.0));
        let marked = if asked {
            marked
        } else {
            marked.into_iter().filter(|q| !at_value(q)).collect()
        };
        (marked, crossings)
    }

    pub(super) fn what(kind: CurveKind, special: &str, omega: f64) -> String {
        format!(
            "the {} curve through {special} at Omega = {omega}",
            kind.label()
        )
    }

    /// The PD or NS curve through the special point `special` (orbit `u` at `omega`) on the
    /// zero set of the Floquet test function `branches` locates on; `Err` with the reason when
    /// it does not start.
    pub(super) fn floquet_curve(
        &self,
        id: String,
        kind: CurveKind,
        start: &Start,
    ) -> Result<Curve, String> {
        let Start {
            special,
            period,
            hb,
            u,
            omega,
        } = *start;
        let (pmin, pmax) = self.req.range;
        let condition = if kind == CurveKind::PeriodDoubling {
            FloquetCondition::PeriodDoubling
        } else {
            FloquetCondition::NeimarkSacker
        };
        let marks = self.curve_marks();
        let [down, up]: [HalfCurve; 2] = both_ways(
            |dir| {
                let problem = FloquetCurve::new(
                    condition,
                    hb.clone(),
                    self.build.clone(),
                    self.value,
                    self.value.abs().max(pmax - pmin),
                    1e-3 * self.omega_scale,
                    u,
                    self.stability,
                )?;
                let mut fs = self.settings;
                fs.u_scale = self.omega_scale;
                fs.tolerance = 1e-9;
                // Each step is a few Newton solves and Floquet analyses: a bounded budget.
                fs.max_steps = 200;
                fs.ds_min = 1e-5;
                fs.max_corrector_iterations = 8;
                trace(
                    problem,
                    u,
                    omega,
                    self.value,
                    dir,
                    fs,
                    self.window,
                    1e-7 * self.p_scale,
                    &marks,
                    None,
                    &mut |p, w| (self.report)(&id, p, w),
                )
            },
            || Self::what(kind, special, omega),
        )?;
        let conv = |p: &cont::codim2::CurvePoint| Point {
            omega: p.omega,
            parameter: p.parameter,
            multiplier: p
                .critical
                .map_or(Complex::new(f64::NAN, f64::NAN), |c| c.multiplier),
        };
        let points: Vec<Point> = joined(&down.points, &up.points, true)
            .iter()
            .map(conv)
            .collect();
        let marked: Vec<Point> = joined(&down.marked, &up.marked, false)
            .iter()
            .map(conv)
            .collect();
        let path: Vec<(f64, f64)> = points.iter().map(|p| (p.parameter, p.omega)).collect();
        let (marked, crossings) = self.split_crossings(marked, omega, &path);
        let turning = joined(&down.turning, &up.turning, false);
        let resonances = joined(&down.resonances, &up.resonances, false);
        let corners = joined(&down.corners, &up.corners, false);
        let codim2 = self
            .codim2(hb, kind, &turning, &resonances, &corners, &[])
            .map_err(|e| format!("{}: {e:#}", Self::what(kind, special, omega)))?;
        Ok(Curve {
            id,
            kind,
            period,
            through: vec![special.to_string()],
            start: (self.value, omega),
            points,
            turning,
            resonances,
            corners,
            codim2,
            ends: [down.end, up.end],
            crossings,
            marked,
        })
    }

    /// The fold curve through the special point `special` on the balance's minimally
    /// augmented system, with every point's multipliers and the fold-flip points; the outer
    /// `Err` is fatal (multipliers that fail), the inner one the reason it did not start.
    pub(super) fn fold_curve(&self, id: String, start: &Start) -> Result<Result<Curve, String>> {
        let Start {
            special,
            period,
            hb,
            u,
            omega,
        } = *start;
        let kind = CurveKind::Fold;
        let (pmin, pmax) = self.req.range;
        let marks = self.curve_marks();
        // The multipliers of every point, computed once by the tests as the curve is traced:
        // `(p, Omega)` bits -> (the multiplier nearest +1, the tests).
        type Analysed = std::collections::HashMap<(u64, u64), (Complex<f64>, FoldTests)>;
        let analysed: std::sync::Mutex<Analysed> = Default::default();
        let analyse = |hb_at: &mut HarmonicBalance<hb_core::models::Model>,
                       p: f64,
                       w: f64,
                       u: &[f64]|
         -> Result<(Complex<f64>, FoldTests)> {
            if let Some(found) = analysed
                .lock()
                .ok()
                .and_then(|m| m.get(&(p.to_bits(), w.to_bits())).copied())
            {
                return Ok(found);
            }
            hb_at.set_system((self.build)(p)?);
            let orbit = hb_core::newton::orbit(hb_at, u, w);
            let st = orbit_stability(hb_at.system(), &orbit, &self.stability)
                .with_context(|| format!("multipliers on {id} at {} = {p}", self.req.param))?;
            let values = &st.multipliers.values;
            let multiplier = cont::branches::critical(SpecialKind::Fold, &st.multipliers);
            // det(M + I): changes sign where a real multiplier crosses -1 (a fold-flip point
            // when it happens on a fold curve).
            let pd_test = cont::branches::det_m_plus_i(values);
            // The product of the two multipliers nearest +1, less 1: on a fold curve (one of
            // them +1) it changes sign where the other crosses +1 too, a 1:1 resonance (a
            // double +1, where an NS curve ends), and where the next nearest merely changes.
            let pair = nearest_two(values, 1.0).unwrap_or([Complex::new(f64::NAN, 0.0); 2]);
            let tests = FoldTests {
                flip: pd_test,
                double: cont::codim2::pair_product_less_one(&pair),
                pair,
            };
            if let Ok(mut m) = analysed.lock() {
                m.insert((p.to_bits(), w.to_bits()), (multiplier, tests));
            }
            Ok((multiplier, tests))
        };
        let traced = both_ways(
            |dir| {
                let mut hb_t = hb.clone();
                let mut flip_test = |p: f64, w: f64, u: &[f64]| {
                    analyse(&mut hb_t, p, w, u)
                        .ok()
                        .map(|(_, t)| vec![t.flip, t.double])
                };
                let problem = CurveProblem::new(
                    kind,
                    hb.clone(),
                    self.build.clone(),
                    self.value,
                    self.value.abs().max(pmax - pmin),
                    u,
                    omega,
                    self.settings.u_scale,
                    self.omega_scale,
                )?;
                trace(
                    problem,
                    u,
                    omega,
                    self.value,
                    dir,
                    self.settings,
                    self.window,
                    1e-7 * self.p_scale,
                    &marks,
                    Some(&mut flip_test),
                    &mut |p, w| (self.report)(&id, p, w),
                )
            },
            || Self::what(kind, special, omega),
        );
        let [down, up]: [HalfCurve; 2] = match traced {
            Ok(h) => h,
            Err(reason) => return Ok(Err(reason)),
        };
        let pts = joined(&down.points, &up.points, true);
        let mut hb_at = hb.clone();
        let mut with_multiplier = |p: &cont::codim2::CurvePoint| -> Result<Point> {
            let (multiplier, _) = analyse(&mut hb_at, p.parameter, p.omega, &p.u)?;
            Ok(Point {
                omega: p.omega,
                parameter: p.parameter,
                multiplier,
            })
        };
        let points = pts
            .iter()
            .map(&mut with_multiplier)
            .collect::<Result<Vec<_>>>()?;
        let marked = joined(&down.marked, &up.marked, false)
            .iter()
            .map(&mut with_multiplier)
            .collect::<Result<Vec<_>>>()?;
        let path: Vec<(f64, f64)> = pts.iter().map(|p| (p.parameter, p.omega)).collect();
        let (marked, crossings) = self.split_crossings(marked, omega, &path);
        // Fold-flips (order 0) and 1:1 resonances, where the pair nearest +1 is a double +1.
        let mut fold_flips: Vec<Resonance> = Vec::new();
        for c in joined(&down.sign_changes, &up.sign_changes, false) {
            let f = c.at;
            if c.test == 1 {
                let (_, t) = analyse(&mut hb_at, f.parameter, f.omega, &f.orbit)?;
                if !t.pair.iter().all(|m| (m - 1.0).norm() < DOUBLE) {
                    continue;
                }
            }
            fold_flips.push(Resonance {
                order: c.test as u32,
                parameter: f.parameter,
                omega: f.omega,
                located: f.located,
                orbit: f.orbit,
            });
        }
        let turning = joined(&down.turning, &up.turning, false);
        let halved: Vec<TurningPoint> = [&down.halved, &up.halved]
            .into_iter()
            .flatten()
            .cloned()
            .collect();
        let codim2 = self.codim2(hb, kind, &turning, &fold_flips, &[], &halved)?;
        Ok(Ok(Curve {
            id,
            kind,
            period,
            through: vec![special.to_string()],
            start: (self.value, omega),
            points,
            turning,
            corners: Vec::new(),
            codim2,
            ends: [down.end, up.end],
            crossings,
            marked,
            resonances: fold_flips,
        }))
    }
}
