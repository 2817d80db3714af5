//! The plots of one orbit (`solve`), a time-domain run (`simulate`) and a sweep (`sweep`).

use super::*;

/// Orbit and spectrum plots of one solution.
/// The two coordinates drawn for a state `(q, q')` of a model with the dof names `names`:
/// the first two dofs, or for a single dof its displacement and velocity; with their labels.
fn plane(names: &[String], si: bool) -> (String, String, f64) {
    let (scale, unit) = if si { (1e6, " (µm)") } else { (1.0, "") };
    if names.len() >= 2 {
        (
            format!("{}{unit}", names[0]),
            format!("{}{unit}", names[1]),
            scale,
        )
    } else {
        let v = if si { " (µm/s)" } else { "" };
        (
            format!("{}{unit}", names[0]),
            format!("{}'{v}", names[0]),
            scale,
        )
    }
}

/// The point drawn for a state: `(q_0, q_1)`, or `(q_0, q_0')` for one dof.
fn plane_point(q: &[f64], qd: &[f64], scale: f64) -> (f64, f64) {
    if q.len() >= 2 {
        (q[0] * scale, q[1] * scale)
    } else {
        (q[0] * scale, qd[0] * scale)
    }
}

/// The orbit in the plane of its first two dofs (or phase plane of one) and its spectrum;
/// `si` draws metres as µm (the bearing file).
pub fn orbit_plots(staging: &mut Staging, orbit: &Orbit, names: &[String], si: bool) -> Result<()> {
    let dir = &staging.target().to_path_buf();
    let n = 2000;
    let nd = orbit.layout.ndof;
    let (xlabel, ylabel, scale) = plane(names, si);
    let (mut q, mut qd) = (vec![0.0; nd], vec![0.0; nd]);
    let pts: Vec<(f64, f64)> = (0..=n)
        .map(|i| {
            orbit.eval(orbit.duration() * i as f64 / n as f64, &mut q, &mut qd);
            plane_point(&q, &qd, scale)
        })
        .collect();
    let title = format!("Period-{} orbit at Ω = {} rad/s", orbit.period, orbit.omega);
    both!(staging, dir, "orbit", |root| {
        root.fill(&WHITE).map_err(|e| drawing!("plot: {e:?}"))?;
        let (x0, x1) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.0), b.max(p.0))
            });
        let (y0, y1) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        let (px, py) = (0.05 * (x1 - x0).max(1e-6), 0.05 * (y1 - y0).max(1e-6));
        let mut chart = ChartBuilder::on(&root)
            .caption(&title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0 - px..x1 + px, y0 - py..y1 + py)
            .map_err(|e| drawing!("plot: {e:?}"))?;
        mesh!(chart, xlabel.as_str(), ylabel.as_str());
        chart
            .draw_series(LineSeries::new(pts.clone(), colour(0).stroke_width(2)))
            .map_err(|e| drawing!("plot: {e:?}"))?;
        chart
            .draw_series([Circle::new(pts[0], 5, colour(1).filled())])
            .map_err(|e| drawing!("plot: {e:?}"))?;
        Ok(())
    })?;
    let h = orbit.layout.harmonics;
    let amp = |d: usize| -> Vec<(f64, f64)> {
        (1..=h)
            .map(|k| {
                let (c, s) = (orbit.cos(d)[k - 1], orbit.sin(d)[k - 1]);
                (k as f64, c.hypot(s).max(1e-18))
            })
            .collect()
    };
    // Every dof's amplitudes (the first eight dofs: a legend stays readable).
    let amps: Vec<(String, Vec<(f64, f64)>)> = names
        .iter()
        .take(8)
        .enumerate()
        .map(|(d, name)| (name.clone(), amp(d)))
        .collect();
    let title = format!(
        "Harmonic amplitudes, period {} at Ω = {} rad/s (ω_f = {:.1} rad/s)",
        orbit.period,
        orbit.omega,
        orbit.omega_f()
    );
    both!(staging, dir, "spectrum", |root| {
        root.fill(&WHITE).map_err(|e| drawing!("plot: {e:?}"))?;
        let all = || amps.iter().flat_map(|a| a.1.iter().map(|p| p.1));
        let lo = all().fold(f64::INFINITY, f64::min);
        let hi = all().fold(f64::NEG_INFINITY, f64::max);
        let mut chart = ChartBuilder::on(&root)
            .caption(&title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(0.0..(h as f64 + 1.0), (lo * 0.5..hi * 2.0).log_scale())
            .map_err(|e| drawing!("plot: {e:?}"))?;
        let unit = if si { "amplitude (m)" } else { "amplitude" };
        mesh!(chart, "harmonic k of ω_f", unit, &|v| format!("{v:.0e}"));
        for (i, (name, a)) in amps.iter().enumerate() {
            let col = colour(i);
            chart
                .draw_series(
                    a.iter()
                        .map(|&(k, v)| Circle::new((k + 0.1 * i as f64, v), 4, col.filled())),
                )
                .map_err(|e| drawing!("plot: {e:?}"))?
                .label(name.as_str())
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, col.filled()));
        }
        legend!(chart);
        Ok(())
    })?;
    Ok(())
}

