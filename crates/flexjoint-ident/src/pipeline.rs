//! `flexjoint identify`: design, excite, fit, validate, write.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use flexjoint_core::{JointParams, Transmission};
use flexjoint_model::{JointKind, Model, Robot};
use flexjoint_scenario::{
    build, plot_series, run_recorded, IdentificationConfig, InitialState, Panel, PerJoint,
    Scenario, Series, TrajectoryConfig,
};
use flexjoint_sim::Sample;
use nalgebra::{DMatrix, DVector};
use serde_json::{json, Value};

use crate::data::{process, Processing, Record};
use crate::excitation::{design, DesignOptions, ExcitationBounds};
use crate::fit::{fit, joint_rms, Fit, STRIBECK_RANGE};
use crate::regression::{Stacked, Structure};
use crate::IdentError;

/// What [`identify`] produced.
#[derive(Debug, Clone)]
pub struct Identified {
    /// The content of `identified.json`.
    pub report: Value,
    /// The fit.
    pub fit: Fit,
    /// Parameter names, in the order of the fit.
    pub names: Vec<String>,
    /// True parameter values when the data were simulated.
    pub truth: Option<DVector<f64>>,
    /// The identified robot (controller model), when physically valid.
    pub robot: Option<Robot>,
}

fn input(m: impl Into<String>) -> IdentError {
    IdentError::Input(m.into())
}

