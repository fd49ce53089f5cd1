//! The dynamics algorithms against the energies they must derive from,
//! by finite differences, on URDF robots with rpy joint origins, skewed
//! axes, branches and fixed joints.
//!
//! Tolerances. Central differences with step h have truncation error
//! O(h²) and rounding error O(ε/h) relative to the differentiated
//! quantity (ε ≈ 2.2e-16); with h = 1e-6 both are below ~1e-9 of the
//! natural scale of the result, so `FD_TOL = 1e-6` relative (to the
//! magnitude of the terms, e.g. ‖M‖·‖q̇‖ for Ṁ) leaves three orders of
//! margin while a wrong term gives O(1). Exact identities (½ q̇ᵀ M q̇,
//! Ṁ = C + Cᵀ up to the difference, merged vs hand-folded models) are
//! checked at `EXACT_TOL = 1e-10`, rounding of O(100) flops being ~1e-14.

mod common;

use common::{
    assert_close_mat, assert_close_vec, euler_lagrange_fd, grad_u_fd, inertial, joint, link,
    mdot_fd, random_vec, robot,
};
use flexjoint::model::{
    coriolis_matrix, crba, gravity, kinetic_energy, potential_energy, rnea, Data, JointKind, Model,
    SplitMix64,
};
use nalgebra::{DVector, Matrix3, Rotation3, Vector3};

const H: f64 = 1e-6;
const FD_TOL: f64 = 1e-6;
const EXACT_TOL: f64 = 1e-10;
const STATES: usize = 25;

/// Three moving joints (revolute, prismatic, revolute) with rpy origins,
/// skewed non-unit axes and inertials with rpy and full tensors.
fn mixed_chain() -> Model {
    let urdf = robot(
        "mixed_chain",
        &[
            link("base", None),
            link(
                "l1",
                Some(&inertial(
                    2.1,
                    [0.1, -0.05, 0.2],
                    [0.3, -0.2, 0.9],
                    [0.05, 0.004, -0.003, 0.04, 0.002, 0.03],
                )),
            ),
            link(
                "l2",
                Some(&inertial(
                    1.3,
                    [-0.07, 0.12, 0.03],
                    [-0.5, 0.4, 0.1],
                    [0.02, -0.001, 0.002, 0.025, -0.003, 0.018],
                )),
            ),
            link(
                "l3",
                Some(&inertial(
                    0.7,
                    [0.2, 0.01, -0.1],
                    [1.1, 0.0, -0.7],
                    [0.008, 0.0005, 0.0, 0.006, 0.001, 0.004],
                )),
            ),
            joint(
                "j1",
                "revolute",
                "base",
                "l1",
                [0.1, 0.2, 0.3],
                [0.2, -0.4, 0.7],
                [0.3, -0.5, 0.81],
            ),
            joint(
                "j2",
                "prismatic",
                "l1",
                "l2",
                [0.0, 0.35, -0.1],
                [-0.6, 0.3, 0.1],
                [1.0, 0.4, -0.3],
            ),
            joint(
                "j3",
                "continuous",
                "l2",
                "l3",
                [0.25, -0.1, 0.05],
                [1.2, 0.5, -0.8],
                [-0.2, 0.9, 0.4],
            ),
        ],
    );
    Model::from_urdf_str(&urdf, "mixed_chain.urdf").unwrap()
}

