//! Plots written by the commands themselves: SVG and PNG, text in the embedded DejaVu Sans
//! (no system fonts needed).
//!
//! * `branches`: `peaks.{svg,png}` (peak of x against Omega for every branch, stable solid,
//!   unstable dashed, special points marked and labelled) and `multipliers.{svg,png}` (the
//!   leading multiplier's modulus against Omega, with the unit level); both shade the danger
//!   zones (no stable HB orbit) and, with `--zones`, the chaotic windows inside them.
//! * `solve --plot DIR`: `orbit.{svg,png}` (x-y orbit) and `spectrum.{svg,png}` (harmonic
//!   amplitudes of x and y).

use std::path::Path;
use std::sync::Once;

use crate::error::Result;
use hb_core::Orbit;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::io::Staging;
use crate::jobs::branches::Computed;
use crate::jobs::simulate::Sweep;
use crate::jobs::zones::Zone;

/// A failure to draw or to write a plot (an I/O error of the plotting backend).
macro_rules! drawing {
    ($($arg:tt)*) => {
        $crate::error::Error::new($crate::error::Kind::Io, format!($($arg)*))
    };
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

const SIZE: (u32, u32) = (1000, 640);

/// Draws `$body` (with `$root` bound to the drawing area) into `<dir>/<stem>.svg` and
/// `<dir>/<stem>.png`, each written atomically (a closure cannot be generic over the backend,
/// so the body is expanded once per backend).
macro_rules! both {
    ($staging:expr, $dir:expr, $stem:expr, |$root:ident| $body:block) => {{
        register_font();
        let (staging, dir, stem): (&Staging, &Path, &str) = ($staging, $dir, $stem);
        let mut svg = String::new();
        {
            let $root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            let r: Result<()> = $body;
            r?;
            $root
                .present()
                .map_err(|e| drawing!("drawing {stem}.svg: {e}"))?;
        }
        staging.write(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
        let tmp = staging.temp_for(&dir.join(format!("{stem}.png")))?;
        {
            let $root = BitMapBackend::new(&tmp, SIZE).into_drawing_area();
            let r: Result<()> = $body;
            r?;
            $root
                .present()
                .map_err(|e| drawing!("drawing {stem}.png: {e}"))?;
        }
        Ok::<(), crate::error::Error>(())
    }};
}

/// Axis descriptions, tick labels and grid in the house style.
macro_rules! mesh {
    ($chart:ident, $x:expr, $y:expr $(, $fmt:expr)?) => {
        $chart
            .configure_mesh()
            .x_desc($x)
            .y_desc($y)
            $(.y_label_formatter($fmt))?
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .draw()
            .map_err(|e| drawing!("plot: {e:?}"))?
    };
}

/// The legend box in the house style.
macro_rules! legend {
    ($chart:ident) => {
        $chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| drawing!("plot: {e:?}"))?
    };
}

/// Points `(Omega, value, stable)` of one branch.
type Track = Vec<(f64, f64, bool)>;

fn colour(i: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(140, 86, 75),
    ];
    C[i % C.len()]
}

/// Runs of consecutive points with the same stability: `(stable, points)`.
fn runs(points: &[(f64, f64, bool)]) -> Vec<(bool, Vec<(f64, f64)>)> {
    let mut out: Vec<(bool, Vec<(f64, f64)>)> = Vec::new();
    for &(x, y, s) in points {
        match out.last_mut() {
            Some((st, v)) if *st == s => v.push((x, y)),
            Some((_, v)) => {
                let last = *v.last().expect("non-empty run");
                out.push((s, vec![last, (x, y)]));
            }
            None => out.push((s, vec![(x, y)])),
        }
    }
    out
}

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