/// Runs the identification of a scenario file and writes into `out`:
///
/// - `excitation.csv` (the excitation record: encoders and torque) and
///   `validation.csv`;
/// - `identified.json`: the parameters with true value (simulated data),
///   estimate, standard error and prior, the condition numbers, the
///   excitation coefficients and the validation torque RMS per joint of the
///   identified, prior and (simulated data) true models;
/// - `identified-model.toml` with a copy of the URDF: a robot file whose
///   link inertials (base parameters mapped back onto the prior standard
///   parameters, `π = π₀ + P⁺(β̂ − P π₀)`) and friction are the estimates,
///   with the stiffness, ratios, motor inertias and damping of the prior;
/// - `torque_validation.png` / `.svg`: measured and predicted joint torques
///   on the validation trajectory.
///
/// The excitation is simulated with the scenario's plant, controller,
/// observer, sensors and noise following the designed trajectory, unless
/// `identification.data` names a measured record; the validation runs the
/// scenario's own trajectory (or reads `identification.validation_data`).
/// `progress` receives one line per stage.
///
/// # Errors
/// [`IdentError::Input`] for a bad scenario or data file;
/// [`IdentError::Unidentifiable`] when the excitation does not determine
/// every parameter; [`IdentError::Runtime`] when a run diverges or the
/// identified inertials are not physically valid (the outputs written up
/// to then remain).
pub fn identify(
    path: &Path,
    overrides: &[String],
    out: &Path,
    progress: &mut dyn FnMut(&str),
) -> Result<Identified, IdentError> {
    let source = path.display().to_string();
    let (scenario, dir) = Scenario::from_file(path, overrides)?;
    let cfg = scenario.identification.clone().unwrap_or_default();
    std::fs::create_dir_all(out)
        .map_err(|e| IdentError::Output(format!("{}: cannot create: {e}", out.display())))?;

    if cfg.data.is_none() {
        #[allow(clippy::cast_precision_loss)]
        let nyquist = 0.5 * scenario.control_rate_hz / cfg.decimation as f64;
        if cfg.cutoff_hz >= nyquist {
            return Err(input(format!(
                "{source}: identification.cutoff_hz = {}: must stay below {nyquist} Hz, the Nyquist frequency after decimation by {}",
                cfg.cutoff_hz, cfg.decimation
            )));
        }
    }
    let built = build(scenario.clone(), &dir, &source)?;
    let truth_robot = built.robot.clone();
    let prior = built.model_robot.clone();
    let joints: Vec<String> = built.joint_names.clone();
    let n = joints.len();
    // the identification model: the prior's kinematics and inertials with
    // the true (known) gravity, so that β carries no gravity error
    let mut model = prior.model.clone();
    model.set_gravity(*truth_robot.model.gravity());
    let structure = Structure::new(&model, &prior.joints, cfg.stribeck)?;
    let names = structure.names();
    let (x_prior, f4_prior) = structure.parameters_of(&prior.model, &prior.joints)?;
    let f4_start = f4_prior.map(|v| if v > 0.0 { v } else { 10.0 });
    let simulated = cfg.data.is_none();
    let truth = if simulated {
        let (x, f4) = structure.parameters_of(&truth_robot.model, &truth_robot.joints)?;
        Some(concat(&x, &f4))
    } else {
        None
    };

    // excitation
    let bounds = excitation_bounds(&model, &cfg, &joints, &source)?;
    let omega = 2.0 * std::f64::consts::PI * cfg.base_frequency_hz;
    progress("designing the excitation");
    let exc = design(
        &model,
        &structure,
        &f4_start,
        &bounds,
        &DesignOptions {
            harmonics: cfg.harmonics,
            omega,
            iterations: cfg.design_iterations,
            seed: cfg.design_seed,
        },
    )?;
    let period = exc.trajectory.period();
    let prismatic: Vec<bool> = model
        .bodies()
        .iter()
        .map(|b| b.kind == JointKind::Prismatic)
        .collect();
    let (rec, skip) = match &cfg.data {
        Some(file) => (Record::read_csv(&dir.join(file), &joints)?, 0.0),
        None => {
            progress("running the excitation");
            let mut s = scenario.clone();
            let f = &exc.trajectory;
            s.trajectory = TrajectoryConfig::Fourier {
                base_frequency_hz: cfg.base_frequency_hz,
                offset: PerJoint::Each(f.offset.iter().copied().collect()),
                a: (0..n)
                    .map(|i| f.a.row(i).iter().copied().collect())
                    .collect(),
                b: (0..n)
                    .map(|i| f.b.row(i).iter().copied().collect())
                    .collect(),
            };
            #[allow(clippy::cast_precision_loss)]
            let duration = period * cfg.periods as f64;
            s.duration = duration;
            s.metrics.after_s = 0.0;
            // start on the trajectory with its velocity
            let mut r0 = flexjoint_core::ReferenceSample::zeros(n);
            flexjoint_core::Trajectory::sample(f, 0.0, &mut r0);
            s.initial = InitialState {
                q: None,
                q_dot: Some(PerJoint::Each(r0.qd.iter().copied().collect())),
                theta: None,
                theta_dot: None,
            };
            let rec = simulate(s, &dir, &source)?;
            rec.write_csv(&out.join("excitation.csv"), &joints, &prismatic)?;
            if let Some(e) = rec.error.clone() {
                return Err(IdentError::Runtime(format!(
                    "excitation run: {e} (record so far in {}); the scenario's [controller] must \
                     track the designed excitation: tune it, or make the excitation gentler with \
                     identification.amplitude and identification.max_velocity",
                    out.join("excitation.csv").display()
                )));
            }
            (rec.record, period)
        }
    };
    let processing = Processing {
        cutoff_hz: cfg.cutoff_hz,
        decimation: cfg.decimation,
        skip_before_s: cfg.skip_s.unwrap_or(skip),
    };
    let pr = process(&rec, &prior.joints, &processing)?;
    let stacked = Stacked::new(
        &model,
        &structure,
        &pr.samples,
        Some(pr.kept),
        Some(pr.filter),
    )?;
    progress("fitting");
    let result = fit(&stacked, &structure, cfg.method, &f4_start)?;

    // validation
    let vrec = match &cfg.validation_data {
        Some(file) => Record::read_csv(&dir.join(file), &joints)?,
        None => {
            progress("running the validation trajectory");
            let rec = simulate(scenario.clone(), &dir, &source)?;
            rec.write_csv(&out.join("validation.csv"), &joints, &prismatic)?;
            if let Some(e) = rec.error {
                return Err(IdentError::Runtime(format!("validation run: {e}")));
            }
            rec.record
        }
    };
    let vsamples = process(
        &vrec,
        &prior.joints,
        &Processing {
            skip_before_s: scenario.metrics.after_s,
            ..processing
        },
    )?;
    let vt: Vec<f64> = vsamples
        .kept
        .iter()
        .map(|&k| vsamples.samples.t[k])
        .collect();
    let vst = Stacked::new(
        &model,
        &structure,
        &vsamples.samples,
        Some(vsamples.kept.clone()),
        Some(vsamples.filter),
    )?;
    let split = |z: &DVector<f64>| {
        let pl = structure.linear_len();
        (
            z.rows(0, pl).into_owned(),
            z.rows(pl, z.len() - pl).into_owned(),
        )
    };
    let pred_id = vst.predict(&structure, &result.linear, &result.stribeck);
    let pred_prior = vst.predict(&structure, &x_prior, &f4_prior);
    let pred_true = truth.as_ref().map(|z| {
        let (x, f4) = split(z);
        vst.predict(&structure, &x, &f4)
    });
    let rms = |p: &DVector<f64>| joint_rms(&vst, &(&vst.y - p));

    // identified model
    let estimate = concat(&result.linear, &result.stribeck);
    let pi0 = prior.model.inertial_parameters();
    let beta = result.linear.rows(0, structure.base.len()).into_owned();
    let mut model_error = None;
    let mut id_robot = None;
    let nbase = structure.base.len();
    let beta_std = result.std_err.rows(0, nbase).into_owned();
    let mut mapping_json = Value::Null;
    // friction coefficients estimated below zero (not significant, or a
    // model error) enter the model file as zero
    let mut clamped: Vec<String> = Vec::new();
    match consistent_parameters(
        &prior.model,
        structure.base.projection(),
        &pi0,
        &beta,
        &beta_std,
    ) {
        Err(e) => model_error = Some(e),
        Ok(map) => {
            mapping_json = json!({
                "body_scale": map.body_scale,
                "correction_fraction": map.fraction,
                "base_residual_relative": map.base_residual,
            });
            let mut m = map.model;
            m.set_gravity(*truth_robot.model.gravity());
            let mut r = prior.clone();
            r.model = m;
            let fp = structure.friction_per_joint();
            let nb = structure.base.len();
            for (i, j) in r.joints.iter_mut().enumerate() {
                let x = &result.linear;
                let mut take = |what: &str, v: f64| {
                    if v < 0.0 {
                        clamped.push(format!("{}.{what}", joints[i]));
                        0.0
                    } else {
                        v
                    }
                };
                j.friction.coulomb = take("coulomb", x[nb + fp * i]);
                if structure.stribeck {
                    j.friction.stiction = take("stiction", x[nb + fp * i + 1]);
                    j.friction.viscous = take("viscous", x[nb + fp * i + 2]);
                    j.friction.stribeck = result.stribeck[i];
                } else {
                    j.friction.stiction = 0.0;
                    j.friction.viscous = take("viscous", x[nb + fp * i + 1]);
                }
            }
            id_robot = Some(r);
        }
    }

    let params: Vec<Value> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let prior_v = concat(&x_prior, &f4_prior)[k];
            let t = truth.as_ref().map(|z| z[k]);
            let scale = truth
                .as_ref()
                .map_or(0.0, |z| z.iter().fold(0.0f64, |a, v| a.max(v.abs())));
            let rel =
                t.and_then(|tv| (tv.abs() > 1e-9 * scale).then(|| (estimate[k] - tv) / tv.abs()));
            let determined = result.std_err[k].is_finite();
            json!({
                "name": name,
                "identifiable": determined,
                "true": t,
                "estimate": if determined { json!(estimate[k]) } else { Value::Null },
                "std_err": finite_or_null(result.std_err[k]),
                "prior": prior_v,
                "relative_error": rel,
            })
        })
        .collect();
    let exc_json = json!({
        "harmonics": cfg.harmonics,
        "base_frequency_hz": cfg.base_frequency_hz,
        "period_s": period,
        "offset": exc.trajectory.offset.as_slice(),
        "a": rows(&exc.trajectory.a),
        "b": rows(&exc.trajectory.b),
        "design_condition_number": exc.condition_number,
    });
    let report = json!({
        "scenario": source,
        "joints": joints,
        "method": match cfg.method { flexjoint_scenario::FitMethod::Ols => "ols", flexjoint_scenario::FitMethod::Wls => "wls" },
        "data": if simulated { "simulated" } else { "measured" },
        "rows": result.rows,
        "parameters": params,
        "condition_number": result.condition_number,
        "condition_number_scaled": result.condition_number_scaled,
        "stribeck_search_range": [STRIBECK_RANGE.0, STRIBECK_RANGE.1],
        "residual_rms": result.residual_rms,
        "weights": result.weights,
        "validation_torque_rms": rms(&pred_id),
        "validation_torque_rms_prior": rms(&pred_prior),
        "validation_torque_rms_true": pred_true.as_ref().map(&rms),
        "excitation": exc_json,
        "model_file": id_robot.as_ref().map(|_| "identified-model.toml"),
        "model_error": model_error,
        "standard_parameter_mapping": mapping_json,
        "model_friction_clamped_to_zero": clamped,
    });
    write_text(
        &out.join("identified.json"),
        &(serde_json::to_string_pretty(&report).unwrap_or_default() + "\n"),
    )?;

    // figure
    let panels: Vec<Panel<'_>> = Vec::new();
    let cols: Vec<[Vec<f64>; 3]> = (0..n)
        .map(|i| {
            let pick = |v: &DVector<f64>| (i..v.len()).step_by(n).map(|r| v[r]).collect();
            [pick(&vst.y), pick(&pred_id), pick(&pred_prior)]
        })
        .collect();
    let mut panels = panels;
    for (i, c) in cols.iter().enumerate() {
        let unit = if prismatic[i] { "N" } else { "N·m" };
        panels.push(Panel::new(
            format!("{}: joint torque on the validation trajectory", joints[i]),
            format!("{} torque [{unit}]", joints[i]),
            vec![
                Series::solid("measured K(θ/N − q), filtered", &vt, &c[0]),
                Series::dashed("identified model", &vt, &c[1]),
                Series::dashed("prior model", &vt, &c[2]),
            ],
        ));
    }
    for ext in ["png", "svg"] {
        plot_series(
            &out.join(format!("torque_validation.{ext}")),
            "Measured and predicted joint torques (validation)",
            &panels,
        )
        .map_err(IdentError::Output)?;
    }

    if let Some(r) = &id_robot {
        write_model_file(r, &prior, scenario.stiffness_scale, out)?;
    } else if let Some(e) = report["model_error"].as_str() {
        return Err(IdentError::Runtime(format!(
            "{e}; identified.json is written, identified-model.toml is not"
        )));
    }
    Ok(Identified {
        report,
        fit: result,
        names,
        truth,
        robot: id_robot,
    })
}