/// A tree with two branches from the root and a fork at the first link:
///
/// ```text
/// base ─ a1 ─ A1 ─ a2 ─ A2 ─ a3 ─ A3
///    │         └── b2 (prismatic) ─ B2
///    └── c1 ─ C1 ─ c2 ─ C2
/// ```
fn branched_tree() -> Model {
    let i = |m: f64, x: f64| {
        inertial(
            m,
            [x, 0.02, -0.03],
            [0.1, 0.2, -0.3],
            [0.02 * m, 0.001, -0.002, 0.025 * m, 0.0015, 0.03 * m],
        )
    };
    let urdf = robot(
        "branched_tree",
        &[
            link("base", None),
            link("A1", Some(&i(3.0, 0.1))),
            link("A2", Some(&i(2.0, 0.2))),
            link("A3", Some(&i(0.8, 0.05))),
            link("B2", Some(&i(1.1, -0.1))),
            link("C1", Some(&i(1.7, 0.15))),
            link("C2", Some(&i(0.9, 0.12))),
            joint(
                "a1",
                "revolute",
                "base",
                "A1",
                [0.0, 0.0, 0.4],
                [0.0, 0.0, 0.3],
                [0.0, 0.0, 1.0],
            ),
            joint(
                "a2",
                "revolute",
                "A1",
                "A2",
                [0.3, 0.0, 0.1],
                [std::f64::consts::FRAC_PI_2, 0.0, 0.0],
                [0.0, 0.0, 1.0],
            ),
            joint(
                "b2",
                "prismatic",
                "A1",
                "B2",
                [-0.1, 0.2, 0.0],
                [0.0, 0.4, 0.0],
                [0.2, 1.0, 0.1],
            ),
            joint(
                "a3",
                "continuous",
                "A2",
                "A3",
                [0.4, 0.0, 0.0],
                [0.0, -0.3, 0.2],
                [1.0, 1.0, 0.0],
            ),
            joint(
                "c1",
                "revolute",
                "base",
                "C1",
                [0.5, -0.5, 0.0],
                [0.3, 0.1, -0.2],
                [0.0, 1.0, 0.0],
            ),
            joint(
                "c2",
                "revolute",
                "C1",
                "C2",
                [0.0, 0.3, 0.0],
                [0.0, 0.0, 0.0],
                [0.6, 0.0, -0.8],
            ),
        ],
    );
    let m = Model::from_urdf_str(&urdf, "branched_tree.urdf").unwrap();
    let parents: Vec<Option<usize>> = m.bodies().iter().map(|b| b.parent).collect();
    // depth-first numbering, children in file order
    let names: Vec<&str> = m.joint_names().collect();
    assert_eq!(names, ["a1", "a2", "a3", "b2", "c1", "c2"]);
    assert_eq!(parents, [None, Some(0), Some(1), Some(0), None, Some(4)]);
    m
}

// Poses of the fixed-joint chain, shared by the URDF and its hand-folded twin.
const PLATE: ([f64; 3], [f64; 3]) = ([0.05, -0.1, 0.2], [0.1, 0.2, 0.3]);
const J1: ([f64; 3], [f64; 3]) = ([0.0, 0.1, 0.15], [-0.2, 0.0, 0.5]);
const F1: ([f64; 3], [f64; 3]) = ([0.2, 0.05, -0.02], [0.4, -0.3, 0.2]);
const J2: ([f64; 3], [f64; 3]) = ([0.1, 0.0, 0.05], [0.0, 0.6, -0.1]);
const F2: ([f64; 3], [f64; 3]) = ([0.3, 0.0, 0.0], [0.0, 0.0, 1.0]);
const F3: ([f64; 3], [f64; 3]) = ([0.0, 0.04, 0.06], [0.7, 0.0, 0.0]);
const J3: ([f64; 3], [f64; 3]) = ([0.05, 0.05, 0.0], [0.2, 0.2, 0.2]);
const AX1: [f64; 3] = [0.0, 0.2, 1.0];
const AX2: [f64; 3] = [1.0, 0.0, 0.3];
const AX3: [f64; 3] = [0.0, 1.0, 1.0];
/// (mass, com xyz, inertial rpy, tensor) of each link.
type Inl = (f64, [f64; 3], [f64; 3], [f64; 6]);
const PLATE_I: Inl = (
    5.0,
    [0.0, 0.0, 0.01],
    [0.0, 0.0, 0.0],
    [0.1, 0.0, 0.0, 0.1, 0.0, 0.15],
);
const L1_I: Inl = (
    2.0,
    [0.1, 0.0, 0.02],
    [0.1, 0.0, 0.0],
    [0.03, 0.002, 0.0, 0.02, -0.001, 0.025],
);
const L1B_I: Inl = (
    0.6,
    [0.03, -0.02, 0.01],
    [0.0, 0.5, 0.3],
    [0.004, 0.0003, 0.0002, 0.005, 0.0, 0.003],
);
const L2_I: Inl = (
    1.2,
    [0.15, 0.01, 0.0],
    [0.0, 0.0, 0.4],
    [0.01, 0.0, 0.001, 0.012, 0.0, 0.008],
);
const TOOL_I: Inl = (
    0.4,
    [0.0, 0.0, 0.05],
    [0.3, 0.2, 0.1],
    [0.001, 0.0, 0.0, 0.0012, 0.0001, 0.0008],
);
const TIP_I: Inl = (
    0.1,
    [0.01, 0.0, 0.0],
    [0.0, 0.0, 0.0],
    [0.0002, 0.0, 0.0, 0.0002, 0.0, 0.0003],
);
const L3_I: Inl = (
    0.5,
    [0.0, 0.0, 0.1],
    [0.0, -0.2, 0.0],
    [0.003, 0.0, 0.0, 0.003, 0.0, 0.001],
);

