//! Property tests of the dynamics algorithms on random kinematic trees.
//!
//! Trees have 1..8 bodies, each attached to a random earlier body or to the
//! root (so branches occur), a random joint kind, a random (non-unit) axis,
//! a random joint placement and a random physically valid inertia: positive
//! mass, principal moments built from positive second moments (so the
//! triangle inequality holds), rotated by a random rotation, a random
//! centre of mass and a random inertial-frame orientation.
//!
//! Tolerances. Exact identities (RNEA = M a + C v + G, Y π = RNEA, merged
//! URDF = `Model::new`) are evaluated with O(n²) floating-point operations
//! on trees whose lever arms reach a few metres; rounding stays near 1e-14
//! of the scale of the terms, so `EXACT_TOL = 1e-10` relative to that
//! scale. Ṁ by central differences with h = 1e-6 has truncation error
//! O(h²) ≈ 1e-12 and rounding error ≈ ε/h ≈ 2e-10 relative to ‖M‖‖q̇‖, so
//! `FD_TOL = 1e-6`. The base regressor goes through a least-squares
//! reduction whose conditioning is bounded by the 1e-8 column-independence
//! threshold of `BaseParameters`; `BASE_TOL = 1e-8` relative to ‖Y‖‖π‖
//! covers rounding amplified by that conditioning (the worst error seen
//! over 20 000 random trees is 2e-11).

mod common;

use common::{assert_close_mat, assert_close_vec, is_spd, mdot_fd};
use flexjoint::model::spatial::{rpy_matrix, RigidInertia};
use flexjoint::model::{
    aba, base_regressor, coriolis_matrix, crba, gravity, regressor, regressor_products, rnea,
    BaseParameters, Body, Data, GravityTerm, JointKind, JointLimits, Model, SplitMix64,
};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use proptest::prelude::*;

const EXACT_TOL: f64 = 1e-10;
const FD_TOL: f64 = 1e-6;
const BASE_TOL: f64 = 1e-8;
const H: f64 = 1e-6;
const CASES: u32 = 128;

/// One randomly drawn body.
#[derive(Debug, Clone)]
struct BodySpec {
    /// In [0, 1): selects the root or one of the earlier bodies.
    parent_sel: f64,
    prismatic: bool,
    /// URDF type of a revolute joint: `continuous` instead of `revolute`.
    continuous: bool,
    /// Axis direction (spherical angles) and length (normalised by the model).
    axis_angles: (f64, f64),
    axis_len: f64,
    xyz: [f64; 3],
    rpy: [f64; 3],
    mass: f64,
    /// Second moments of the mass distribution about its principal axes,
    /// per kg: the principal moments are `m (s_y + s_z)` and so on.
    second_moments: [f64; 3],
    /// Orientation of the principal axes in the inertial frame (makes the
    /// URDF tensor full).
    tensor_rpy: [f64; 3],
    /// Inertial frame in the link frame.
    com: [f64; 3],
    inertial_rpy: [f64; 3],
}

impl BodySpec {
    fn parent(&self, i: usize) -> Option<usize> {
        // i + 1 choices: the root or bodies 0..i
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            clippy::cast_precision_loss
        )]
        let k = ((self.parent_sel * (i + 1) as f64) as usize).min(i);
        k.checked_sub(1)
    }

    fn axis(&self) -> Vector3<f64> {
        let (theta, phi) = self.axis_angles;
        Vector3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        ) * self.axis_len
    }

    /// The inertia tensor about the COM in the inertial frame.
    fn tensor(&self) -> Matrix3<f64> {
        let [sx, sy, sz] = self.second_moments;
        let d = Matrix3::from_diagonal(&Vector3::new(sy + sz, sx + sz, sx + sy)) * self.mass;
        let r = rpy_matrix(self.tensor_rpy[0], self.tensor_rpy[1], self.tensor_rpy[2]);
        let t = r * d * r.transpose();
        // exactly symmetric, as a URDF tensor is
        (t + t.transpose()) * 0.5
    }

    fn inertia(&self) -> RigidInertia {
        let r = rpy_matrix(
            self.inertial_rpy[0],
            self.inertial_rpy[1],
            self.inertial_rpy[2],
        );
        let c = Vector3::from(self.com);
        RigidInertia::from_com(self.mass, &c, &(r * self.tensor() * r.transpose()))
    }
}