/// Plots of one time-domain run: `orbit`, `poincare`, `spectrum` (SVG and PNG).
pub fn simulation_plots(
    staging: &mut Staging,
    omega: f64,
    p: &sim::Poincare,
    spectrum: &[(f64, f64)],
    motion: &str,
    names: &[String],
    si: bool,
) -> Result<()> {
    let dir = &staging.target().to_path_buf();
    let n = names.len();
    let (xlabel, ylabel, scale) = plane(names, si);
    // The trace holds positions only: for one dof it is drawn against the sample index's time
    // in periods, otherwise in the plane of the first two dofs.
    let ylabel_trace = if n >= 2 {
        ylabel.clone()
    } else {
        xlabel.clone()
    };
    let xlabel_trace = if n >= 2 {
        xlabel.clone()
    } else {
        "time (periods)".into()
    };
    let per_period = (p.trace.len() / n.max(1)).max(1) as f64 / p.points.len().max(1) as f64;
    let trace: Vec<(f64, f64)> = p
        .trace
        .chunks_exact(n.max(1))
        .enumerate()
        .map(|(i, q)| {
            if n >= 2 {
                (q[0] * scale, q[1] * scale)
            } else {
                (i as f64 / per_period, q[0] * scale)
            }
        })
        .collect();
    let pts: Vec<(f64, f64)> = p
        .points
        .iter()
        .map(|v| plane_point(&v[..n], &v[n..], scale))
        .collect();
    for (stem, title, data, line, (xl, yl)) in [
        (
            "orbit",
            format!("Time-domain orbit at Ω = {omega} rad/s ({motion})"),
            &trace,
            true,
            (xlabel_trace.as_str(), ylabel_trace.as_str()),
        ),
        (
            "poincare",
            format!(
                "Poincaré points once per period of the equations, Ω = {omega} rad/s ({motion})"
            ),
            &pts,
            false,
            (xlabel.as_str(), ylabel.as_str()),
        ),
    ] {
        both!(staging, dir, stem, |root| {
            root.fill(&WHITE).map_err(|e| drawing!("plot: {e:?}"))?;
            let xr = range_of(data.iter().map(|p| p.0));
            let yr = range_of(data.iter().map(|p| p.1));
            let mut chart = ChartBuilder::on(&root)
                .caption(&title, ("sans-serif", 22))
                .margin(16)
                .x_label_area_size(50)
                .y_label_area_size(80)
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
                .map_err(|e| drawing!("plot: {e:?}"))?;
            mesh!(chart, xl, yl);
            if line {
                chart
                    .draw_series(LineSeries::new(data.clone(), colour(0).stroke_width(1)))
                    .map_err(|e| drawing!("plot: {e:?}"))?;
            } else {
                chart
                    .draw_series(data.iter().map(|&q| Circle::new(q, 3, colour(1).filled())))
                    .map_err(|e| drawing!("plot: {e:?}"))?;
            }
            Ok(())
        })?;
    }
    let spec: Vec<(f64, f64)> = spectrum
        .iter()
        .skip(1)
        .map(|&(w, a)| (w / omega, a.max(1e-18)))
        .collect();
    both!(staging, dir, "spectrum", |root| {
        root.fill(&WHITE).map_err(|e| drawing!("plot: {e:?}"))?;
        let hi = spec.iter().map(|p| p.1).fold(1e-18, f64::max);
        let xmax = spec.last().map(|p| p.0).unwrap_or(1.0);
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Amplitude spectrum of x, Ω = {omega} rad/s"),
                ("sans-serif", 22),
            )
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(0.0..xmax, (hi * 1e-9..hi * 2.0).log_scale())
            .map_err(|e| drawing!("plot: {e:?}"))?;
        mesh!(
            chart,
            "frequency / Ω (N_b = ball-passage frequency)",
            "amplitude (m)",
            &|v| format!("{v:.0e}")
        );
        chart
            .draw_series(LineSeries::new(
                spec.iter().map(|&(w, a)| (w, a.max(hi * 1e-9))),
                colour(0).stroke_width(1),
            ))
            .map_err(|e| drawing!("plot: {e:?}"))?;
        Ok(())
    })?;
    Ok(())
}