/// How the identified base parameters were mapped onto standard
/// parameters of the links.
#[derive(Debug, Clone)]
struct Mapping {
    model: Model,
    body_scale: Vec<f64>,
    fraction: f64,
    base_residual: f64,
}

/// Standard parameters `π` for the identified base parameters `β̂`, kept
/// physically valid. Only `P π` is identifiable; the rest comes from the
/// prior `π₀`:
///
/// 1. per-body scale factors `α_b > 0`, least squares of
///    `Σ_b α_b P π₀,b ≈ β̂` weighted by the inverse standard errors (a
///    scaled body stays physically valid);
/// 2. from `π_s = α ⊙ π₀`, the correction `Δπ` with `P (π_s + Δπ) = β̂`
///    that is smallest relative to the parameter sizes: minimises
///    `Σ_j (Δπ_j / s_j)²`, `s_j = |π_s,j| + 10⁻⁴ ‖π_s‖_∞`, so
///    `Δπ = S² Pᵀ (P S² Pᵀ)⁻¹ (β̂ − P π_s)`;
/// 3. `π = π_s + t Δπ` with the largest `t ∈ [0, 1]` (bisection) for which
///    every body has positive mass, a positive definite rotational inertia
///    and principal moments obeying the triangle inequality.
///
/// `t < 1` means the base parameters are matched only approximately; the
/// relative residual `‖P π − β̂‖ / ‖β̂‖` is reported. A physically
/// consistent projection by semidefinite programming (Wensing, Kim &
/// Slotine 2017) would do better and is not implemented.
fn consistent_parameters(
    prior: &Model,
    p: &DMatrix<f64>,
    pi0: &DVector<f64>,
    beta: &DVector<f64>,
    beta_std: &DVector<f64>,
) -> Result<Mapping, String> {
    let n = prior.dof();
    let w = beta_std.map(|s| {
        if s.is_finite() && s > 0.0 {
            1.0 / s
        } else {
            0.0
        }
    });
    let wmax = w.amax();
    let w = if wmax > 0.0 {
        w / wmax
    } else {
        DVector::from_element(beta.len(), 1.0)
    };
    let u = DMatrix::from_fn(p.nrows(), n, |r, b| {
        w[r] * (0..10)
            .map(|k| p[(r, 10 * b + k)] * pi0[10 * b + k])
            .sum::<f64>()
    });
    let wb = beta.component_mul(&w);
    let mut alpha = (u.tr_mul(&u)).cholesky().map_or_else(
        || DVector::from_element(n, 1.0),
        |c| c.solve(&u.tr_mul(&wb)),
    );
    for a in alpha.iter_mut() {
        if !(a.is_finite() && *a > 0.0) {
            *a = 1.0;
        }
    }
    let pis = DVector::from_fn(pi0.len(), |j, _| alpha[j / 10] * pi0[j]);
    let floor = 1e-4 * pis.amax();
    let s2 = pis.map(|v| (v.abs() + floor).powi(2));
    let ps2 = DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| p[(i, j)] * s2[j]);
    let g = &ps2 * p.transpose();
    let delta = g.cholesky().map_or_else(
        || DVector::zeros(pi0.len()),
        |c| ps2.transpose() * c.solve(&(beta - p * &pis)),
    );
    let valid = |t: f64| prior.with_inertial_parameters(&(&pis + &delta * t)).ok();
    let (model, t) = if let Some(m) = valid(1.0) {
        (m, 1.0)
    } else {
        let Some(m0) = valid(0.0) else {
            return Err(
                "the identified base parameters give no physically valid link inertials".to_owned(),
            );
        };
        let (mut lo, mut hi, mut best) = (0.0, 1.0, m0);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            match valid(mid) {
                Some(m) => {
                    lo = mid;
                    best = m;
                }
                None => hi = mid,
            }
        }
        (best, lo)
    };
    let base_residual = (p * model.inertial_parameters() - beta).norm() / beta.norm().max(1e-300);
    Ok(Mapping {
        model,
        body_scale: alpha.iter().copied().collect(),
        fraction: t,
        base_residual,
    })
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

