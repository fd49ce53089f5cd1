//! The standard figures of a run ([`write_plots`]).

use super::*;

/// The largest number of joints that get a row in the figures of
/// [`write_plots`]: one row is 330 px high, so that a figure of a
/// 2 000-joint chain would be a 660 000 px bitmap.
pub const MAX_PLOTTED_JOINTS: usize = 12;

/// Writes the figures of a run into `dir` (created if needed), each as PNG
/// and SVG, one row per joint, `title` (the scenario name) on top:
///
/// - `position`: link position `q` and reference `q_d`;
/// - `tracking_error`: `q − q_d`;
/// - `deflection`: joint deflection `θ/N − q`;
/// - `torque`: motor torque `τ`;
///
/// and with observer columns:
///
/// - `estimate_position`: `q` and its estimate `q_hat`, and the error
///   `q_hat − q` (two panels per row);
/// - `estimate_velocity`: `q_dot` and `q_dot_hat`, and the error;
/// - `estimate_disturbance`: the disturbance estimate `sigma_hat`, with the
///   true `sigma` and the error when the trace has a `sigma` column.
///
/// A robot of more than [`MAX_PLOTTED_JOINTS`] joints gets rows for the
/// first [`MAX_PLOTTED_JOINTS`] only (trace.csv has them all).
///
/// Returns the paths written.
///
/// # Errors
/// A [`PlotError`] naming the file that cannot be written.
pub fn write_plots(dir: &Path, trace: &Trace, title: &str) -> Result<Vec<PathBuf>, PlotError> {
    let names = trace.joint_names();
    let joints = 0..names.len().min(MAX_PLOTTED_JOINTS);
    let t = trace.t.as_slice();
    let col = |name: &str, j: usize| trace.column(name, j).unwrap_or(&[]);
    let diff = |a: &str, b: &str, j: usize| -> Vec<f64> {
        col(a, j)
            .iter()
            .zip(col(b, j))
            .map(|(x, y)| x - y)
            .collect()
    };
    let mut paths = Vec::new();
    let mut figure =
        |stem: &str, what: &str, panels: &[Panel<'_>], columns: usize| -> Result<(), PlotError> {
            paths.extend(write_figure(
                dir,
                stem,
                &format!("{title} — {what}"),
                panels,
                columns,
            )?);
            Ok(())
        };

    let panels: Vec<Panel<'_>> = joints
        .clone()
        .map(|j| {
            Panel::new(
                format!("{}: link position q and reference q_d", names[j]),
                format!("{} position [{}]", names[j], trace.unit("q", j)),
                vec![
                    Series::solid("q", t, col("q", j)),
                    Series::dashed("q_d (reference)", t, col("q_d", j)),
                ],
            )
        })
        .collect();
    figure("position", "link position", &panels, 1)?;

    let panels: Vec<Panel<'_>> = joints
        .clone()
        .map(|j| {
            Panel::new(
                format!("{}: link velocity q_dot and reference q_d_dot", names[j]),
                format!("{} velocity [{}]", names[j], trace.unit("q_dot", j)),
                vec![
                    Series::solid("q_dot", t, col("q_dot", j)),
                    Series::dashed("q_d_dot (reference)", t, col("q_d_dot", j)),
                ],
            )
        })
        .collect();
    figure("velocity", "link velocity", &panels, 1)?;

    let errors: Vec<Vec<f64>> = joints.clone().map(|j| diff("q", "q_d", j)).collect();
    let panels: Vec<Panel<'_>> = joints
        .clone()
        .map(|j| {
            Panel::new(
                format!("{}: tracking error q − q_d", names[j]),
                format!("{} tracking error [{}]", names[j], trace.unit("q", j)),
                vec![Series::solid("q − q_d", t, &errors[j])],
            )
        })
        .collect();
    figure("tracking_error", "tracking error", &panels, 1)?;

    let panels: Vec<Panel<'_>> = joints
        .clone()
        .map(|j| {
            Panel::new(
                format!("{}: joint deflection θ/N − q", names[j]),
                format!("{} deflection [{}]", names[j], trace.unit("deflection", j)),
                vec![Series::solid("θ/N − q", t, col("deflection", j))],
            )
        })
        .collect();
    figure("deflection", "joint deflection", &panels, 1)?;

    let panels: Vec<Panel<'_>> = joints
        .clone()
        .map(|j| {
            Panel::new(
                format!("{}: motor torque τ", names[j]),
                format!("{} torque [{}]", names[j], trace.unit("tau", j)),
                vec![Series::solid("τ", t, col("tau", j))],
            )
        })
        .collect();
    figure("torque", "motor torque", &panels, 1)?;

    if !trace.has_observer() {
        return Ok(paths);
    }

    // (stem, figure title, true column, estimate column, quantity, true label, estimate label);
    // hats and dots are spelt as in the CSV columns: combining accents are not typeset.
    let estimates = [
        (
            "estimate_position",
            "position estimate",
            "q",
            "q_hat",
            "position",
            "q",
            "q_hat",
        ),
        (
            "estimate_velocity",
            "velocity estimate",
            "q_dot",
            "q_dot_hat",
            "velocity",
            "q_dot",
            "q_dot_hat",
        ),
    ];
    for (stem, what, truth, est, quantity, tl, el) in estimates {
        let errors: Vec<Vec<f64>> = joints.clone().map(|j| diff(est, truth, j)).collect();
        let panels: Vec<Panel<'_>> = joints
            .clone()
            .flat_map(|j| {
                let unit = trace.unit(truth, j);
                [
                    Panel::new(
                        format!("{}: {quantity} {tl} and estimate {el}", names[j]),
                        format!("{} {quantity} [{unit}]", names[j]),
                        vec![
                            Series::solid(format!("{tl} (true)"), t, col(truth, j)),
                            Series::dashed(format!("{el} (observer)"), t, col(est, j)),
                        ],
                    ),
                    Panel::new(
                        format!("{}: {quantity} estimation error {el} − {tl}", names[j]),
                        format!("{} {quantity} error [{unit}]", names[j]),
                        vec![Series::solid(format!("{el} − {tl}"), t, &errors[j])],
                    ),
                ]
            })
            .collect();
        figure(stem, what, &panels, 2)?;
    }

    // A true disturbance column, if the trace records one, is the reference.
    let with_truth = joints.clone().all(|j| trace.column("sigma", j).is_some());
    let errors: Vec<Vec<f64>> = if with_truth {
        joints
            .clone()
            .map(|j| diff("sigma_hat", "sigma", j))
            .collect()
    } else {
        Vec::new()
    };
    let panels: Vec<Panel<'_>> = joints
        .clone()
        .flat_map(|j| {
            let unit = trace.unit("sigma_hat", j);
            let y_label = format!("{} disturbance [{unit}]", names[j]);
            if with_truth {
                vec![
                    Panel::new(
                        format!("{}: disturbance sigma and estimate sigma_hat", names[j]),
                        y_label,
                        vec![
                            Series::solid("sigma (true)", t, col("sigma", j)),
                            Series::dashed("sigma_hat (observer)", t, col("sigma_hat", j)),
                        ],
                    ),
                    Panel::new(
                        format!(
                            "{}: disturbance estimation error sigma_hat − sigma",
                            names[j]
                        ),
                        format!("{} disturbance error [{unit}]", names[j]),
                        vec![Series::solid("sigma_hat − sigma", t, &errors[j])],
                    ),
                ]
            } else {
                vec![Panel::new(
                    format!("{}: disturbance estimate sigma_hat", names[j]),
                    y_label,
                    vec![Series::solid(
                        "sigma_hat (observer)",
                        t,
                        col("sigma_hat", j),
                    )],
                )]
            }
        })
        .collect();
    figure(
        "estimate_disturbance",
        "disturbance estimate",
        &panels,
        if with_truth { 2 } else { 1 },
    )?;
    Ok(paths)
}