fn angle() -> impl Strategy<Value = f64> {
    -std::f64::consts::PI..std::f64::consts::PI
}

fn vec3(lo: f64, hi: f64) -> impl Strategy<Value = [f64; 3]> {
    [lo..hi, lo..hi, lo..hi]
}

fn body_spec() -> impl Strategy<Value = BodySpec> {
    (
        (
            0.0..1.0f64,
            any::<bool>(),
            any::<bool>(),
            (0.0..std::f64::consts::PI, angle()),
            0.5..2.0f64,
        ),
        (vec3(-0.5, 0.5), [angle(), angle(), angle()]),
        (
            0.1..5.0f64,
            vec3(0.001, 0.1),
            [angle(), angle(), angle()],
            vec3(-0.3, 0.3),
            [angle(), angle(), angle()],
        ),
    )
        .prop_map(
            |(
                (parent_sel, prismatic, continuous, axis_angles, axis_len),
                (xyz, rpy),
                (mass, second_moments, tensor_rpy, com, inertial_rpy),
            )| BodySpec {
                parent_sel,
                prismatic,
                continuous,
                axis_angles,
                axis_len,
                xyz,
                rpy,
                mass,
                second_moments,
                tensor_rpy,
                com,
                inertial_rpy,
            },
        )
}

fn tree() -> impl Strategy<Value = Vec<BodySpec>> {
    prop::collection::vec(body_spec(), 1..=8)
}

fn build(specs: &[BodySpec]) -> Model {
    let bodies = specs
        .iter()
        .enumerate()
        .map(|(i, s)| Body {
            joint: format!("joint{i}"),
            link: format!("link{i}"),
            kind: if s.prismatic {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            },
            parent: s.parent(i),
            placement_rotation: rpy_matrix(s.rpy[0], s.rpy[1], s.rpy[2]),
            placement_translation: Vector3::from(s.xyz),
            axis: s.axis(),
            inertia: s.inertia(),
            limits: JointLimits::default(),
        })
        .collect();
    Model::new("random_tree", bodies).expect("random tree is a valid model")
}

/// The same tree as URDF text: joint origins with xyz and rpy, raw
/// (non-unit) axes, inertials with origin rpy and full tensors. Numbers are
/// written in Rust's shortest round-trip form, so they parse back exactly.
fn urdf(specs: &[BodySpec]) -> String {
    let mut s = String::from("<robot name=\"random_tree\">\n  <link name=\"root\"/>\n");
    for (i, b) in specs.iter().enumerate() {
        let t = b.tensor();
        let (c, r) = (b.com, b.inertial_rpy);
        s.push_str(&format!(
            "  <link name=\"link{i}\"><inertial><origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/><mass value=\"{}\"/>\
             <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/></inertial></link>\n",
            c[0], c[1], c[2], r[0], r[1], r[2], b.mass,
            t[(0, 0)], t[(0, 1)], t[(0, 2)], t[(1, 1)], t[(1, 2)], t[(2, 2)],
        ));
    }
    for (i, b) in specs.iter().enumerate() {
        let kind = match (b.prismatic, b.continuous) {
            (true, _) => "prismatic",
            (false, true) => "continuous",
            (false, false) => "revolute",
        };
        let parent = b
            .parent(i)
            .map_or_else(|| "root".to_owned(), |p| format!("link{p}"));
        let a = b.axis();
        let limit = if kind == "continuous" {
            ""
        } else {
            "<limit lower=\"-4\" upper=\"4\" effort=\"50\" velocity=\"5\"/>"
        };
        s.push_str(&format!(
            "  <joint name=\"joint{i}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"link{i}\"/>\
             <origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/><axis xyz=\"{} {} {}\"/>{limit}</joint>\n",
            b.xyz[0], b.xyz[1], b.xyz[2], b.rpy[0], b.rpy[1], b.rpy[2], a.x, a.y, a.z,
        ));
    }
    s.push_str("</robot>\n");
    s
}

