//! Optimised periodic excitation: finite Fourier series whose coefficients
//! minimise the condition number of the stacked identification regressor
//! within position and velocity bounds.

use flexjoint_core::{ReferenceSample, Trajectory};
use flexjoint_model::{Model, SplitMix64};
use flexjoint_sim::Fourier;
use nalgebra::{DMatrix, DVector};

use crate::regression::{Samples, Stacked, Structure};
use crate::IdentError;

/// Where each joint may move during the excitation.
#[derive(Debug, Clone, PartialEq)]
pub struct ExcitationBounds {
    /// Centre position per joint (the Fourier offset).
    pub centre: DVector<f64>,
    /// Largest excursion from the centre per joint.
    pub amplitude: DVector<f64>,
    /// Largest speed per joint.
    pub max_velocity: DVector<f64>,
    /// Joints held at their centre.
    pub hold: Vec<bool>,
}

/// A designed excitation.
#[derive(Debug, Clone)]
pub struct Excitation {
    /// The trajectory (one period repeats exactly).
    pub trajectory: Fourier,
    /// Condition number of the stacked regressor over one period on the
    /// design model.
    pub condition_number: f64,
}

/// Samples per period used to evaluate a candidate.
const DESIGN_SAMPLES: usize = 64;

/// Scales each joint's coefficients so that its excursion and speed reach
/// (and do not exceed) the bounds; held joints get zero coefficients.
fn fit_to_bounds(traj: &mut Fourier, bounds: &ExcitationBounds) {
    let n = traj.dof();
    let mut r = ReferenceSample::zeros(n);
    let (mut dev, mut vel) = (vec![0.0f64; n], vec![0.0f64; n]);
    let dense = 400;
    let period = traj.period();
    for k in 0..dense {
        traj.sample(period * k as f64 / dense as f64, &mut r);
        for i in 0..n {
            dev[i] = dev[i].max((r.q[i] - traj.offset[i]).abs());
            vel[i] = vel[i].max(r.qd[i].abs());
        }
    }
    for i in 0..n {
        let s = if bounds.hold[i] || dev[i] == 0.0 {
            0.0
        } else {
            (bounds.amplitude[i] / dev[i]).min(bounds.max_velocity[i] / vel[i].max(1e-300))
        };
        traj.a.row_mut(i).scale_mut(s);
        traj.b.row_mut(i).scale_mut(s);
    }
}

/// `log10` of the condition number of the stacked regressor of `traj` on
/// `model`, plus 10 per missing rank (so that rank loss is never chosen).
fn cost(
    model: &Model,
    s: &Structure,
    f4: &DVector<f64>,
    traj: &Fourier,
) -> Result<(f64, f64), IdentError> {
    let n = traj.dof();
    let period = traj.period();
    let mut samples = Samples {
        t: Vec::with_capacity(DESIGN_SAMPLES),
        q: Vec::with_capacity(DESIGN_SAMPLES),
        qd: Vec::with_capacity(DESIGN_SAMPLES),
        qdd: Vec::with_capacity(DESIGN_SAMPLES),
        tau: Vec::with_capacity(DESIGN_SAMPLES),
    };
    let mut r = ReferenceSample::zeros(n);
    for k in 0..DESIGN_SAMPLES {
        let t = period * k as f64 / DESIGN_SAMPLES as f64;
        traj.sample(t, &mut r);
        samples.t.push(t);
        samples.q.push(r.q.clone());
        samples.qd.push(r.qd.clone());
        samples.qdd.push(r.qdd.clone());
        samples.tau.push(DVector::zeros(n));
    }
    let st = Stacked::new(model, s, &samples, None, None)?;
    let a = st.matrix(s, f4);
    let sv = a.svd(false, false).singular_values;
    let smax = sv.max();
    let kept: Vec<f64> = sv.iter().copied().filter(|&v| v > 1e-9 * smax).collect();
    let missing = sv.len() - kept.len();
    let smin = kept.iter().copied().fold(f64::INFINITY, f64::min);
    let cond = smax / smin;
    #[allow(clippy::cast_precision_loss)]
    let c = cond.log10() + 10.0 * missing as f64;
    Ok((c, if missing == 0 { cond } else { f64::INFINITY }))
}

