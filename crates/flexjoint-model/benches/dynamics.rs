//! Criterion benchmarks of the dynamics algorithms.
//!
//! - `arm7/*`, `rcmm/*`: forward_kinematics, rnea, crba,
//!   mass_matrix_and_bias, gravity, coriolis_matrix and regressor on the
//!   7-DoF arm of robots/arm7/arm7.urdf and the 3-DoF RCMM of
//!   robots/rcmm/rcmm.urdf;
//! - `chain_rnea/N`, `chain_crba/N`: rnea and crba on generated serial
//!   chains of N = 3 … 30 links, to show how the cost grows with the number
//!   of joints;
//! - `chain_forward_crba/N`, `chain_forward_aba/N`: forward dynamics
//!   `q̈ = (M + diag a)⁻¹ (τ − C q̇ − G)` on the same chains, by
//!   mass_matrix_and_bias with a Cholesky solve and by aba, which sets the
//!   size above which the native plant switches to aba.
//!
//! Each iteration uses the next of 64 random states (q inside the joint
//! limits, velocities and accelerations in [−2, 2]). Run with
//! `cargo bench -p flexjoint-model --bench dynamics`; results are recorded
//! in docs/benchmarks.md.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexjoint_model::linalg::cholesky_solve_in_place;
use flexjoint_model::{
    aba, coriolis_matrix, crba, forward_kinematics, gravity, mass_matrix_and_bias, regressor, rnea,
    Data, Model, RandomStates,
};
use nalgebra::{DMatrix, DVector};

/// Number of precomputed random states cycled through.
const STATES: usize = 64;

/// Chain lengths of the scaling benchmarks.
const CHAIN_LENGTHS: [usize; 6] = [3, 5, 10, 15, 20, 30];

/// URDF of a serial chain of `n` revolute links, axes alternating z / y,
/// each link 0.3 m long with 2 kg and a cylinder-like inertia.
fn chain_urdf(n: usize) -> String {
    let mut s = String::from("<robot name=\"chain\"><link name=\"l0\"/>\n");
    for i in 1..=n {
        let axis = if i % 2 == 1 { "0 0 1" } else { "0 1 0" };
        let z = if i == 1 { 0.0 } else { 0.3 };
        s += &format!(
            "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{p}\"/><child link=\"l{i}\"/>\
             <origin xyz=\"0 0 {z}\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-2.9\" upper=\"2.9\" effort=\"100\" velocity=\"2\"/></joint>\n\
             <link name=\"l{i}\"><inertial><origin xyz=\"0 0.01 0.15\"/><mass value=\"2\"/>\
             <inertia ixx=\"0.017\" ixy=\"0\" ixz=\"0\" iyy=\"0.018\" iyz=\"0.0005\" izz=\"0.004\"/>\
             </inertial></link>\n",
            p = i - 1
        );
    }
    s + "</robot>"
}

/// Every algorithm on the robot of `urdf` (relative to the workspace root),
/// in the benchmark group `name`.
fn robot(c: &mut Criterion, name: &str, urdf: &str, dof: usize) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(urdf);
    let model = Model::from_urdf_file(&path).expect("robot URDF loads");
    assert_eq!(model.dof(), dof);
    let st = RandomStates::new(&model, STATES, 0xBE_AC_11);
    let mut data = Data::new(&model);
    let mut g = c.benchmark_group(name);
    let mut k = 0usize;
    let mut next = || {
        k = (k + 1) % STATES;
        k
    };
    g.bench_function("forward_kinematics", |b| {
        b.iter(|| {
            let s = next();
            let _ = black_box(forward_kinematics(&model, &mut data, &st.q[s]));
        });
    });
    g.bench_function("rnea", |b| {
        b.iter(|| {
            let s = next();
            let _ = black_box(rnea(&model, &mut data, &st.q[s], &st.v[s], &st.a[s]));
        });
    });
    g.bench_function("crba", |b| {
        b.iter(|| {
            let s = next();
            let _ = black_box(crba(&model, &mut data, &st.q[s]));
        });
    });
    g.bench_function("mass_matrix_and_bias", |b| {
        b.iter(|| {
            let s = next();
            let _ = black_box(mass_matrix_and_bias(&model, &mut data, &st.q[s], &st.v[s]));
        });
    });
    g.bench_function("gravity", |b| {
        b.iter(|| {
            let s = next();
            let _ = black_box(gravity(&model, &mut data, &st.q[s]));
        });
    });
    g.bench_function("coriolis_matrix", |b| {
        b.iter(|| {
            let s = next();
            let _ = black_box(coriolis_matrix(&model, &mut data, &st.q[s], &st.v[s]));
        });
    });
    g.bench_function("regressor", |b| {
        b.iter(|| {
            let s = next();
            let _ = black_box(regressor(
                &model, &mut data, &st.q[s], &st.v[s], &st.vr[s], &st.a[s],
            ));
        });
    });
    g.finish();
}