fn inl(i: &Inl) -> String {
    inertial(i.0, i.1, i.2, i.3)
}

/// ```text
/// base ═ plate ─ j1 ─ l1 ═ l1b ─ j2 ─ l2 ═ tool ═ tip
///                                          └── j3 (prismatic) ─ l3
/// ```
/// (═ fixed joints). The plate, fixed to the base, carries no dynamics.
fn fixed_chain() -> Model {
    let urdf = robot(
        "fixed_chain",
        &[
            link("base", None),
            link("plate", Some(&inl(&PLATE_I))),
            link("l1", Some(&inl(&L1_I))),
            link("l1b", Some(&inl(&L1B_I))),
            link("l2", Some(&inl(&L2_I))),
            link("tool", Some(&inl(&TOOL_I))),
            link("tip", Some(&inl(&TIP_I))),
            link("l3", Some(&inl(&L3_I))),
            joint(
                "mount",
                "fixed",
                "base",
                "plate",
                PLATE.0,
                PLATE.1,
                [1.0, 0.0, 0.0],
            ),
            joint("j1", "revolute", "plate", "l1", J1.0, J1.1, AX1),
            joint("f1", "fixed", "l1", "l1b", F1.0, F1.1, [1.0, 0.0, 0.0]),
            joint("j2", "revolute", "l1b", "l2", J2.0, J2.1, AX2),
            joint("f2", "fixed", "l2", "tool", F2.0, F2.1, [1.0, 0.0, 0.0]),
            joint("f3", "fixed", "tool", "tip", F3.0, F3.1, [1.0, 0.0, 0.0]),
            joint("j3", "prismatic", "tool", "l3", J3.0, J3.1, AX3),
        ],
    );
    Model::from_urdf_str(&urdf, "fixed_chain.urdf").unwrap()
}

fn rot(rpy: [f64; 3]) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).matrix()
}

fn v3(x: [f64; 3]) -> Vector3<f64> {
    Vector3::new(x[0], x[1], x[2])
}

/// A pose `(R, p)` of a frame in its parent.
type Pose = (Matrix3<f64>, Vector3<f64>);

/// Poses composed, `a ∘ b`.
fn compose(a: Pose, b: Pose) -> Pose {
    (a.0 * b.0, a.1 + a.0 * b.1)
}

fn pose(p: ([f64; 3], [f64; 3])) -> Pose {
    (rot(p.1), v3(p.0))
}

const IDENTITY: ([f64; 3], [f64; 3]) = ([0.0; 3], [0.0; 3]);

/// Mass, centre of mass and inertia about it of several link inertials,
/// each given with the pose of its link in the target frame, folded by hand
/// (parallel-axis theorem, not the crate's spatial inertia).
fn fold(parts: &[(&Inl, Pose)]) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let mass: f64 = parts.iter().map(|(i, _)| i.0).sum();
    let coms: Vec<Vector3<f64>> = parts.iter().map(|(i, (e, r))| r + e * v3(i.1)).collect();
    let com = parts
        .iter()
        .zip(&coms)
        .map(|((i, _), c)| c * i.0)
        .sum::<Vector3<f64>>()
        / mass;
    let mut inertia = Matrix3::zeros();
    for ((i, (e, _)), c) in parts.iter().zip(&coms) {
        let t = i.3;
        let tensor = Matrix3::new(t[0], t[1], t[2], t[1], t[3], t[4], t[2], t[4], t[5]);
        let r = e * rot(i.2);
        let d = c - com;
        inertia += r * tensor * r.transpose()
            + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * i.0;
    }
    (mass, com, inertia)
}

fn folded_inertial(f: (f64, Vector3<f64>, Matrix3<f64>)) -> String {
    let (m, c, i) = f;
    inertial(
        m,
        [c.x, c.y, c.z],
        [0.0; 3],
        [
            i[(0, 0)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 1)],
            i[(1, 2)],
            i[(2, 2)],
        ],
    )
}

fn folded_joint(
    name: &str,
    kind: &str,
    parent: &str,
    child: &str,
    p: Pose,
    axis: [f64; 3],
) -> String {
    let (r, pi, y) = Rotation3::from_matrix_unchecked(p.0).euler_angles();
    joint(
        name,
        kind,
        parent,
        child,
        [p.1.x, p.1.y, p.1.z],
        [r, pi, y],
        axis,
    )
}

