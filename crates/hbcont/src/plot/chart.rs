//! The design chart's plot (`chart`) and the AFTs' error against cost (`convergence --cost`).

use super::*;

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
                use crate::jobs::chart::Codim2Kind as K;
                let drawn = match t.kind {
                    K::Turning => chart.draw_series([at
                        + Circle::new((0, 0), 6, BLACK.filled())
                        + Text::new(format!("{} {}", k.id, number(t.parameter)), (9, -16), font)]),
                    K::Corner => chart.draw_series([
                        at + Rectangle::new([(-5, -5), (5, 5)], BLACK.stroke_width(2))
                    ]),
                    K::FoldFlip => chart.draw_series([at
                        + Cross::new((0, 0), 6, BLACK.stroke_width(2))
                        + Text::new("fold-flip".to_string(), (9, 4), font)]),
                    K::DegeneratePd => chart.draw_series([at
                        + Circle::new((0, 0), 6, BLACK.stroke_width(2))
                        + Text::new("GPD".to_string(), (9, 4), font)]),
                    K::Resonance(order) => chart.draw_series([at
                        + TriangleMarker::new((0, 0), 7, BLACK.filled())
                        + Text::new(format!("1:{order}"), (9, 4), font)]),
                };
                drawn.map_err(e)?;
            }
        }
        legend!(chart);
        Ok(())
    })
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
