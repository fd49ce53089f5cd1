//! The rigid-body algorithms against closed-form dynamics of textbook
//! robots: the planar 2-link arm, Spong's single link and a prismatic joint
//! along gravity.
//!
//! Tolerance: these are exact identities evaluated in floating point (a few
//! dozen operations on O(1) numbers), so agreement is expected to ~1e-15
//! relative; 1e-9 relative leaves six orders of margin for rounding while
//! any modelling error (a wrong term, sign or axis) gives O(1) errors.

mod common;

use common::{assert_close_mat, assert_close_vec, random_vec};
use flexjoint::model::{
    coriolis_matrix, crba, gravity, kinetic_energy, potential_energy, regressor, rnea, Data, Model,
    SplitMix64,
};
use nalgebra::{DMatrix, DVector, Vector3};

/// Relative tolerance of exact identities (see the module comment).
const TOL: f64 = 1e-9;
const G: f64 = 9.81;
/// Number of random states per check.
const STATES: usize = 200;

/// Parameters of a planar 2-link arm: masses, link length, COM distances
/// along the link and inertias about the COM about the joint axis.
struct TwoLink {
    m1: f64,
    m2: f64,
    l1: f64,
    lc1: f64,
    lc2: f64,
    i1: f64,
    i2: f64,
}

const ARM: TwoLink = TwoLink {
    m1: 1.7,
    m2: 0.9,
    l1: 0.6,
    lc1: 0.27,
    lc2: 0.31,
    i1: 0.051,
    i2: 0.023,
};

impl TwoLink {
    fn mass_matrix(&self, q: &DVector<f64>) -> DMatrix<f64> {
        let c2 = q[1].cos();
        let m11 = self.m1 * self.lc1.powi(2)
            + self.i1
            + self.m2 * (self.l1.powi(2) + self.lc2.powi(2) + 2.0 * self.l1 * self.lc2 * c2)
            + self.i2;
        let m12 = self.m2 * (self.lc2.powi(2) + self.l1 * self.lc2 * c2) + self.i2;
        let m22 = self.m2 * self.lc2.powi(2) + self.i2;
        DMatrix::from_row_slice(2, 2, &[m11, m12, m12, m22])
    }

    /// Christoffel-symbol Coriolis matrix.
    fn coriolis(&self, q: &DVector<f64>, v: &DVector<f64>) -> DMatrix<f64> {
        let h = -self.m2 * self.l1 * self.lc2 * q[1].sin();
        DMatrix::from_row_slice(2, 2, &[h * v[1], h * (v[0] + v[1]), -h * v[0], 0.0])
    }

    fn mdot(&self, q: &DVector<f64>, v: &DVector<f64>) -> DMatrix<f64> {
        let h = -self.m2 * self.l1 * self.lc2 * q[1].sin();
        DMatrix::from_row_slice(2, 2, &[2.0 * h * v[1], h * v[1], h * v[1], 0.0])
    }

    /// Gravity torques with the angles measured from the horizontal link
    /// direction towards "up" (against gravity).
    fn gravity(&self, q: &DVector<f64>) -> DVector<f64> {
        let c1 = q[0].cos();
        let c12 = (q[0] + q[1]).cos();
        DVector::from_vec(vec![
            (self.m1 * self.lc1 + self.m2 * self.l1) * G * c1 + self.m2 * self.lc2 * G * c12,
            self.m2 * self.lc2 * G * c12,
        ])
    }

    fn potential(&self, q: &DVector<f64>) -> f64 {
        G * (self.m1 * self.lc1 * q[0].sin()
            + self.m2 * (self.l1 * q[0].sin() + self.lc2 * (q[0] + q[1]).sin()))
    }
}

/// The arm in the x–z plane: links along x, joints about −y (so that a
/// positive angle lifts the link towards +z), gravity the default −z. The
/// link inertias have a product of inertia `ixz` and different moments about
/// x and z, which must not enter the planar dynamics.
fn two_link_xz(p: &TwoLink) -> Model {
    let urdf = format!(
        r#"<robot name="two_link_xz">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="{lc1} 0 0"/><mass value="{m1}"/>
      <inertia ixx="0.004" ixy="0" ixz="0.001" iyy="{i1}" iyz="0" izz="{iz1}"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="{lc2} 0 0"/><mass value="{m2}"/>
      <inertia ixx="0.002" ixy="0" ixz="-0.0005" iyy="{i2}" iyz="0" izz="{iz2}"/></inertial>
  </link>
  <joint name="shoulder" type="continuous">
    <parent link="base"/><child link="link1"/><axis xyz="0 -1 0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="{l1} 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-10" upper="10" effort="10" velocity="10"/>
  </joint>
</robot>"#,
        lc1 = p.lc1,
        m1 = p.m1,
        i1 = p.i1,
        iz1 = p.i1 + 0.002,
        lc2 = p.lc2,
        m2 = p.m2,
        i2 = p.i2,
        iz2 = p.i2 - 0.001,
        l1 = p.l1,
    );
    Model::from_urdf_str(&urdf, "two_link_xz.urdf").expect("valid URDF")
}