/// A tree and one state `(q, v, a, vr, ar)` of matching size.
#[allow(clippy::type_complexity)]
fn tree_and_state() -> impl Strategy<Value = (Vec<BodySpec>, [DVector<f64>; 5])> {
    tree().prop_flat_map(|specs| {
        let n = specs.len();
        let v = |r: f64| prop::collection::vec(-r..r, n).prop_map(DVector::from_vec);
        (Just(specs), [v(3.0), v(2.0), v(4.0), v(2.0), v(4.0)])
    })
}

/// ‖M‖, ‖C‖ and ‖G‖ at a state, the scale of the dynamics terms.
fn terms(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> (DMatrix<f64>, DMatrix<f64>, DVector<f64>) {
    let m = crba(model, data, q).unwrap().clone();
    let c = coriolis_matrix(model, data, q, v).unwrap().clone();
    let g = gravity(model, data, q).unwrap().clone();
    (m, c, g)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(CASES))]

    #[test]
    fn mass_matrix_is_symmetric_positive_definite((specs, [q, ..]) in tree_and_state()) {
        let model = build(&specs);
        let mut data = Data::new(&model);
        let m = crba(&model, &mut data, &q).unwrap();
        if let Err(e) = is_spd(m) {
            return Err(TestCaseError::fail(e));
        }
    }

    #[test]
    fn mdot_minus_two_c_is_skew_symmetric((specs, [q, v, ..]) in tree_and_state()) {
        let model = build(&specs);
        let mut data = Data::new(&model);
        let mdot = mdot_fd(&model, &mut data, &q, &v, H);
        let (m, c, _) = terms(&model, &mut data, &q, &v);
        let n = &mdot - &c * 2.0;
        assert_close_mat("Ṁ − 2C skew", &n, &(-n.transpose()), FD_TOL, m.norm() * v.norm());
    }

    #[test]
    fn aba_solves_the_equations_of_motion(
        (specs, [q, v, tau, ..]) in tree_and_state(),
        seed in any::<u64>(),
    ) {
        let model = build(&specs);
        let n = model.dof();
        let mut data = Data::new(&model);
        // armature: zero on some joints, up to 2 kg·m² on others
        let mut rng = SplitMix64(seed);
        let armature = DVector::from_fn(n, |_, _| (rng.uniform(-1.0, 2.0)).max(0.0));
        let (m, c, g) = terms(&model, &mut data, &q, &v);
        let ddq = aba(&model, &mut data, &q, &v, &tau, &armature).unwrap().clone();
        // (M + diag(a)) q̈ + C q̇ + G = τ, and RNEA of q̈ gives τ − a q̈
        let m_a = &m + DMatrix::from_diagonal(&armature);
        let scale = m_a.norm() * ddq.norm() + c.norm() * v.norm() + g.norm() + tau.norm();
        let lhs = &m_a * &ddq + &c * &v + &g;
        assert_close_vec("(M + diag a) q̈ + C q̇ + G = τ", &lhs, &tau, EXACT_TOL, scale);
        let id = rnea(&model, &mut data, &q, &v, &ddq).unwrap().clone();
        let expected = &tau - armature.component_mul(&ddq);
        assert_close_vec("RNEA(q̈) = τ − a q̈", &id, &expected, EXACT_TOL, scale);
    }

    #[test]
    fn rnea_is_m_a_plus_c_v_plus_g((specs, [q, v, a, ..]) in tree_and_state()) {
        let model = build(&specs);
        let mut data = Data::new(&model);
        let (m, c, g) = terms(&model, &mut data, &q, &v);
        let tau = rnea(&model, &mut data, &q, &v, &a).unwrap().clone();
        let scale = m.norm() * a.norm() + c.norm() * v.norm() + g.norm();
        assert_close_vec("RNEA = M a + C v + G", &tau, &(&m * &a + &c * &v + &g), EXACT_TOL, scale);
    }

    #[test]
    fn regressor_times_parameters_is_the_dynamics((specs, [q, v, a, vr, ar]) in tree_and_state()) {
        let model = build(&specs);
        let mut data = Data::new(&model);
        let pi = model.inertial_parameters();
        let (m, c, g) = terms(&model, &mut data, &q, &v);
        // with q̇_r = q̇, q̈_r = q̈: the inverse dynamics
        let tau = rnea(&model, &mut data, &q, &v, &a).unwrap().clone();
        let y = regressor(&model, &mut data, &q, &v, &v, &a).unwrap().clone();
        let scale = m.norm() * a.norm() + c.norm() * v.norm() + g.norm();
        assert_close_vec("Y(q, q̇, q̇, q̈) π = RNEA", &(&y * &pi), &tau, EXACT_TOL, scale);
        // Slotine–Li: M q̈_r + C(q, q̇) q̇_r + G
        let y = regressor(&model, &mut data, &q, &v, &vr, &ar).unwrap().clone();
        let expected = &m * &ar + &c * &vr + &g;
        let scale = m.norm() * ar.norm() + c.norm() * vr.norm() + g.norm();
        assert_close_vec("Y(q, q̇, q̇_r, q̈_r) π", &(&y * &pi), &expected, EXACT_TOL, scale);
    }

    #[test]
    fn regressor_products_are_y_pi_and_y_transpose_r(
        (specs, [q, v, _, vr, ar]) in tree_and_state(),
        seed in any::<u64>(),
    ) {
        let model = build(&specs);
        let n = model.dof();
        let mut data = Data::new(&model);
        // arbitrary (not physically valid) parameters and weights
        let mut rng = SplitMix64(seed);
        let pi = DVector::from_fn(10 * n, |_, _| rng.uniform(-2.0, 2.0));
        let r = DVector::from_fn(n, |_, _| rng.uniform(-2.0, 2.0));
        let y = regressor(&model, &mut data, &q, &v, &vr, &ar).unwrap().clone();
        let mut yt_r = DVector::zeros(10 * n);
        let y_pi = regressor_products(
            &model, &mut data, &q, &v, &vr, &ar, &pi, &r, &mut yt_r, GravityTerm::InRegressor,
        )
        .unwrap()
        .clone();
        let scale = y.norm() * (pi.norm() + r.norm());
        assert_close_vec("Y π", &y_pi, &(&y * &pi), EXACT_TOL, scale);
        assert_close_vec("Yᵀ r", &yt_r, &(y.transpose() * &r), EXACT_TOL, scale);

        // without gravity in the regressor, and the model's own G from the same pass
        let mut free = model.clone();
        free.set_gravity(Vector3::zeros());
        let ys = regressor(&free, &mut data, &q, &v, &vr, &ar).unwrap().clone();
        let g = gravity(&model, &mut data, &q).unwrap().clone();
        let ys_pi = regressor_products(
            &model, &mut data, &q, &v, &vr, &ar, &pi, &r, &mut yt_r, GravityTerm::Separate,
        )
        .unwrap()
        .clone();
        let g2 = data.gravity();
        let scale = ys.norm() * (pi.norm() + r.norm()) + g.norm();
        assert_close_vec("Y_s π", &ys_pi, &(&ys * &pi), EXACT_TOL, scale);
        assert_close_vec("G", g2, &g, EXACT_TOL, scale);
        assert_close_vec("Y_sᵀ r", &yt_r, &(ys.transpose() * &r), EXACT_TOL, scale);
    }

    #[test]
    fn base_regressor_reproduces_the_full_regressor((specs, [q, v, _, vr, ar]) in tree_and_state()) {
        let model = build(&specs);
        let base = BaseParameters::compute(&model).unwrap();
        prop_assert!(!base.is_empty() && base.len() <= 10 * model.dof());
        let pi = model.inertial_parameters();
        let beta = base.from_standard(&pi).unwrap();
        let mut data = Data::new(&model);
        // this state is drawn by proptest, independently of the fixed-seed
        // states BaseParameters::compute sampled
        let y = regressor(&model, &mut data, &q, &v, &vr, &ar).unwrap().clone();
        let yb = base_regressor(&model, &mut data, &base, &q, &v, &vr, &ar).unwrap().clone();
        prop_assert_eq!(yb.shape(), (model.dof(), base.len()));
        let scale = y.norm() * pi.norm();
        assert_close_vec("Y_B β = Y π", &(&yb * &beta), &(&y * &pi), BASE_TOL, scale);
    }

    #[test]
    fn urdf_text_gives_the_same_model((specs, [q, ..]) in tree_and_state()) {
        let direct = build(&specs);
        let text = urdf(&specs);
        let loaded = match Model::from_urdf_str(&text, "random_tree.urdf") {
            Ok(m) => m,
            Err(e) => return Err(TestCaseError::fail(format!("{e}\n{text}"))),
        };
        prop_assert_eq!(loaded.dof(), direct.dof());
        // the loader numbers joints depth-first; map by name
        let perm: Vec<usize> = direct
            .joint_names()
            .map(|name| loaded.joint_index(name).expect("joint present"))
            .collect();
        for (i, &k) in perm.iter().enumerate() {
            let parent = direct.bodies()[i].parent.map(|p| perm[p]);
            prop_assert_eq!(loaded.bodies()[k].parent, parent);
            prop_assert_eq!(loaded.bodies()[k].kind, direct.bodies()[i].kind);
            prop_assert_eq!(&loaded.bodies()[k].link, &direct.bodies()[i].link);
        }
        let n = direct.dof();
        let q_loaded = DVector::from_fn(n, |k, _| q[perm.iter().position(|&p| p == k).unwrap()]);
        let mut dd = Data::new(&direct);
        let mut dl = Data::new(&loaded);
        let m_direct = crba(&direct, &mut dd, &q).unwrap().clone();
        let m_loaded = crba(&loaded, &mut dl, &q_loaded).unwrap();
        let m_back = DMatrix::from_fn(n, n, |i, j| m_loaded[(perm[i], perm[j])]);
        assert_close_mat("URDF M = Model::new M", &m_back, &m_direct, EXACT_TOL, m_direct.norm());
        let g_direct = gravity(&direct, &mut dd, &q).unwrap().clone();
        let g_loaded = gravity(&loaded, &mut dl, &q_loaded).unwrap();
        let g_back = DVector::from_fn(n, |i, _| g_loaded[perm[i]]);
        let weight: f64 = specs.iter().map(|s| s.mass).sum::<f64>() * 9.81;
        assert_close_vec("URDF G = Model::new G", &g_back, &g_direct, EXACT_TOL, weight);
    }
}

