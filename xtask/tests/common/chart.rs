//! Helpers of the chart tests: models at other values, charts and diagrams read back, the
//! distance of a point to a curve.

use std::path::Path;

use super::xtask;

pub fn read(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// The default bearing with `field` set to `value`.
pub fn bearing_with(field: &str, value: f64) -> serde_json::Value {
    let mut m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/bearing.json"),
        )
        .unwrap(),
    )
    .unwrap();
    m[field] = serde_json::json!(value);
    m
}

/// How far `omega` is from the Omega of the curve `k` at the parameter `p`, interpolated
/// linearly between its points (the nearest of its crossings of `p`; infinite without one).
pub fn off_curve(k: &serde_json::Value, p: f64, omega: f64) -> f64 {
    let pts: Vec<(f64, f64)> = k["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| {
            (
                q["parameter"].as_f64().unwrap(),
                q["omega"].as_f64().unwrap(),
            )
        })
        .collect();
    pts.windows(2)
        .filter(|s| (s[0].0 - p) * (s[1].0 - p) <= 0.0 && s[0].0 != s[1].0)
        .map(|s| (s[0].1 + (p - s[0].0) / (s[1].0 - s[0].0) * (s[1].1 - s[0].1) - omega).abs())
        .fold(f64::INFINITY, f64::min)
}

/// [`bearing_with`] written to a file in `dir`.
pub fn bearing_file(dir: &Path, field: &str, value: f64) -> std::path::PathBuf {
    model_file(
        dir,
        &format!("bearing-{field}-{value}"),
        &bearing_with(field, value),
    )
}

/// `model` written to `dir/name.json`.
pub fn model_file(dir: &Path, name: &str, model: &serde_json::Value) -> std::path::PathBuf {
    let file = dir.join(format!("{name}.json"));
    std::fs::write(&file, serde_json::to_vec(model).unwrap()).unwrap();
    file
}

/// chart.json of `chart` with `args`, without region levels or plots, written to `out`.
pub fn chart_of(out: &Path, args: &[&str]) -> serde_json::Value {
    let mut all = vec!["chart"];
    all.extend_from_slice(args);
    all.extend_from_slice(&[
        "--regions",
        "0",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    let o = xtask(&all);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    read(&out.join("chart.json"))
}

/// The angle `|arg mu|` of the NS point of the diagram `d` within 1e-4 rad/s of `omega`.
pub fn ns_angle_at(d: &serde_json::Value, omega: f64) -> Option<f64> {
    let ns = d["special_points"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["kind"] == "ns")
        .find(|s| (s["omega"].as_f64().unwrap() - omega).abs() < 1e-4)?;
    let (re, im) = (
        ns["multiplier"]["re"].as_f64().unwrap(),
        ns["multiplier"]["im"].as_f64().unwrap(),
    );
    Some(im.atan2(re).abs())
}

/// The period-1 chart of `model` (written to `tmp`) in the amplitude of its first excitation
/// harmonic on `x`, from `min` to `max`.
pub fn forcing_chart(
    tmp: &Path,
    model: &serde_json::Value,
    min: &str,
    max: &str,
) -> serde_json::Value {
    let file = model_file(tmp, "forced", model);
    chart_of(
        &tmp.join("chart"),
        &[
            "--model",
            file.to_str().unwrap(),
            "--param",
            "/excitation/harmonics/0/cos/x",
            "--param-min",
            min,
            "--param-max",
            max,
            "--max-period",
            "1",
        ],
    )
}

/// The codimension-2 points of `kind` in the chart document `c`.
pub fn codim2<'a>(c: &'a serde_json::Value, kind: &str) -> Vec<&'a serde_json::Value> {
    c["codim2"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["kind"] == kind)
        .collect()
}

/// diagram.json of `branches` on `model` with the extra flags `flags`, run in `tmp`.
pub fn diagram_of(
    tmp: &Path,
    name: &str,
    model: &serde_json::Value,
    flags: &[&str],
) -> serde_json::Value {
    let file = model_file(tmp, name, model);
    let dir = tmp.join(format!("b-{name}"));
    let mut args = vec!["branches", "--model", file.to_str().unwrap()];
    args.extend_from_slice(flags);
    args.extend_from_slice(&["--no-plots", "--out", dir.to_str().unwrap()]);
    let b = xtask(&args);
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    read(&dir.join("diagram.json"))
}