/// The same arm in the x–y plane: joints about z, gravity set to −y so that
/// it lies in the plane of motion.
fn two_link_xy(p: &TwoLink) -> Model {
    let urdf = format!(
        r#"<robot name="two_link_xy">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="{lc1} 0 0"/><mass value="{m1}"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="{i1}"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="{lc2} 0 0"/><mass value="{m2}"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0225" iyz="0" izz="{i2}"/></inertial>
  </link>
  <joint name="shoulder" type="continuous">
    <parent link="base"/><child link="link1"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="link1"/><child link="link2"/><origin xyz="{l1} 0 0"/><axis xyz="0 0 1"/>
  </joint>
</robot>"#,
        lc1 = p.lc1,
        m1 = p.m1,
        i1 = p.i1,
        lc2 = p.lc2,
        m2 = p.m2,
        i2 = p.i2,
        l1 = p.l1,
    );
    let mut model = Model::from_urdf_str(&urdf, "two_link_xy.urdf").expect("valid URDF");
    model.set_gravity(Vector3::new(0.0, -G, 0.0));
    model
}

fn check_two_link(model: &Model, p: &TwoLink, seed: u64) {
    assert_eq!(model.dof(), 2);
    let mut data = Data::new(model);
    let mut rng = SplitMix64(seed);
    for _ in 0..STATES {
        let q = random_vec(&mut rng, 2, -std::f64::consts::PI, std::f64::consts::PI);
        let v = random_vec(&mut rng, 2, -3.0, 3.0);
        let a = random_vec(&mut rng, 2, -5.0, 5.0);
        let m_ref = p.mass_matrix(&q);
        let c_ref = p.coriolis(&q, &v);
        let g_ref = p.gravity(&q);
        let m_scale = m_ref.norm();
        let c_scale = m_scale * v.norm();

        let m = crba(model, &mut data, &q).unwrap().clone();
        assert_close_mat("M", &m, &m_ref, TOL, m_scale);

        let g = gravity(model, &mut data, &q).unwrap().clone();
        assert_close_vec("G", &g, &g_ref, TOL, g_ref.norm() + p.m1 * G);

        let c = coriolis_matrix(model, &mut data, &q, &v).unwrap().clone();
        // C q̇ is unique (the velocity-product term of the dynamics)
        assert_close_vec("C q̇", &(&c * &v), &(&c_ref * &v), TOL, c_scale * v.norm());
        // Ṁ − 2C is skew-symmetric, i.e. C + Cᵀ = Ṁ (closed-form Ṁ)
        let mdot = p.mdot(&q, &v);
        let n = &mdot - &c * 2.0;
        assert_close_mat("Ṁ − 2C skew", &n, &(-n.transpose()), TOL, c_scale);
        assert_close_mat("C + Cᵀ = Ṁ", &(&c + c.transpose()), &mdot, TOL, c_scale);
        // For two joints C is unique: if C and C' both satisfy C + Cᵀ = Ṁ
        // and C q̇ = C' q̇, then D = C − C' is a 2×2 skew matrix with
        // D q̇ = 0, and [[0, d], [−d, 0]] q̇ = 0 with q̇ ≠ 0 forces d = 0.
        // So our factorisation must equal the Christoffel one exactly.
        assert!(v.norm() > 0.0);
        assert_close_mat("C = Christoffel C", &c, &c_ref, TOL, c_scale);

        let tau = rnea(model, &mut data, &q, &v, &a).unwrap().clone();
        let tau_ref = &m_ref * &a + &c_ref * &v + &g_ref;
        let tau_scale = m_scale * a.norm() + c_scale * v.norm() + g_ref.norm();
        assert_close_vec("RNEA", &tau, &tau_ref, TOL, tau_scale);

        // Slotine–Li regressor with a reference velocity different from q̇
        let vr = random_vec(&mut rng, 2, -3.0, 3.0);
        let y = regressor(model, &mut data, &q, &v, &vr, &a)
            .unwrap()
            .clone();
        let yp = &y * model.inertial_parameters();
        let yp_ref = &m_ref * &a + &c_ref * &vr + &g_ref;
        assert_close_vec(
            "Y π",
            &yp,
            &yp_ref,
            TOL,
            m_scale * a.norm() + c_scale * vr.norm() + g_ref.norm(),
        );

        let t = kinetic_energy(model, &mut data, &q, &v).unwrap();
        let t_ref = 0.5 * v.dot(&(&m_ref * &v));
        assert!(
            (t - t_ref).abs() <= TOL * t_ref.abs().max(m_scale * v.norm_squared()),
            "T {t} vs {t_ref}"
        );
        let u = potential_energy(model, &mut data, &q).unwrap();
        let u_ref = p.potential(&q);
        let u_scale = G * (p.m1 * p.lc1 + p.m2 * (p.l1 + p.lc2));
        assert!((u - u_ref).abs() <= TOL * u_scale, "U {u} vs {u_ref}");
    }
}