fn concat(a: &DVector<f64>, b: &DVector<f64>) -> DVector<f64> {
    DVector::from_iterator(a.len() + b.len(), a.iter().chain(b.iter()).copied())
}

fn write_text(path: &Path, text: &str) -> Result<(), IdentError> {
    std::fs::write(path, text)
        .map_err(|e| IdentError::Output(format!("{}: cannot write: {e}", path.display())))
}

/// Bounds of the excitation from the configuration, else from the URDF
/// limits.
fn excitation_bounds(
    model: &Model,
    cfg: &IdentificationConfig,
    joints: &[String],
    source: &str,
) -> Result<ExcitationBounds, IdentError> {
    let n = joints.len();
    let expand = |v: &Option<PerJoint>, key: &str| -> Result<Option<Vec<f64>>, IdentError> {
        v.as_ref()
            .map(|p| {
                p.expand(&format!("identification.{key}"), n)
                    .map_err(|m| input(format!("{source}: {m}")))
            })
            .transpose()
    };
    let centre = expand(&cfg.centre, "centre")?;
    let amplitude = expand(&cfg.amplitude, "amplitude")?;
    let max_velocity = expand(&cfg.max_velocity, "max_velocity")?;
    let mut b = ExcitationBounds {
        centre: DVector::zeros(n),
        amplitude: DVector::zeros(n),
        max_velocity: DVector::zeros(n),
        hold: vec![false; n],
    };
    for (i, body) in model.bodies().iter().enumerate() {
        let l = &body.limits;
        let prismatic = body.kind == JointKind::Prismatic;
        let bounded = l.lower.is_finite() && l.upper.is_finite();
        b.centre[i] = centre.as_ref().map_or_else(
            || {
                if bounded {
                    0.5 * (l.lower + l.upper)
                } else {
                    0.0
                }
            },
            |c| c[i],
        );
        b.amplitude[i] = amplitude.as_ref().map_or_else(
            || {
                if bounded {
                    0.8 * 0.5 * (l.upper - l.lower)
                } else if prismatic {
                    0.1
                } else {
                    1.0
                }
            },
            |a| a[i],
        );
        b.max_velocity[i] = max_velocity.as_ref().map_or_else(
            || {
                if l.velocity.is_finite() && l.velocity > 0.0 {
                    0.8 * l.velocity
                } else if prismatic {
                    0.2
                } else {
                    2.0
                }
            },
            |v| v[i],
        );
        if bounded {
            let lo = b.centre[i] - b.amplitude[i];
            let hi = b.centre[i] + b.amplitude[i];
            if lo < l.lower - 1e-12 || hi > l.upper + 1e-12 {
                return Err(input(format!(
                    "{source}: identification: joint {}: centre {} ± amplitude {} leaves the URDF limits [{}, {}]",
                    joints[i], b.centre[i], b.amplitude[i], l.lower, l.upper
                )));
            }
        }
    }
    for h in &cfg.hold {
        let Some(i) = joints.iter().position(|j| j == h) else {
            return Err(input(format!(
                "{source}: identification.hold: no joint '{h}' (joints: {})",
                joints.join(", ")
            )));
        };
        b.hold[i] = true;
    }
    Ok(b)
}