/// [`fixed_chain`] with every fixed link folded into its moving body by
/// hand: three links and three joints, no fixed joints.
fn fixed_chain_folded() -> Model {
    let l1 = fold(&[(&L1_I, pose(IDENTITY)), (&L1B_I, pose(F1))]);
    let tip_in_l2 = compose(pose(F2), pose(F3));
    let l2 = fold(&[
        (&L2_I, pose(IDENTITY)),
        (&TOOL_I, pose(F2)),
        (&TIP_I, tip_in_l2),
    ]);
    let urdf = robot(
        "fixed_chain_folded",
        &[
            link("base", None),
            link("l1", Some(&folded_inertial(l1))),
            link("l2", Some(&folded_inertial(l2))),
            link("l3", Some(&inl(&L3_I))),
            folded_joint(
                "j1",
                "revolute",
                "base",
                "l1",
                compose(pose(PLATE), pose(J1)),
                AX1,
            ),
            folded_joint(
                "j2",
                "revolute",
                "l1",
                "l2",
                compose(pose(F1), pose(J2)),
                AX2,
            ),
            folded_joint(
                "j3",
                "prismatic",
                "l2",
                "l3",
                compose(pose(F2), pose(J3)),
                AX3,
            ),
        ],
    );
    Model::from_urdf_str(&urdf, "fixed_chain_folded.urdf").unwrap()
}

fn robots() -> Vec<Model> {
    vec![mixed_chain(), branched_tree(), fixed_chain()]
}

/// A random state: revolute angles in (−π, π), prismatic positions in
/// (−0.5, 0.5) m, velocities and accelerations of order one.
fn state(model: &Model, rng: &mut SplitMix64) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
    let q = DVector::from_iterator(
        model.dof(),
        model.bodies().iter().map(|b| match b.kind {
            JointKind::Revolute => rng.uniform(-std::f64::consts::PI, std::f64::consts::PI),
            JointKind::Prismatic => rng.uniform(-0.5, 0.5),
        }),
    );
    let v = random_vec(rng, model.dof(), -2.0, 2.0);
    let a = random_vec(rng, model.dof(), -3.0, 3.0);
    (q, v, a)
}

#[test]
fn mdot_by_differences_equals_c_plus_c_transpose() {
    for model in robots() {
        let mut data = Data::new(&model);
        let mut rng = SplitMix64(11);
        for _ in 0..STATES {
            let (q, v, _) = state(&model, &mut rng);
            let mdot = mdot_fd(&model, &mut data, &q, &v, H);
            let m_norm = crba(&model, &mut data, &q).unwrap().norm();
            let c = coriolis_matrix(&model, &mut data, &q, &v).unwrap().clone();
            assert_close_mat(
                &format!("{}: Ṁ = C + Cᵀ", model.name()),
                &(&c + c.transpose()),
                &mdot,
                FD_TOL,
                m_norm * v.norm(),
            );
            // and so Ṁ − 2C is skew-symmetric
            let n = &mdot - &c * 2.0;
            assert_close_mat(
                &format!("{}: Ṁ − 2C skew", model.name()),
                &n,
                &(-n.transpose()),
                FD_TOL,
                m_norm * v.norm(),
            );
        }
    }
}

#[test]
fn gravity_is_the_gradient_of_the_potential_energy() {
    for model in robots() {
        let mut data = Data::new(&model);
        let mut rng = SplitMix64(12);
        let weight: f64 = model.bodies().iter().map(|b| b.inertia.mass).sum::<f64>() * 9.81;
        for _ in 0..STATES {
            let (q, _, _) = state(&model, &mut rng);
            let du = grad_u_fd(&model, &mut data, &q, H);
            let g = gravity(&model, &mut data, &q).unwrap().clone();
            // scale: the total weight times a metre-sized lever arm
            assert_close_vec(
                &format!("{}: G = ∂U/∂q", model.name()),
                &g,
                &du,
                FD_TOL,
                weight,
            );
        }
    }
}