#[test]
fn two_link_planar_arm_in_the_xz_plane() {
    check_two_link(&two_link_xz(&ARM), &ARM, 1);
}

#[test]
fn two_link_planar_arm_in_the_xy_plane_with_gravity_along_y() {
    check_two_link(&two_link_xy(&ARM), &ARM, 2);
}

#[test]
fn two_link_closed_form_is_consistent() {
    // guards the reference formulas themselves: C q̇ must be the velocity
    // term of the Lagrangian, Ṁ q̇ − ∂T/∂q (closed-form Ṁ, ∂T/∂q by central
    // differences of the closed-form M), and G must be ∂U/∂q. Central
    // differences with h = 1e-6 have truncation error O(h²) ≈ 1e-12 and
    // rounding error ≈ 1e-16/h = 1e-10 relative, hence 1e-6.
    let p = &ARM;
    let mut rng = SplitMix64(3);
    for _ in 0..50 {
        let q = random_vec(&mut rng, 2, -3.0, 3.0);
        let v = random_vec(&mut rng, 2, -3.0, 3.0);
        let h = 1e-6;
        // ∂T/∂q by central differences of the closed-form M: O(h²)
        let mut dtdq = DVector::zeros(2);
        for k in 0..2 {
            let mut qp = q.clone();
            let mut qm = q.clone();
            qp[k] += h;
            qm[k] -= h;
            dtdq[k] = 0.5 * (v.dot(&(p.mass_matrix(&qp) * &v)) - v.dot(&(p.mass_matrix(&qm) * &v)))
                / (2.0 * h);
        }
        let lhs = p.mdot(&q, &v) * &v - dtdq;
        let rhs = p.coriolis(&q, &v) * &v;
        assert_close_vec(
            "closed-form C q̇",
            &lhs,
            &rhs,
            1e-6,
            p.mass_matrix(&q).norm() * v.norm_squared(),
        );
        // and G = ∂U/∂q
        let mut dudq = DVector::zeros(2);
        for k in 0..2 {
            let mut qp = q.clone();
            let mut qm = q.clone();
            qp[k] += h;
            qm[k] -= h;
            dudq[k] = (p.potential(&qp) - p.potential(&qm)) / (2.0 * h);
        }
        assert_close_vec("closed-form G", &dudq, &p.gravity(&q), 1e-6, p.m1 * G);
    }
}