struct Simulated {
    record: Record,
    error: Option<flexjoint_sim::SimError>,
}

impl Simulated {
    fn write_csv(
        &self,
        path: &Path,
        joints: &[String],
        prismatic: &[bool],
    ) -> Result<(), IdentError> {
        self.record.write_csv(path, joints, prismatic)
    }
}

/// Runs a scenario and records what a real controller would log: the
/// encoder readings and the commanded torque.
fn simulate(s: Scenario, dir: &Path, source: &str) -> Result<Simulated, IdentError> {
    let mut built = build(s, dir, source)?;
    let n = built.joint_names.len();
    let mut rec = Record::with_capacity(n, built.loop_config.periods() + 1);
    let mut recorder = |smp: &Sample<'_>| {
        rec.t.push(smp.t);
        for j in 0..n {
            rec.q[j].push(smp.measurement.q[j]);
            rec.theta[j].push(smp.measurement.theta[j]);
            rec.tau[j].push(smp.tau[j]);
        }
    };
    let error = run_recorded(&mut built, &mut recorder)?;
    Ok(Simulated { record: rec, error })
}

/// Writes `identified-model.toml` (the identified robot `r`) and a copy of
/// the URDF of the prior's robot file next to it.
fn write_model_file(
    r: &Robot,
    prior: &Robot,
    stiffness_scale: f64,
    out: &Path,
) -> Result<(), IdentError> {
    let urdf = urdf_path(&prior.source)?;
    let urdf_name = urdf
        .file_name()
        .map_or_else(|| PathBuf::from("robot.urdf"), PathBuf::from);
    std::fs::copy(&urdf, out.join(&urdf_name)).map_err(|e| {
        IdentError::Output(format!(
            "cannot copy {} to {}: {e}",
            urdf.display(),
            out.display()
        ))
    })?;
    let g = r.model.gravity();
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Identified model of {} written by `flexjoint identify`: link inertials and friction are\n\
         # estimates (identified.json has their standard errors); stiffness, gear ratios, motor\n\
         # inertias and damping are those of the prior model. Use it with `model = \"<this file>\"`.",
        r.name
    );
    let _ = writeln!(t, "name = \"{}-identified\"", r.name);
    let _ = writeln!(t, "urdf = \"{}\"", urdf_name.display());
    let _ = writeln!(t, "gravity = [{:?}, {:?}, {:?}]", g.x, g.y, g.z);
    for (name, j) in r.model.joint_names().zip(&r.joints) {
        write_joint(&mut t, name, j, stiffness_scale);
    }
    for b in r.model.bodies() {
        let c = b.inertia.com();
        let ic = b.inertia.inertia_com();
        let _ = writeln!(t, "\n[links.{}]", b.link);
        let _ = writeln!(t, "mass = {:?}", b.inertia.mass);
        let _ = writeln!(t, "com = [{:?}, {:?}, {:?}]", c.x, c.y, c.z);
        let _ = writeln!(
            t,
            "inertia = [{:?}, {:?}, {:?}, {:?}, {:?}, {:?}]  # ixx ixy ixz iyy iyz izz about the com",
            ic[(0, 0)],
            ic[(0, 1)],
            ic[(0, 2)],
            ic[(1, 1)],
            ic[(1, 2)],
            ic[(2, 2)]
        );
    }
    write_text(&out.join("identified-model.toml"), &t)
}

