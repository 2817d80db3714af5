//! `branches`' plots: the peaks and the leading multiplier against the parameter, the danger
//! zones shaded.

use super::*;

/// Plots of the diagram.
/// How a model's dof is drawn: a scale and a unit label. The six-field bearing file is in SI
/// units (metres, drawn in µm); a model file states no units, so its values are drawn scaled
/// by a power of 1000 that brings them between 0.1 and 1000, which the label states.
fn dof_axis(c: &Computed, values: impl Iterator<Item = f64>) -> (f64, String) {
    if hb_core::models::file::is_bearing_file(&c.loaded.value) {
        return (1e6, "µm".into());
    }
    let m = values.fold(0.0_f64, |m, v| m.max(v.abs()));
    if !(m > 0.0 && m.is_finite()) {
        return (1.0, String::new());
    }
    let k = (m.log10() / 3.0).floor() as i32;
    if k == 0 {
        (1.0, String::new())
    } else {
        (10f64.powi(-3 * k), format!("× 1e{}", 3 * k))
    }
}

/// The bands shaded behind the branches: the danger zones (no stable HB orbit) and, inside
/// them, the chaotic windows found in the time domain (`--zones`).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Band {
    Danger,
    Chaotic,
}

fn bands(zones: &[Zone]) -> Vec<(f64, f64, Band)> {
    let mut out = Vec::new();
    for z in zones.iter().filter(|z| z.stable.is_empty()) {
        out.push((z.from, z.to, Band::Danger));
        // A window drawn over its edges' brackets' midpoints.
        out.extend(z.windows.iter().map(|w| {
            (
                0.5 * (w.from[0] + w.from[1]),
                0.5 * (w.to[0] + w.to[1]),
                Band::Chaotic,
            )
        }));
    }
    out
}

/// The diagram's plots, `peaks` and `multipliers` (SVG and PNG), staged into `dir`.
///
/// # Errors
/// A drawing failure.
pub fn diagram_plots(
    staging: &Staging,
    dir: &Path,
    c: &Computed,
    dof: usize,
    zones: &[Zone],
) -> Result<()> {
    let bands = bands(zones);
    let dof_name = &c.loaded.model.dofs[dof];
    // Every peak once, on both cores (the scan by an inverse FFT, `Orbit::extremes`).
    let peaks_of = |points: &[(&cont::branches::BranchPoint, bool)]| -> Vec<f64> {
        use rayon::prelude::*;
        points
            .par_iter()
            .map(|(p, _)| p.orbit.extremes()[dof].1)
            .collect()
    };
    // The branches' points with their located special points slotted in, so that the
    // stable/unstable changes fall where they are (marked false).
    let slotted: Vec<Vec<(&cont::branches::BranchPoint, bool)>> = c
        .diagram
        .branches
        .iter()
        .map(|b| {
            let mut pts = Vec::new();
            for (i, p) in b.branch.points.iter().enumerate() {
                pts.push((p, true));
                let mut here: Vec<&cont::branches::SpecialPoint> =
                    b.branch.specials.iter().filter(|s| s.after == i).collect();
                here.sort_by(|x, y| x.at.point.arclength.total_cmp(&y.at.point.arclength));
                pts.extend(here.into_iter().map(|s| (&s.at, false)));
            }
            pts
        })
        .collect();
    let slotted_peaks: Vec<Vec<f64>> = slotted.iter().map(|pts| peaks_of(pts)).collect();
    let special_points: Vec<(&cont::branches::BranchPoint, bool)> = c
        .diagram
        .specials
        .iter()
        .map(|s| (&s.special.at, false))
        .collect();
    let special_peaks = peaks_of(&special_points);
    // The axis from the branches' own points (not the slotted special points).
    let (scale, unit) = dof_axis(
        c,
        slotted
            .iter()
            .zip(&slotted_peaks)
            .flat_map(|(pts, peaks)| pts.iter().zip(peaks).filter(|(p, _)| p.1).map(|(_, v)| *v)),
    );
    let series: Vec<(String, Track, Track)> = c
        .diagram
        .branches
        .iter()
        .zip(&slotted)
        .zip(&slotted_peaks)
        .map(|((b, pts), peak)| {
            let peaks = pts
                .iter()
                .zip(peak)
                .map(|((p, _), v)| (p.parameter(), v * scale, p.stability.stable()))
                .collect();
            let lead = pts
                .iter()
                .map(|(p, _)| {
                    (
                        p.parameter(),
                        p.stability.multipliers.leading().norm(),
                        p.stability.stable(),
                    )
                })
                .collect();
            (b.id.clone(), peaks, lead)
        })
        .collect();
    let specials: Vec<(String, f64, f64, &'static str)> = c
        .diagram
        .specials
        .iter()
        .zip(&special_peaks)
        .map(|(s, v)| {
            (
                s.id.clone(),
                s.special.parameter,
                v * scale,
                s.special.kind.label(),
            )
        })
        .collect();
    let (wmin, wmax) = (c.settings.cont.lambda_min, c.settings.cont.lambda_max);
    let name = if c.loaded.model.name.is_empty() {
        "model"
    } else {
        c.loaded.model.name.as_str()
    };
    let title = format!("{name}, {} preset", c.preset.name());
    let xlabel = parameter_label(c);
    let ylabel = if unit.is_empty() {
        format!("peak of {dof_name}")
    } else {
        format!("peak of {dof_name} ({unit})")
    };
    // The two plots (each as SVG and PNG) on both cores.
    let (peaks, multipliers) = rayon::join(
        || {
            both!(staging, dir, "peaks", |root| {
                let (lo, hi) = series
                    .iter()
                    .flat_map(|s| s.1.iter().map(|p| p.1))
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    });
                let pad = 0.05 * (hi - lo).max(1e-3);
                draw_branches(
                    &root,
                    &title,
                    &xlabel,
                    &ylabel,
                    (wmin, wmax),
                    (lo - pad, hi + pad),
                    &series
                        .iter()
                        .map(|s| (s.0.clone(), s.1.clone()))
                        .collect::<Vec<_>>(),
                    &specials,
                    None,
                    &bands,
                )
            })
        },
        || {
            both!(staging, dir, "multipliers", |root| {
                let hi = series
                    .iter()
                    .flat_map(|s| s.2.iter().map(|p| p.1))
                    .fold(1.1_f64, f64::max);
                draw_branches(
                    &root,
                    &title,
                    &xlabel,
                    "|leading Floquet multiplier| over the orbit's period",
                    (wmin, wmax),
                    (0.0, hi * 1.05),
                    &series
                        .iter()
                        .map(|s| (s.0.clone(), s.2.clone()))
                        .collect::<Vec<_>>(),
                    &[],
                    Some(1.0),
                    &bands,
                )
            })
        },
    );
    peaks.and(multipliers)
}