/// Spong's single link: a rigid link on a revolute joint about y, centre of
/// mass at distance `l` from the axis, hanging down (−z) at q = 0, so that
/// `M = I + m l²` and `G = m g l sin q`.
#[test]
fn spong_single_link() {
    let (m, l, i_c) = (2.3, 0.42, 0.037);
    let urdf = format!(
        r#"<robot name="single_link">
  <link name="world"/>
  <link name="link">
    <inertial><origin xyz="0 0 -{l}"/><mass value="{m}"/>
      <inertia ixx="0.041" ixy="0" ixz="0" iyy="{i_c}" iyz="0" izz="0.006"/></inertial>
  </link>
  <joint name="q1" type="continuous">
    <parent link="world"/><child link="link"/><origin xyz="0.1 -0.2 0.5"/><axis xyz="0 1 0"/>
  </joint>
</robot>"#
    );
    let model = Model::from_urdf_str(&urdf, "single_link.urdf").unwrap();
    let mut data = Data::new(&model);
    let mut rng = SplitMix64(4);
    let mass = i_c + m * l * l;
    for _ in 0..STATES {
        let q = random_vec(&mut rng, 1, -std::f64::consts::PI, std::f64::consts::PI);
        let v = random_vec(&mut rng, 1, -4.0, 4.0);
        let a = random_vec(&mut rng, 1, -10.0, 10.0);
        let mm = crba(&model, &mut data, &q).unwrap()[(0, 0)];
        assert!((mm - mass).abs() <= TOL * mass, "M {mm} vs {mass}");
        let g = gravity(&model, &mut data, &q).unwrap()[0];
        let g_ref = m * G * l * q[0].sin();
        assert!((g - g_ref).abs() <= TOL * m * G * l, "G {g} vs {g_ref}");
        // one joint: no Coriolis or centripetal torque
        let c = coriolis_matrix(&model, &mut data, &q, &v).unwrap()[(0, 0)];
        assert!(c.abs() <= TOL * mass * v[0].abs(), "C = {c}");
        let tau = rnea(&model, &mut data, &q, &v, &a).unwrap()[0];
        let tau_ref = mass * a[0] + g_ref;
        assert!(
            (tau - tau_ref).abs() <= TOL * (mass * a[0].abs() + m * G * l),
            "τ {tau} vs {tau_ref}"
        );
        let u = potential_energy(&model, &mut data, &q).unwrap();
        // the joint origin sits at height 0.5
        let u_ref = m * G * (0.5 - l * q[0].cos());
        assert!(
            (u - u_ref).abs() <= TOL * m * G * (0.5 + l),
            "U {u} vs {u_ref}"
        );
        let t = kinetic_energy(&model, &mut data, &q, &v).unwrap();
        let t_ref = 0.5 * mass * v[0] * v[0];
        assert!(
            (t - t_ref).abs() <= TOL * t_ref.max(f64::MIN_POSITIVE),
            "T {t} vs {t_ref}"
        );
    }
}

/// A vertical prismatic joint carrying a pendulum: the prismatic gravity
/// force is the total carried weight at every configuration, its diagonal
/// mass entry the total carried mass; a tilted prismatic joint sees the
/// weight component along its axis.
#[test]
fn prismatic_joint_along_gravity() {
    let (m1, m2, lc) = (3.1, 1.4, 0.35);
    for (axis, factor) in [
        ("0 0 1", 1.0),
        // not normalised in the file: the loader normalises the axis
        ("0 0 2.5", 1.0),
        ("0 0 -1", -1.0),
        // 60° from the vertical in the x–z plane
        ("0.8660254037844386 0 0.5", 0.5),
    ] {
        let urdf = format!(
            r#"<robot name="lift">
  <link name="base"/>
  <link name="carriage">
    <inertial><origin xyz="0.05 0.02 0.1"/><mass value="{m1}"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.04"/></inertial>
  </link>
  <link name="pendulum">
    <inertial><origin xyz="0 0 -{lc}"/><mass value="{m2}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="lift" type="prismatic">
    <parent link="base"/><child link="carriage"/><origin xyz="0 0 0.3" rpy="0 0 0.4"/>
    <axis xyz="{axis}"/><limit lower="-1" upper="1" effort="100" velocity="1"/>
  </joint>
  <joint name="swing" type="continuous">
    <parent link="carriage"/><child link="pendulum"/><origin xyz="0.1 0 0"/><axis xyz="1 0 0"/>
  </joint>
</robot>"#
        );
        let model = Model::from_urdf_str(&urdf, "lift.urdf").unwrap();
        let mut data = Data::new(&model);
        let mut rng = SplitMix64(5);
        let weight = (m1 + m2) * G;
        for _ in 0..STATES {
            let q = DVector::from_vec(vec![rng.uniform(-0.5, 0.5), rng.uniform(-3.0, 3.0)]);
            let g = gravity(&model, &mut data, &q).unwrap()[0];
            assert!(
                (g - factor * weight).abs() <= TOL * weight,
                "axis {axis}: G_lift = {g}, expected {}",
                factor * weight
            );
            let m = crba(&model, &mut data, &q).unwrap()[(0, 0)];
            assert!(
                (m - (m1 + m2)).abs() <= TOL * (m1 + m2),
                "axis {axis}: M_11 = {m}"
            );
            let v = DVector::from_vec(vec![0.0, 0.0]);
            let a = DVector::from_vec(vec![rng.uniform(-2.0, 2.0), 0.0]);
            // swing joint at rest with zero acceleration: the lift force is
            // the carried weight plus (m1 + m2) times the acceleration
            let tau = rnea(&model, &mut data, &q, &v, &a).unwrap()[0];
            let tau_ref = factor * weight + (m1 + m2) * a[0];
            assert!(
                (tau - tau_ref).abs() <= TOL * (weight + (m1 + m2) * a[0].abs()),
                "axis {axis}: τ {tau} vs {tau_ref}"
            );
        }
    }
}
