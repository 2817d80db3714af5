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

/// Scatter and line helpers shared by the time-domain plots.
fn range_of(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let pad = 0.05 * (hi - lo).max(1e-12 * hi.abs().max(1e-30));
    (lo - pad, hi + pad)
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

mod chart;
mod diagram;
mod time;

pub use chart::{chart_plots, cost_plot};
pub use diagram::diagram_plots;
pub use time::{orbit_plots, simulation_plots, sweep_plots};