fn write_joint(t: &mut String, name: &str, j: &JointParams, stiffness_scale: f64) {
    let _ = writeln!(t, "\n[joints.{name}]");
    match j.transmission {
        Transmission::Elastic { stiffness } => {
            let _ = writeln!(t, "stiffness = {:?}", stiffness / stiffness_scale);
        }
        Transmission::Rigid => {
            let _ = writeln!(t, "rigid = true");
        }
    }
    let _ = writeln!(t, "gear_ratio = {:?}", j.gear_ratio);
    let _ = writeln!(t, "motor_inertia = {:?}", j.motor_inertia);
    let _ = writeln!(t, "motor_damping = {:?}", j.motor_damping);
    let f = &j.friction;
    let _ = writeln!(
        t,
        "friction = {{ coulomb = {:?}, stiction = {:?}, viscous = {:?}, stribeck = {:?}, smoothing_velocity = {:?} }}",
        f.coulomb, f.stiction, f.viscous, f.stribeck, f.smoothing_velocity
    );
}

/// The URDF a robot file names (or the file itself when it is a URDF).
fn urdf_path(robot_file: &Path) -> Result<PathBuf, IdentError> {
    let is_urdf = robot_file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
    if is_urdf {
        return Ok(robot_file.to_path_buf());
    }
    let text = std::fs::read_to_string(robot_file)
        .map_err(|e| input(format!("{}: cannot read file: {e}", robot_file.display())))?;
    let urdf = text
        .lines()
        .filter_map(|l| l.split('#').next())
        .find_map(|l| {
            let (k, v) = l.split_once('=')?;
            (k.trim() == "urdf").then(|| v.trim().trim_matches('"').to_owned())
        })
        .ok_or_else(|| input(format!("{}: no urdf key", robot_file.display())))?;
    Ok(robot_file.parent().unwrap_or(Path::new("")).join(urdf))
}
