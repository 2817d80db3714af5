//! The documents of a diagram: `diagram.json` and one file per branch.

use cont::discretisation::DiscretisationChoice;

use super::*;
use crate::error::Result;
use crate::jobs::branches::{end_label, Computed};
use crate::jobs::zones::Zone;

/// `diagram.json` and the branch files of a computed diagram with its zones, serialised, by
/// file name (in the order written), sharing one `run_id`.
///
/// # Errors
/// A non-finite number.
pub fn diagram_files(c: &Computed, zones: &[Zone]) -> Result<Vec<(String, Vec<u8>)>> {
    let (diagram, branches) = diagram_documents(c, zones);
    files_of(&diagram, &branches)
}

/// The documents of [`diagram_files`], serialised, by file name, with their `run_id`.
///
/// # Errors
/// A non-finite number.
pub fn files_of(diagram: &DiagramJson, branches: &[BranchJson]) -> Result<Vec<(String, Vec<u8>)>> {
    use rayon::prelude::*;
    let mut files: Vec<(String, Vec<u8>)> = vec![("diagram.json".into(), to_json(diagram)?)];
    let branch_files: Vec<(String, Vec<u8>)> = branches
        .par_iter()
        .map(|b| Ok((format!("{}.json", b.id), to_json(b)?)))
        .collect::<Result<_>>()?;
    files.extend(branch_files);
    stamp_run_id(&mut files)?;
    Ok(files)
}

/// The documents of a computed diagram with its zones: `diagram.json` and the branch files in
/// its order, before serialisation (their `run_id` blank).
pub fn diagram_documents(c: &Computed, zones: &[Zone]) -> (DiagramJson, Vec<BranchJson>) {
    let model = &c.loaded.model;
    let dofs = &model.dofs;
    let disc1 = c.choice.period1();
    let (discretisation, discretisation_target) = match c.choice {
        DiscretisationChoice::Preset(_) => ("preset", None),
        DiscretisationChoice::Given(_) => ("given", None),
        DiscretisationChoice::Auto { target, met, .. } => (
            if met { "auto" } else { "auto-target-not-met" },
            Some(Num(target)),
        ),
    };
    let (omega_min, omega_max) = match c.range.omega {
        None => (c.range.min, c.range.max),
        Some(w) => (w, w),
    };
    let diagram = DiagramJson {
        schema: "hbcont.diagram",
        schema_version: SCHEMA_VERSION,
        run_id: RUN_ID_BLANK.into(),
        model: ModelJson {
            name: model.name.clone(),
            file: c.loaded.label.clone(),
            definition: c.loaded.value.clone(),
        },
        dofs: dofs.clone(),
        settings: SettingsJson {
            preset: c.preset.name(),
            omega_min: Num(omega_min),
            omega_max: Num(omega_max),
            parameter: c.param.clone().unwrap_or_else(|| "omega".into()),
            omega: c.range.omega.map(Num),
            discretisation,
            discretisation_target,
            parameter_min: Num(c.range.min),
            parameter_max: Num(c.range.max),
            max_period: c.options.max_period,
            harmonics_p1: disc1.harmonics,
            samples_p1: disc1.samples,
            aft: disc1.aft.name(),
            floquet_method: c.settings.stability.label(),
            omega_tolerance: Num(c.settings.parameter_tolerance),
        },
        branches: c
            .diagram
            .branches
            .iter()
            .map(|b| BranchRef {
                id: b.id.clone(),
                period: b.branch.period,
                file: format!("{}.json", b.id),
                parent: b.parent.clone(),
            })
            .collect(),
        special_points: c
            .diagram
            .specials
            .iter()
            .map(|s| SpecialJson {
                id: s.id.clone(),
                kind: s.special.kind.label(),
                branch: s.branch.clone(),
                omega: Num(s.special.omega),
                parameter: Num(s.special.parameter),
                multiplier: complexes(&[s.special.multiplier])[0],
                angle: s.special.angle.map(Num),
                located: s.special.located,
                omega_tolerance: Num(s.special.tolerance),
                parameter_error: s.special.error.map(Num),
                peak: peaks(dofs, &s.special.at.orbit),
                child: s.child.clone(),
                switch_error: s.switch_error.clone(),
            })
            .collect(),
        complete: c.diagram.complete(),
        problems: c
            .diagram
            .problems
            .iter()
            .map(|p| ProblemJson {
                branch: p.branch.clone(),
                special: p.special.clone(),
                gap: p.gap.map(|(a, b)| [Num(a), Num(b)]),
                reason: p.reason.clone(),
            })
            .collect(),
        notes: c
            .loaded
            .notes
            .iter()
            .chain(&c.diagram.notes)
            .cloned()
            .collect(),
        zones: zones
            .iter()
            .map(|z| ZoneJson {
                from: Num(z.from),
                to: Num(z.to),
                stable: z
                    .stable
                    .iter()
                    .map(|s| StableJson {
                        branch: s.branch.clone(),
                        period: s.period,
                    })
                    .collect(),
                samples: z
                    .samples
                    .iter()
                    .map(|s| ZoneSampleJson {
                        omega: Num(s.omega),
                        motion: s.motion.clone(),
                        lyapunov: Num(s.lyapunov),
                        lyapunov_error: s
                            .lyapunov_error
                            .is_finite()
                            .then_some(Num(s.lyapunov_error)),
                    })
                    .collect(),
                windows: z
                    .windows
                    .iter()
                    .map(|w| WindowJson {
                        motion: "chaotic",
                        from: w.from.map(Num),
                        to: w.to.map(Num),
                    })
                    .collect(),
            })
            .collect(),
    };
    use rayon::prelude::*;
    // The branch files, their points on both cores (in order).
    let branch_file = |b: &cont::branches::DiagramBranch| -> BranchJson {
        let points = b
            .branch
            .points
            .par_iter()
            .enumerate()
            .map(|(i, bp)| {
                let mut pj = point_json(
                    model,
                    dofs,
                    bp.parameter(),
                    &bp.orbit,
                    &bp.stability,
                    bp.point.iterations,
                    bp.point.residual_norm,
                    bp.error.as_ref(),
                    c.options.cage_multipliers,
                );
                if let (Some(e), DiscretisationChoice::Auto { target, .. }) =
                    (pj.error_estimate.as_mut(), c.choice)
                {
                    e.above_target = cont::discretisation::above_target(b, i, target);
                }
                pj.arclength = Some(Num(bp.point.arclength));
                pj.tangent_parameter = Some(Num(bp.point.tangent_lambda()));
                pj
            })
            .collect();
        BranchJson {
            schema: "hbcont.branch",
            schema_version: SCHEMA_VERSION,
            run_id: RUN_ID_BLANK.into(),
            id: b.id.clone(),
            period: b.branch.period,
            harmonics: b.branch.discretisation.harmonics,
            samples: b.branch.discretisation.samples,
            fundamental: format!(
                "omega_f = {} * Omega / period (rad/s)",
                model.period_order()
            ),
            termination: end_label(&b.branch.end, c.parameter_name()),
            points,
        }
    };
    let branches = c.diagram.branches.par_iter().map(branch_file).collect();
    (diagram, branches)
}