/// The label of the continuation parameter's axis.
fn parameter_label(c: &Computed) -> String {
    let unit = c
        .loaded
        .value
        .pointer("/omega/unit")
        .and_then(|u| u.as_str())
        .unwrap_or("rad/s");
    match (&c.param, c.range.omega) {
        (Some(p), Some(w)) => format!("{p} (at Ω = {w} {unit})"),
        _ if hb_core::models::file::is_bearing_file(&c.loaded.value) => {
            "cage speed Ω (rad/s)".into()
        }
        _ => format!("excitation frequency Ω ({unit})"),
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

/// The error-against-cost plot of `convergence --cost`: log-log, one labelled line per series
/// of `(microseconds, relative error)`.
pub fn cost_plot(
    staging: &mut Staging,
    series: &[(String, Vec<(f64, f64)>)],
    omega: f64,
) -> Result<()> {
    let dir = &staging.target().to_path_buf();
    let all = || series.iter().flat_map(|s| s.1.iter());
    let span = |v: &dyn Fn(&(f64, f64)) -> f64| {
        all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(v(p)), b.max(v(p)))
        })
    };
    let ((x0, x1), (y0, y1)) = (span(&|p| p.0), span(&|p| p.1));
    let title = format!("Error against cost at Ω = {omega} rad/s (period 1)");
    both!(staging, dir, "convergence", |root| {
        root.fill(&WHITE).map_err(|e| drawing!("plot: {e:?}"))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(
                (x0 * 0.7..x1 * 1.4).log_scale(),
                (y0 * 0.3..y1 * 3.0).log_scale(),
            )
            .map_err(|e| drawing!("plot: {e:?}"))?;
        mesh!(
            chart,
            "residual + Jacobian (µs)",
            "largest coefficient error / largest coefficient",
            &|v| format!("{v:.0e}")
        );
        for (i, (label, pts)) in series.iter().enumerate() {
            let col = colour(i);
            chart
                .draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))
                .map_err(|e| drawing!("plot: {e:?}"))?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col));
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, col.filled())))
                .map_err(|e| drawing!("plot: {e:?}"))?;
        }
        legend!(chart);
        Ok(())
    })
}