fn arm7(c: &mut Criterion) {
    robot(c, "arm7", "robots/arm7/arm7.urdf", 7);
}

fn rcmm(c: &mut Criterion) {
    robot(c, "rcmm", "robots/rcmm/rcmm.urdf", 3);
}

fn chains(c: &mut Criterion) {
    let models: Vec<Model> = CHAIN_LENGTHS
        .iter()
        .map(|&n| {
            Model::from_urdf_str(&chain_urdf(n), "chain.urdf").expect("generated chain loads")
        })
        .collect();
    let mut k = 0usize;
    let mut next = || {
        k = (k + 1) % STATES;
        k
    };
    let mut g = c.benchmark_group("chain_rnea");
    for model in &models {
        let st = RandomStates::new(model, STATES, 0xBE_AC_11);
        let mut data = Data::new(model);
        g.bench_with_input(BenchmarkId::from_parameter(model.dof()), model, |b, m| {
            b.iter(|| {
                let s = next();
                let _ = black_box(rnea(m, &mut data, &st.q[s], &st.v[s], &st.a[s]));
            });
        });
    }
    g.finish();
    let mut g = c.benchmark_group("chain_crba");
    for model in &models {
        let st = RandomStates::new(model, STATES, 0xBE_AC_11);
        let mut data = Data::new(model);
        g.bench_with_input(BenchmarkId::from_parameter(model.dof()), model, |b, m| {
            b.iter(|| {
                let s = next();
                let _ = black_box(crba(m, &mut data, &st.q[s]));
            });
        });
    }
    g.finish();
    let mut g = c.benchmark_group("chain_forward_crba");
    for model in &models {
        let n = model.dof();
        let st = RandomStates::new(model, STATES, 0xBE_AC_11);
        let mut data = Data::new(model);
        let mut m = DMatrix::zeros(n, n);
        let mut rhs = DVector::zeros(n);
        g.bench_with_input(BenchmarkId::from_parameter(n), model, |b, model| {
            b.iter(|| {
                let s = next();
                let _ = mass_matrix_and_bias(model, &mut data, &st.q[s], &st.v[s]);
                m.copy_from(data.mass_matrix());
                for i in 0..n {
                    m[(i, i)] += 0.5;
                    rhs[i] = st.a[s][i] - data.tau()[i];
                }
                black_box(cholesky_solve_in_place(&mut m, &mut rhs));
            });
        });
    }
    g.finish();
    let mut g = c.benchmark_group("chain_forward_aba");
    for model in &models {
        let st = RandomStates::new(model, STATES, 0xBE_AC_11);
        let mut data = Data::new(model);
        let armature = DVector::from_element(model.dof(), 0.5);
        g.bench_with_input(BenchmarkId::from_parameter(model.dof()), model, |b, m| {
            b.iter(|| {
                let s = next();
                let _ = black_box(aba(m, &mut data, &st.q[s], &st.v[s], &st.a[s], &armature));
            });
        });
    }
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = arm7, rcmm, chains
}
criterion_main!(benches);