/// A tree drawn by the generator above on which the base parameters used to
/// be inaccurate (`‖Y_B β − Y π‖ ≈ 4e-6 ‖Y‖ ‖π‖`, dependent-column
/// coefficients off by 1e-2): `BaseParameters` solved `W_B K = W_D` with
/// nalgebra's SVD, which lost accuracy although `W_B` has condition number
/// ≈ 360. Kept as a fixed case because only ~1 in 3000 random trees hit it.
#[test]
fn base_parameters_of_a_tree_that_defeated_the_svd_solve() {
    let spec = |parent_sel,
                prismatic,
                axis_angles,
                axis_len,
                xyz,
                rpy,
                mass,
                second_moments,
                tensor_rpy,
                com,
                inertial_rpy| BodySpec {
        parent_sel,
        prismatic,
        continuous: false,
        axis_angles,
        axis_len,
        xyz,
        rpy,
        mass,
        second_moments,
        tensor_rpy,
        com,
        inertial_rpy,
    };
    let specs = [
        spec(
            0.2928078486108917,
            true,
            (0.23338470224791844, -2.4330891274069235),
            1.8054304526016247,
            [
                0.029455289580740087,
                0.23187361424304986,
                0.0352571285825528,
            ],
            [-2.877764804740336, -1.89203398728087, -1.880374978971874],
            3.146836021196502,
            [
                0.07248572957857849,
                0.08600374487580899,
                0.008264194940698482,
            ],
            [-0.3877699821630549, -0.576234632644679, -2.835604605019847],
            [
                0.039308656964989204,
                0.17291882390444838,
                -0.16560757446616306,
            ],
            [1.0980970285773324, 2.48450477256222, -2.6787153156604955],
        ),
        spec(
            0.18081811399814418,
            false,
            (2.879653323837495, -2.922705871602116),
            1.7735698938353697,
            [0.2981228522104603, 0.2985662216589189, 0.02684595247127315],
            [0.9782737319255042, 1.172439217984771, 3.014445191880516],
            1.9539323869645082,
            [
                0.08471627717128695,
                0.0820774268237861,
                0.038218933142355284,
            ],
            [-0.262761180108014, 2.8857516183900396, -0.09798829401211792],
            [
                0.2402621022422135,
                -0.12844767778242297,
                0.13098430401073755,
            ],
            [
                0.3231451805348066,
                -0.46428060204203353,
                -3.1083794662715456,
            ],
        ),
        spec(
            0.8540439959145933,
            false,
            (2.4835214728106663, -0.06442091393481003),
            1.2182751854042682,
            [
                0.14388683865231897,
                0.12136089148537173,
                0.06521986952772162,
            ],
            [-1.9107236195687807, -3.1330421780345565, 1.1688664639935233],
            3.365213666762511,
            [0.05888016189642114, 0.0715752106288729, 0.06712618455364575],
            [-2.050179188691184, 2.543770223680448, 2.721001998336422],
            [
                -0.12827773116742106,
                0.02841513854759007,
                0.022049929932560417,
            ],
            [0.5985153055964842, -1.6080729853190194, 1.2266729913026724],
        ),
    ];
    let model = build(&specs);
    let parents: Vec<_> = model.bodies().iter().map(|b| b.parent).collect();
    assert_eq!(parents, [None, None, Some(1)]);
    let base = BaseParameters::compute(&model).unwrap();
    // prismatic body alone: its mass; revolute about a fixed axis: 3;
    // second revolute: 10 − 3 regrouped
    assert_eq!(base.len(), 1 + 3 + 7);
    let pi = model.inertial_parameters();
    let beta = base.from_standard(&pi).unwrap();
    let mut data = Data::new(&model);
    let mut rng = flexjoint::model::SplitMix64(77);
    for _ in 0..20 {
        let s: Vec<DVector<f64>> = (0..4)
            .map(|_| common::random_vec(&mut rng, 3, -2.0, 2.0))
            .collect();
        let y = regressor(&model, &mut data, &s[0], &s[1], &s[2], &s[3])
            .unwrap()
            .clone();
        let yb = base_regressor(&model, &mut data, &base, &s[0], &s[1], &s[2], &s[3]).unwrap();
        assert_close_vec(
            "Y_B β = Y π",
            &(yb * &beta),
            &(&y * &pi),
            BASE_TOL,
            y.norm() * pi.norm(),
        );
        // the projection itself: Y_B P = Y column by column
        let yp = yb * base.projection();
        assert_close_mat("Y_B P = Y", &yp, &y, BASE_TOL, y.norm());
    }
}