/// Scatter and line helpers shared by the time-domain plots.
fn range_of(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let pad = 0.05 * (hi - lo).max(1e-12 * hi.abs().max(1e-30));
    (lo - pad, hi + pad)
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

/// Plots of a sweep: `bifurcation` (Poincaré x against Ω, up and down), `lyapunov`, and
/// `overlay` (the sweep with the HB branches' stroboscopic x, stable solid dots, unstable hollow).
pub fn sweep_plots(
    staging: &mut Staging,
    dir: &Path,
    up: &Sweep,
    down: &Sweep,
    hb: Option<&Computed>,
) -> Result<()> {
    let cloud = |r: &Sweep| -> Vec<(f64, f64)> {
        r.iter()
            .flat_map(|(w, x, _, _, _, _, _)| x.iter().map(move |v| (*w, v * 1e6)))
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
                    hb_pts.push((p.omega(), q[0] * 1e6, p.stability.stable()));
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
                        "Brute-force bifurcation diagram (Poincaré x once per ball passage)"
                    },
                    ("sans-serif", 22),
                )
                .margin(16)
                .x_label_area_size(50)
                .y_label_area_size(80)
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
                .map_err(|e| drawing!("plot: {e:?}"))?;
            mesh!(
                chart,
                "cage speed Ω (rad/s)",
                "x at ball-passage instants (µm)"
            );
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
        mesh!(chart, "cage speed Ω (rad/s)", "λ_max (1/s)");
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

/// The chart, `chart.{svg,png}`: the curves in the (Omega, parameter) plane (fold curves
/// black, PD and NS curves in colour, dashed for period 2), their turning points, the
/// model's own value of the parameter, and the stability regions shaded band by band (light:
/// no stable period-1 orbit; dark: no stable orbit of a followed period).
///
/// # Errors
/// A drawing failure.
pub fn chart_plots(
    staging: &mut Staging,
    dir: &Path,
    c: &crate::jobs::chart::Chart,
    param: &str,
) -> Result<()> {
    let (wmin, wmax) = (c.base.range.min, c.base.range.max);
    let (plo, phi) = c
        .curves
        .iter()
        .flat_map(|k| k.points.iter().map(|p| p.parameter))
        .chain([c.value, c.window.0, c.window.1])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let pad = 0.05 * (phi - plo).max(1e-12 * c.value.abs().max(1.0));
    let name = if c.base.loaded.model.name.is_empty() {
        "model"
    } else {
        c.base.loaded.model.name.as_str()
    };
    let title = format!("{name}: fold, period-doubling and Neimark-Sacker curves");
    let xlabel = parameter_label(&c.base);
    both!(staging, dir, "chart", |root| {
        let e = |e| drawing!("plot: {e:?}");
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(wmin..wmax, (plo - pad)..(phi + pad))
            .map_err(e)?;
        let small = phi.abs().max(plo.abs()) < 1e-2;
        let number = move |v: f64| {
            if small {
                format!("{v:.4e}")
            } else {
                format!("{v:.4}")
            }
        };
        mesh!(chart, xlabel.as_str(), param, &|v: &f64| number(*v));
        for (pick, alpha, label) in [
            (0, 0.12, "no stable period-1 orbit"),
            (1, 0.3, "no stable orbit (periods followed)"),
        ] {
            let fill = RED.mix(alpha);
            let rects: Vec<_> = c
                .regions
                .iter()
                .flat_map(|r| {
                    let list = if pick == 0 {
                        &r.no_stable_period_1
                    } else {
                        &r.no_stable
                    };
                    list.iter().map(move |i| {
                        Rectangle::new(
                            [
                                (i.0, r.parameter - 0.5 * r.height),
                                (i.1, r.parameter + 0.5 * r.height),
                            ],
                            fill.filled(),
                        )
                    })
                })
                .collect();
            if !rects.is_empty() {
                chart
                    .draw_series(rects)
                    .map_err(e)?
                    .label(label)
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 20, y + 5)], fill.filled())
                    });
            }
        }
        chart
            .draw_series(LineSeries::new(
                [(wmin, c.value), (wmax, c.value)],
                BLACK.mix(0.3).stroke_width(1),
            ))
            .map_err(e)?
            .label(format!("the model's {param}"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.3)));
        let mut pd_colour = 0;
        for k in &c.curves {
            let col = if k.kind == cont::codim2::CurveKind::Fold {
                BLACK.to_rgba()
            } else {
                pd_colour += 1;
                colour(pd_colour).to_rgba()
            };
            let pts: Vec<(f64, f64)> = k.points.iter().map(|p| (p.omega, p.parameter)).collect();
            let style = col.stroke_width(2);
            let drawn = if k.period == 1 {
                chart.draw_series(LineSeries::new(pts, style)).map_err(e)?
            } else {
                chart
                    .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                    .map_err(e)?
            };
            drawn
                .label(if k.through.is_empty() {
                    format!(
                        "{} (period {}, from {param} = {})",
                        k.id, k.period, k.start.0
                    )
                } else {
                    format!(
                        "{} (period {}, through {})",
                        k.id,
                        k.period,
                        k.through.join(", ")
                    )
                })
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], col.stroke_width(2)));
            // The codimension-2 points: turning points (discs, labelled with the curve and
            // the parameter), corners (squares), strong resonances (triangles, labelled 1:k)
            // fold-flips (crosses) and degenerate PDs (circles, "GPD"). A corner that turns is drawn once, as its turn.
            for t in &k.codim2 {
                let at = EmptyElement::at((t.omega, t.parameter));
                let font = ("sans-serif", 14).into_font();
                let drawn = match t.kind.as_str() {
                    "turning" => chart.draw_series([at
                        + Circle::new((0, 0), 6, BLACK.filled())
                        + Text::new(format!("{} {}", k.id, number(t.parameter)), (9, -16), font)]),
                    "corner" => chart.draw_series([
                        at + Rectangle::new([(-5, -5), (5, 5)], BLACK.stroke_width(2))
                    ]),
                    "fold-flip" => chart.draw_series([at
                        + Cross::new((0, 0), 6, BLACK.stroke_width(2))
                        + Text::new("fold-flip".to_string(), (9, 4), font)]),
                    "degenerate-pd" => chart.draw_series([at
                        + Circle::new((0, 0), 6, BLACK.stroke_width(2))
                        + Text::new("GPD".to_string(), (9, 4), font)]),
                    resonance => chart.draw_series([at
                        + TriangleMarker::new((0, 0), 7, BLACK.filled())
                        + Text::new(
                            resonance.trim_start_matches("resonance-").to_string(),
                            (9, 4),
                            font,
                        )]),
                };
                drawn.map_err(e)?;
            }
        }
        legend!(chart);
        Ok(())
    })
}