/// Settings of the excitation search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignOptions {
    /// Harmonics per joint `L`.
    pub harmonics: usize,
    /// Base angular frequency `ω_f`, rad/s.
    pub omega: f64,
    /// Candidates evaluated.
    pub iterations: usize,
    /// Seed of the search.
    pub seed: u64,
}

/// Designs a Fourier excitation with `opt.harmonics` harmonics of
/// `opt.omega` that minimises the condition number of the regressor of `s` on
/// `model` (Swevers et al. 1997, §IV; Gautier & Khalil 1992): random
/// starts, then a (1+1) evolution strategy with the 1/5 success rule
/// (Rechenberg 1973) over the coefficients, each candidate scaled onto
/// the bounds. Deterministic for a given seed.
///
/// # Errors
/// [`IdentError::Invalid`] for bounds of the wrong length or not positive.
pub fn design(
    model: &Model,
    s: &Structure,
    f4: &DVector<f64>,
    bounds: &ExcitationBounds,
    opt: &DesignOptions,
) -> Result<Excitation, IdentError> {
    let DesignOptions {
        harmonics,
        omega,
        iterations,
        seed,
    } = *opt;
    let n = model.dof();
    for (name, v) in [
        ("centre", &bounds.centre),
        ("amplitude", &bounds.amplitude),
        ("max_velocity", &bounds.max_velocity),
    ] {
        if v.len() != n {
            return Err(IdentError::invalid(
                format!("identification.{name}"),
                format!("{} values for {n} joints", v.len()),
            ));
        }
    }
    for i in 0..n {
        let positive = bounds.amplitude[i] > 0.0 && bounds.max_velocity[i] > 0.0;
        if !bounds.hold[i] && !positive {
            return Err(IdentError::invalid(
                "identification",
                format!(
                    "joint {}: amplitude {} and max_velocity {} must be positive",
                    s.joints[i], bounds.amplitude[i], bounds.max_velocity[i]
                ),
            ));
        }
    }
    let mut rng = SplitMix64(seed);
    let candidate = |rng: &mut SplitMix64| Fourier {
        offset: bounds.centre.clone(),
        omega,
        a: DMatrix::from_fn(n, harmonics, |_, _| rng.uniform(-1.0, 1.0)),
        b: DMatrix::from_fn(n, harmonics, |_, _| rng.uniform(-1.0, 1.0)),
    };
    let starts = 16.min(iterations);
    let mut best: Option<(f64, f64, Fourier)> = None;
    for _ in 0..starts.max(1) {
        let mut t = candidate(&mut rng);
        fit_to_bounds(&mut t, bounds);
        let (c, cond) = cost(model, s, f4, &t)?;
        if best.as_ref().is_none_or(|b| c < b.0) {
            best = Some((c, cond, t));
        }
    }
    let Some((mut best_c, mut best_cond, mut best_t)) = best else {
        unreachable!("at least one start")
    };
    let mut sigma = 0.3;
    let mut successes = 0usize;
    for it in 0..iterations.saturating_sub(starts) {
        let mut t = best_t.clone();
        // perturb relative to the current coefficient scale of each joint
        for i in 0..n {
            let scale =
                t.a.row(i)
                    .abs()
                    .max()
                    .max(t.b.row(i).abs().max())
                    .max(1e-12);
            for l in 0..harmonics {
                t.a[(i, l)] += sigma * scale * gaussian(&mut rng);
                t.b[(i, l)] += sigma * scale * gaussian(&mut rng);
            }
        }
        fit_to_bounds(&mut t, bounds);
        let (c, cond) = cost(model, s, f4, &t)?;
        if c < best_c {
            best_c = c;
            best_cond = cond;
            best_t = t;
            successes += 1;
        }
        if (it + 1) % 20 == 0 {
            // 1/5 success rule
            sigma *= if successes * 5 > 20 { 1.5 } else { 0.82 };
            sigma = sigma.clamp(1e-4, 1.0);
            successes = 0;
        }
    }
    Ok(Excitation {
        trajectory: best_t,
        condition_number: best_cond,
    })
}

/// A standard normal deviate (Box–Muller).
fn gaussian(rng: &mut SplitMix64) -> f64 {
    let u1 = rng.uniform(f64::MIN_POSITIVE, 1.0);
    let u2 = rng.uniform(0.0, 1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