#[allow(clippy::too_many_arguments)]
fn draw_branches<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    xr: (f64, f64),
    yr: (f64, f64),
    series: &[(String, Track)],
    specials: &[(String, f64, f64, &'static str)],
    level: Option<f64>,
    bands: &[(f64, f64, Band)],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| drawing!("plot: {e:?}");
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(e)?;
    mesh!(chart, xlabel, ylabel);
    for (band, label) in [
        (Band::Danger, "no stable HB orbit (danger zone)"),
        (Band::Chaotic, "chaotic in the time domain"),
    ] {
        let fill = RED.mix(if band == Band::Danger { 0.12 } else { 0.3 });
        let rects: Vec<_> = bands
            .iter()
            .filter(|b| b.2 == band)
            .map(|b| Rectangle::new([(b.0, yr.0), (b.1, yr.1)], fill.filled()))
            .collect();
        if rects.is_empty() {
            continue;
        }
        chart
            .draw_series(rects)
            .map_err(e)?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], fill.filled()));
    }
    if let Some(l) = level {
        chart
            .draw_series(LineSeries::new(
                [(xr.0, l), (xr.1, l)],
                BLACK.mix(0.5).stroke_width(1),
            ))
            .map_err(e)?
            .label("unit circle")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.5)));
    }
    for (i, (id, pts)) in series.iter().enumerate() {
        let col = colour(i);
        for (j, (stable, run)) in runs(pts).into_iter().enumerate() {
            let style = col.stroke_width(2);
            let drawn = if stable {
                chart.draw_series(LineSeries::new(run, style)).map_err(e)?
            } else {
                chart
                    .draw_series(DashedLineSeries::new(run, 8, 5, style))
                    .map_err(e)?
            };
            if j == 0 {
                drawn
                    .label(format!("{id} (solid: stable, dashed: unstable)"))
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 20, y)], col.stroke_width(2))
                    });
            }
        }
    }
    for (i, (id, w, y, kind)) in specials.iter().enumerate() {
        // Marker by kind, label beside it; labels of close neighbours are stacked downwards.
        let close = specials[..i]
            .iter()
            .filter(|o| {
                (o.1 - w).abs() < 0.04 * (xr.1 - xr.0) && (o.2 - y).abs() < 0.05 * (yr.1 - yr.0)
            })
            .count() as i32;
        let dy = -20 + 16 * close;
        let label = Text::new(
            format!("{id} {w:.2}"),
            (9, dy),
            ("sans-serif", 14).into_font(),
        );
        let at = EmptyElement::at((*w, *y));
        match *kind {
            "pd" => chart
                .draw_series([at + Circle::new((0, 0), 6, BLACK.filled()) + label])
                .map_err(e)?,
            "fold" => chart
                .draw_series([at + TriangleMarker::new((0, 0), 8, BLACK.filled()) + label])
                .map_err(e)?,
            "ns" => chart
                .draw_series([at + Rectangle::new([(-5, -5), (5, 5)], BLACK.filled()) + label])
                .map_err(e)?,
            _ => chart
                .draw_series([at + Cross::new((0, 0), 6, BLACK.stroke_width(2)) + label])
                .map_err(e)?,
        };
    }
    // Legend entries for the markers.
    for (name, kind) in [
        ("period doubling (pd)", 0),
        ("fold", 1),
        ("Neimark-Sacker (ns)", 2),
    ] {
        if specials.iter().any(|s| s.3 == ["pd", "fold", "ns"][kind]) {
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(e)?
                .label(name)
                .legend(move |(x, y)| -> DynElement<'static, DB, (i32, i32)> {
                    match kind {
                        0 => Circle::new((x + 10, y), 5, BLACK.filled()).into_dyn(),
                        1 => TriangleMarker::new((x + 10, y), 6, BLACK.filled()).into_dyn(),
                        _ => Rectangle::new([(x + 6, y - 4), (x + 14, y + 4)], BLACK.filled())
                            .into_dyn(),
                    }
                });
        }
    }
    legend!(chart);
    Ok(())
}