/// Plots of a sweep: `bifurcation` (Poincaré section of the first dof against Ω, up and
/// down), `lyapunov`, and `overlay` (the sweep with the HB branches' stroboscopic first dof,
/// stable solid dots, unstable hollow). `dof` names the first dof; a six-field bearing file
/// (`bearing`) is labelled in its own terms (cage speed, x in µm once per ball passage).
pub fn sweep_plots(
    staging: &mut Staging,
    dir: &Path,
    (up, down): (&Sweep, &Sweep),
    hb: Option<&Computed>,
    (dof, bearing): (&str, bool),
) -> Result<()> {
    let unit = if bearing { 1e6 } else { 1.0 };
    let (omega_label, y_label, title) = if bearing {
        (
            "cage speed Ω (rad/s)".to_string(),
            "x at ball-passage instants (µm)".to_string(),
            "Brute-force bifurcation diagram (Poincaré x once per ball passage)".to_string(),
        )
    } else {
        (
            "excitation frequency Ω".to_string(),
            format!("{dof} once per excitation period"),
            format!("Brute-force bifurcation diagram (Poincaré section of {dof})"),
        )
    };
    let cloud = |r: &Sweep| -> Vec<(f64, f64)> {
        r.iter()
            .flat_map(|(w, x, _, _, _, _, _)| x.iter().map(move |v| (*w, v * unit)))
            .collect()
    };
    let (cu, cd) = (cloud(up), cloud(down));
    let xr = range_of(up.iter().map(|r| r.0));
    let mut hb_pts: Vec<(f64, f64, bool)> = Vec::new();
    if let Some(c) = hb {
        for b in &c.diagram.branches {
            for p in &b.branch.points {
                let tv = p.orbit.duration() / p.orbit.period as f64;
                let nd = p.orbit.layout.ndof;
                let (mut q, mut qd) = (vec![0.0; nd], vec![0.0; nd]);
                for k in 0..p.orbit.period {
                    p.orbit.eval(k as f64 * tv, &mut q, &mut qd);
                    hb_pts.push((p.omega(), q[0] * unit, p.stability.stable()));
                }
            }
        }
    }
    for (stem, with_hb) in [("bifurcation", false), ("overlay", true)] {
        if with_hb && hb.is_none() {
            continue;
        }
        both!(staging, dir, stem, |root| {
            root.fill(&WHITE).map_err(|e| drawing!("plot: {e:?}"))?;
            let yr = range_of(
                cu.iter()
                    .chain(&cd)
                    .map(|p| p.1)
                    .chain(hb_pts.iter().filter(|_| with_hb).map(|p| p.1)),
            );
            let mut chart = ChartBuilder::on(&root)
                .caption(
                    if with_hb {
                        "Poincaré sections and HB branches"
                    } else {
                        title.as_str()
                    },
                    ("sans-serif", 22),
                )
                .margin(16)
                .x_label_area_size(50)
                .y_label_area_size(80)
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
                .map_err(|e| drawing!("plot: {e:?}"))?;
            mesh!(chart, omega_label.as_str(), y_label.as_str());
            let (c0, c1) = (colour(0), colour(1));
            chart
                .draw_series(cu.iter().map(|&p| Circle::new(p, 1, c0.filled())))
                .map_err(|e| drawing!("plot: {e:?}"))?
                .label("sweep up")
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, c0.filled()));
            chart
                .draw_series(cd.iter().map(|&p| Circle::new(p, 1, c1.filled())))
                .map_err(|e| drawing!("plot: {e:?}"))?
                .label("sweep down")
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, c1.filled()));
            if with_hb {
                chart
                    .draw_series(
                        hb_pts
                            .iter()
                            .filter(|p| p.2)
                            .map(|p| Circle::new((p.0, p.1), 3, BLACK.filled())),
                    )
                    .map_err(|e| drawing!("plot: {e:?}"))?
                    .label("HB, stable")
                    .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.filled()));
                chart
                    .draw_series(
                        hb_pts
                            .iter()
                            .filter(|p| !p.2)
                            .map(|p| Circle::new((p.0, p.1), 3, BLACK.stroke_width(1))),
                    )
                    .map_err(|e| drawing!("plot: {e:?}"))?
                    .label("HB, unstable")
                    .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.stroke_width(1)));
            }
            legend!(chart);
            Ok(())
        })?;
    }
    let lu: Vec<(f64, f64)> = up.iter().map(|r| (r.0, r.2)).collect();
    let ld: Vec<(f64, f64)> = down.iter().map(|r| (r.0, r.2)).collect();
    both!(staging, dir, "lyapunov", |root| {
        root.fill(&WHITE).map_err(|e| drawing!("plot: {e:?}"))?;
        let yr = range_of(lu.iter().chain(&ld).map(|p| p.1).chain([0.0]));
        let mut chart = ChartBuilder::on(&root)
            .caption("Largest Lyapunov exponent", ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| drawing!("plot: {e:?}"))?;
        mesh!(chart, omega_label.as_str(), "λ_max (1/s)");
        chart
            .draw_series(LineSeries::new([(xr.0, 0.0), (xr.1, 0.0)], BLACK.mix(0.5)))
            .map_err(|e| drawing!("plot: {e:?}"))?;
        let (c0, c1) = (colour(0), colour(1));
        chart
            .draw_series(LineSeries::new(lu.clone(), c0.stroke_width(2)))
            .map_err(|e| drawing!("plot: {e:?}"))?
            .label("sweep up")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c0.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(ld.clone(), c1.stroke_width(2)))
            .map_err(|e| drawing!("plot: {e:?}"))?
            .label("sweep down")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c1.stroke_width(2)));
        legend!(chart);
        Ok(())
    })?;
    Ok(())
}