#[test]
fn rnea_satisfies_the_euler_lagrange_equations() {
    for model in robots() {
        let mut data = Data::new(&model);
        let mut rng = SplitMix64(13);
        for _ in 0..STATES {
            let (q, v, a) = state(&model, &mut rng);
            let el = euler_lagrange_fd(&model, &mut data, &q, &v, &a, H);
            let m_norm = crba(&model, &mut data, &q).unwrap().norm();
            let g_norm = gravity(&model, &mut data, &q).unwrap().norm();
            let tau = rnea(&model, &mut data, &q, &v, &a).unwrap().clone();
            let scale = m_norm * (a.norm() + v.norm_squared()) + g_norm;
            assert_close_vec(
                &format!("{}: RNEA = Euler–Lagrange", model.name()),
                &tau,
                &el,
                FD_TOL,
                scale,
            );
        }
    }
}

#[test]
fn kinetic_energy_is_half_the_mass_matrix_quadratic_form() {
    for model in robots() {
        let mut data = Data::new(&model);
        let mut rng = SplitMix64(14);
        for _ in 0..STATES {
            let (q, v, _) = state(&model, &mut rng);
            let m = crba(&model, &mut data, &q).unwrap().clone();
            let t = kinetic_energy(&model, &mut data, &q, &v).unwrap();
            let t_ref = 0.5 * v.dot(&(&m * &v));
            assert!(
                (t - t_ref).abs() <= EXACT_TOL * m.norm() * v.norm_squared(),
                "{}: T = {t}, ½ q̇ᵀ M q̇ = {t_ref}",
                model.name()
            );
            assert!(t > 0.0, "{}: T = {t} for q̇ ≠ 0", model.name());
        }
    }
}

#[test]
fn coriolis_times_velocity_is_the_rnea_velocity_term() {
    for model in robots() {
        let mut data = Data::new(&model);
        let mut rng = SplitMix64(15);
        for _ in 0..STATES {
            let (q, v, _) = state(&model, &mut rng);
            let zero = DVector::zeros(model.dof());
            let g = gravity(&model, &mut data, &q).unwrap().clone();
            let bias = rnea(&model, &mut data, &q, &v, &zero).unwrap() - &g;
            let m_norm = crba(&model, &mut data, &q).unwrap().norm();
            let c = coriolis_matrix(&model, &mut data, &q, &v).unwrap().clone();
            assert_close_vec(
                &format!("{}: C q̇", model.name()),
                &(&c * &v),
                &bias,
                EXACT_TOL,
                m_norm * v.norm_squared() + g.norm(),
            );
        }
    }
}

#[test]
fn fixed_links_are_merged_into_their_moving_body() {
    let merged = fixed_chain();
    let folded = fixed_chain_folded();
    assert_eq!(merged.dof(), 3);
    assert_eq!(
        merged.joint_names().collect::<Vec<_>>(),
        folded.joint_names().collect::<Vec<_>>()
    );
    // the plate on the fixed base is not part of any body: total moving
    // mass is l1 + l1b + l2 + tool + tip + l3
    let total: f64 = merged.bodies().iter().map(|b| b.inertia.mass).sum();
    let expected = L1_I.0 + L1B_I.0 + L2_I.0 + TOOL_I.0 + TIP_I.0 + L3_I.0;
    assert!(
        (total - expected).abs() <= EXACT_TOL * expected,
        "moving mass {total} vs {expected}"
    );
    let mut dm = Data::new(&merged);
    let mut df = Data::new(&folded);
    let mut rng = SplitMix64(16);
    for _ in 0..STATES {
        let (q, v, a) = state(&merged, &mut rng);
        let m1 = crba(&merged, &mut dm, &q).unwrap().clone();
        let m2 = crba(&folded, &mut df, &q).unwrap().clone();
        assert_close_mat("merged M = folded M", &m1, &m2, EXACT_TOL, m2.norm());
        let g1 = gravity(&merged, &mut dm, &q).unwrap().clone();
        let g2 = gravity(&folded, &mut df, &q).unwrap().clone();
        assert_close_vec("merged G = folded G", &g1, &g2, EXACT_TOL, expected * 9.81);
        let t1 = rnea(&merged, &mut dm, &q, &v, &a).unwrap().clone();
        let t2 = rnea(&folded, &mut df, &q, &v, &a).unwrap().clone();
        let scale = m2.norm() * (a.norm() + v.norm_squared()) + g2.norm();
        assert_close_vec("merged τ = folded τ", &t1, &t2, EXACT_TOL, scale);
        let u1 = potential_energy(&merged, &mut dm, &q).unwrap();
        let u2 = potential_energy(&folded, &mut df, &q).unwrap();
        assert!(
            (u1 - u2).abs() <= EXACT_TOL * expected * 9.81,
            "U {u1} vs {u2}"
        );
    }
}
