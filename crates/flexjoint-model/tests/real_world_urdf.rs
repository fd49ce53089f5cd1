//! A catalogue of shapes found in public robot descriptions: point-mass
//! tool frames, thin rods, massless intermediate links of spherical joints
//! written as three revolute joints, triangle violations with and without
//! repair, continuous joints and a 36-joint tree. Each must load (or be
//! refused with one line naming the link or joint), and the loaded model
//! must have a positive definite `M(q)` and satisfy `RNEA = M a + C v + G`.

use flexjoint_model::{
    coriolis_matrix, crba, gravity, rnea, Data, Model, ModelError, RandomStates, UrdfOptions,
};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// `<inertial>` with mass `m`, centre of mass `c` and diagonal moments.
fn inertial(m: f64, c: [f64; 3], i: [f64; 3]) -> String {
    format!(
        r#"<inertial><origin xyz="{} {} {}"/><mass value="{m}"/><inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/></inertial>"#,
        c[0], c[1], c[2], i[0], i[1], i[2]
    )
}

fn link(name: &str, inertial: &str) -> String {
    format!(r#"<link name="{name}">{inertial}</link>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, xyz: [f64; 3], axis: &str) -> String {
    let limit = if kind == "revolute" || kind == "prismatic" {
        r#"<limit lower="-2" upper="2" effort="50" velocity="3"/>"#
    } else {
        ""
    };
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><origin xyz="{} {} {}"/><axis xyz="{axis}"/>{limit}</joint>"#,
        xyz[0], xyz[1], xyz[2]
    )
}

fn robot(name: &str, parts: &[String]) -> String {
    format!("<robot name=\"{name}\">\n{}\n</robot>", parts.join("\n"))
}

/// A spherical joint written as three revolute joints about x, y and z
/// through two massless links, ending in `child`.
fn spherical(prefix: &str, parent: &str, child: &str, at: [f64; 3], out: &mut Vec<String>) {
    let (a, b) = (format!("{prefix}_x_link"), format!("{prefix}_y_link"));
    out.push(link(&a, ""));
    out.push(link(&b, ""));
    out.push(joint(
        &format!("{prefix}_x"),
        "revolute",
        parent,
        &a,
        at,
        "1 0 0",
    ));
    out.push(joint(
        &format!("{prefix}_y"),
        "revolute",
        &a,
        &b,
        [0.0; 3],
        "0 1 0",
    ));
    out.push(joint(
        &format!("{prefix}_z"),
        "revolute",
        &b,
        child,
        [0.0; 3],
        "0 0 1",
    ));
}

/// Loads, then checks `M(q)` positive definite and `RNEA = M a + C v + G`
/// at random states within the limits.
fn check_dynamics(model: &Model) {
    let mut data = Data::new(model);
    let states = RandomStates::new(model, 8, 42);
    for k in 0..states.q.len() {
        let (q, v, a) = (&states.q[k], &states.v[k], &states.a[k]);
        let m: DMatrix<f64> = crba(model, &mut data, q).unwrap().clone();
        assert!(
            m.clone().cholesky().is_some(),
            "{}: M(q) not positive definite at q = {q}",
            model.name()
        );
        let c = coriolis_matrix(model, &mut data, q, v).unwrap().clone();
        let g = gravity(model, &mut data, q).unwrap().clone();
        let tau = rnea(model, &mut data, q, v, a).unwrap().clone();
        let sum = &m * a + &c * v + &g;
        let scale = tau.amax().max(sum.amax()).max(1e-12);
        assert!(
            (&tau - &sum).amax() <= 1e-9 * scale,
            "{}: RNEA {tau} vs M a + C v + G {sum}",
            model.name()
        );
    }
}

fn load(xml: &str, name: &str) -> Result<Model, ModelError> {
    Model::from_urdf_str(xml, name)
}

fn one_line(e: &ModelError) -> String {
    let s = e.to_string();
    assert!(!s.contains('\n'), "{s}");
    s
}

const ARM: [f64; 3] = [0.02, 0.02, 0.004];

#[test]
fn point_mass_tool_frame_on_a_fixed_joint() {
    let xml = robot(
        "tool",
        &[
            link("base", ""),
            link("arm", &inertial(2.0, [0.0, 0.0, 0.2], ARM)),
            link("tool0", &inertial(1e-9, [0.0; 3], [0.0; 3])),
            joint("j1", "revolute", "base", "arm", [0.0; 3], "0 1 0"),
            joint(
                "tool_fix",
                "fixed",
                "arm",
                "tool0",
                [0.0, 0.0, 0.4],
                "1 0 0",
            ),
        ],
    );
    let m = load(&xml, "tool.urdf").unwrap();
    assert!(m.warnings().is_empty(), "{:?}", m.warnings());
    check_dynamics(&m);
}

#[test]
fn moving_point_mass_and_thin_rods() {
    // a pendulum bob without rotational inertia, then a thin rod whose
    // axis is along a rotated direction (the smallest moment rounds to
    // about -1e-20) hanging from it
    let rod = r#"<inertial><origin xyz="0 0 -0.15" rpy="0.3 -0.7 1.1"/><mass value="0.3"/><inertia ixx="0" ixy="0" ixz="0" iyy="1.2e-4" iyz="0" izz="1.2e-4"/></inertial>"#;
    let xml = robot(
        "rods",
        &[
            link("base", ""),
            link("bob", &inertial(1.0, [0.0, 0.0, -0.5], [0.0; 3])),
            link("rod", rod),
            joint("j1", "continuous", "base", "bob", [0.0; 3], "0 1 0"),
            joint("j2", "revolute", "bob", "rod", [0.0, 0.0, -0.5], "1 0 0"),
        ],
    );
    let m = load(&xml, "rods.urdf").unwrap();
    assert!(m.warnings().is_empty());
    // principal moments of the bob: a point mass
    assert!(m.bodies()[0].inertia.inertia_com().amax() < 1e-15);
    check_dynamics(&m);
    // a thin rod in its own axes: moments (0, I, I), the triangle
    // inequality holds with equality
    let xml = robot(
        "rod",
        &[
            link("base", ""),
            link(
                "rod",
                &inertial(0.3, [0.1, 0.0, 0.0], [0.0, 1.2e-4, 1.2e-4]),
            ),
            joint("j", "revolute", "base", "rod", [0.0; 3], "0 0 1"),
        ],
    );
    check_dynamics(&load(&xml, "rod.urdf").unwrap());
}

#[test]
fn massless_intermediate_links_of_spherical_joints() {
    let mut parts = vec![
        link("pelvis", ""),
        link(
            "thigh",
            &inertial(5.0, [0.0, 0.0, -0.2], [0.08, 0.08, 0.01]),
        ),
        link(
            "shin",
            &inertial(3.0, [0.0, 0.0, -0.2], [0.05, 0.05, 0.005]),
        ),
    ];
    spherical("hip", "pelvis", "thigh", [0.0, 0.1, 0.0], &mut parts);
    parts.push(joint(
        "knee",
        "revolute",
        "thigh",
        "shin",
        [0.0, 0.0, -0.4],
        "0 1 0",
    ));
    let m = load(&robot("leg", &parts), "leg.urdf").unwrap();
    assert_eq!(m.dof(), 4);
    // one warning per massless moving body, naming it
    assert_eq!(m.warnings().len(), 2, "{:?}", m.warnings());
    assert!(m.warnings()[0].contains("link 'hip_x_link'") && m.warnings()[0].contains("no mass"));
    assert!(m.warnings().iter().all(|w| !w.contains('\n')));
    check_dynamics(&m);
}

#[test]
fn a_joint_that_moves_nothing_is_named() {
    // a massless leaf: its joint has nothing to move
    let xml = robot(
        "leaf",
        &[
            link("base", ""),
            link("arm", &inertial(1.0, [0.0, 0.0, 0.2], ARM)),
            link("flange", ""),
            joint("j1", "revolute", "base", "arm", [0.0; 3], "0 1 0"),
            joint("j2", "revolute", "arm", "flange", [0.0, 0.0, 0.4], "0 0 1"),
        ],
    );
    let e = load(&xml, "leaf.urdf").unwrap_err();
    let s = one_line(&e);
    assert!(
        s.contains("joint 'j2'")
            && s.contains("has no inertia about its axis: its subtree is massless"),
        "{s}"
    );
    // a point mass at the centre of a spherical joint: no inertia about
    // any of its axes
    let mut parts = vec![
        link("base", ""),
        link("ball", &inertial(1.0, [0.0; 3], [0.0; 3])),
    ];
    spherical("s", "base", "ball", [0.0; 3], &mut parts);
    let s = one_line(&load(&robot("ball", &parts), "ball.urdf").unwrap_err());
    assert!(
        s.contains("joint 's_x'") && s.contains("no inertia about its axis at q = ["),
        "{s}"
    );
    // a point mass off the centre: the motion about the axis through it is
    // lost, so the third joint adds nothing
    let mut parts = vec![
        link("base", ""),
        link("ball", &inertial(1.0, [0.0, 0.0, 0.3], [0.0; 3])),
    ];
    spherical("s", "base", "ball", [0.0; 3], &mut parts);
    let s = one_line(&load(&robot("ball", &parts), "ball.urdf").unwrap_err());
    assert!(s.contains("joint 's_z'"), "{s}");
}

#[test]
fn triangle_violations_are_refused_with_a_way_forward_or_repaired() {
    // principal moments violating I1 + I2 >= I3 by 20 %
    let bad = inertial(0.4, [0.0, 0.0, 0.05], [1e-4, 1e-4, 2.5e-4]);
    let xml = robot(
        "hand",
        &[
            link("palm", ""),
            link("finger", &bad),
            joint("f1", "revolute", "palm", "finger", [0.0; 3], "1 0 0"),
        ],
    );
    let s = one_line(&load(&xml, "hand.urdf").unwrap_err());
    assert!(
        s.contains("hand.urdf: link 'finger'")
            && s.contains("triangle inequality")
            && s.contains("1e-4, 1e-4, 2.5e-4")
            && s.contains("20.000 %")
            && s.contains("--repair-inertia")
            && s.contains("repair_inertia = true"),
        "{s}"
    );
    let repaired = Model::from_urdf_str_with(
        &xml,
        "hand.urdf",
        UrdfOptions {
            repair_inertia: true,
        },
    )
    .unwrap();
    let w = repaired.warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].starts_with("hand.urdf: link 'finger': inertia repaired")
            && w[0].contains("-> 1.25e-4, 1.25e-4, 2.5e-4 kg·m²"),
        "{}",
        w[0]
    );
    let i = repaired.bodies()[0].inertia.inertia_com();
    let want = Matrix3::from_diagonal(&Vector3::new(1.25e-4, 1.25e-4, 2.5e-4));
    assert!((i - want).amax() < 1e-15, "{i}");
    check_dynamics(&repaired);
    // negative mass is never repaired
    let xml = robot(
        "neg",
        &[
            link("palm", ""),
            link("finger", &inertial(-0.4, [0.0; 3], [1e-4, 1e-4, 1e-4])),
            joint("f1", "revolute", "palm", "finger", [0.0; 3], "1 0 0"),
        ],
    );
    let s = one_line(
        &Model::from_urdf_str_with(
            &xml,
            "neg.urdf",
            UrdfOptions {
                repair_inertia: true,
            },
        )
        .unwrap_err(),
    );
    assert!(
        s.contains("link 'finger'")
            && s.contains("negative mass -0.4")
            && s.contains("not repairable"),
        "{s}"
    );
}

#[test]
fn continuous_joints_and_prismatic_joints() {
    let xml = robot(
        "wheel",
        &[
            link("base", ""),
            link("slide", &inertial(2.0, [0.0; 3], [0.01, 0.01, 0.01])),
            link("wheel", &inertial(0.5, [0.0; 3], [1e-3, 2e-3, 1e-3])),
            joint("rail", "prismatic", "base", "slide", [0.0; 3], "1 0 0"),
            joint(
                "spin",
                "continuous",
                "slide",
                "wheel",
                [0.0, 0.1, 0.0],
                "0 1 0",
            ),
        ],
    );
    let m = load(&xml, "wheel.urdf").unwrap();
    assert!(m.bodies()[1].limits.lower.is_infinite());
    check_dynamics(&m);
}

/// A humanoid-like tree of 36 moving joints: a three-joint spine through
/// massless links, a neck, two seven-joint arms with spherical shoulders
/// and wrists, two grippers of two fingers and two six-joint legs.
fn humanoid() -> String {
    let mut p = vec![
        link("pelvis", ""),
        link("torso", &inertial(20.0, [0.0, 0.0, 0.2], [0.5, 0.4, 0.2])),
        link("head", &inertial(4.0, [0.0, 0.0, 0.1], [0.02, 0.02, 0.015])),
    ];
    spherical("spine", "pelvis", "torso", [0.0, 0.0, 0.1], &mut p);
    spherical("neck", "torso", "head", [0.0, 0.0, 0.5], &mut p);
    for side in ["l", "r"] {
        let y = if side == "l" { 0.2 } else { -0.2 };
        let ua = format!("{side}_upper_arm");
        let fa = format!("{side}_forearm");
        let hand = format!("{side}_hand");
        p.push(link(
            &ua,
            &inertial(2.0, [0.0, 0.0, -0.15], [0.02, 0.02, 0.003]),
        ));
        p.push(link(
            &fa,
            &inertial(1.2, [0.0, 0.0, -0.12], [0.01, 0.01, 0.0015]),
        ));
        p.push(link(
            &hand,
            &inertial(0.5, [0.0, 0.0, -0.05], [6e-4, 6e-4, 3e-4]),
        ));
        spherical(
            &format!("{side}_shoulder"),
            "torso",
            &ua,
            [0.0, y, 0.45],
            &mut p,
        );
        p.push(joint(
            &format!("{side}_elbow"),
            "revolute",
            &ua,
            &fa,
            [0.0, 0.0, -0.3],
            "0 1 0",
        ));
        spherical(
            &format!("{side}_wrist"),
            &fa,
            &hand,
            [0.0, 0.0, -0.25],
            &mut p,
        );
        for f in ["a", "b"] {
            let finger = format!("{side}_finger_{f}");
            let dy = if f == "a" { 0.02 } else { -0.02 };
            // a thin rod finger
            p.push(link(
                &finger,
                &inertial(0.05, [0.0, 0.0, -0.03], [2e-6, 2e-6, 0.0]),
            ));
            p.push(joint(
                &format!("{finger}_j"),
                "revolute",
                &hand,
                &finger,
                [0.0, dy, -0.1],
                "1 0 0",
            ));
        }
        let th = format!("{side}_thigh");
        let sh = format!("{side}_shin");
        let ft = format!("{side}_foot");
        p.push(link(
            &th,
            &inertial(6.0, [0.0, 0.0, -0.2], [0.1, 0.1, 0.02]),
        ));
        p.push(link(
            &sh,
            &inertial(3.5, [0.0, 0.0, -0.2], [0.05, 0.05, 0.006]),
        ));
        p.push(link(
            &ft,
            &inertial(1.0, [0.05, 0.0, -0.03], [0.002, 0.004, 0.004]),
        ));
        spherical(
            &format!("{side}_hip"),
            "pelvis",
            &th,
            [0.0, y / 2.0, -0.05],
            &mut p,
        );
        p.push(joint(
            &format!("{side}_knee"),
            "revolute",
            &th,
            &sh,
            [0.0, 0.0, -0.42],
            "0 1 0",
        ));
        let ankle = format!("{side}_ankle_link");
        p.push(link(&ankle, ""));
        p.push(joint(
            &format!("{side}_ankle_y"),
            "revolute",
            &sh,
            &ankle,
            [0.0, 0.0, -0.4],
            "0 1 0",
        ));
        p.push(joint(
            &format!("{side}_ankle_x"),
            "revolute",
            &ankle,
            &ft,
            [0.0; 3],
            "1 0 0",
        ));
        // a point-mass sensor frame on a fixed joint
        let imu = format!("{side}_foot_imu");
        p.push(link(&imu, &inertial(1e-9, [0.0; 3], [0.0; 3])));
        p.push(joint(
            &format!("{side}_imu_fix"),
            "fixed",
            &ft,
            &imu,
            [0.1, 0.0, 0.0],
            "1 0 0",
        ));
    }
    robot("humanoid36", &p)
}

#[test]
fn a_36_joint_tree_with_massless_links_loads_and_is_consistent() {
    let m = load(&humanoid(), "humanoid36.urdf").unwrap();
    assert_eq!(m.dof(), 36);
    // massless: 2 per spherical joint (spine, neck, 2 shoulders, 2 wrists,
    // 2 hips) and one per ankle
    assert_eq!(m.warnings().len(), 2 * 8 + 2, "{:?}", m.warnings());
    check_dynamics(&m);
}

#[test]
fn mimic_joints_are_refused_naming_the_joint() {
    // a parallel gripper whose second finger mimics the first
    let mimic = r#"<joint name="finger_2" type="prismatic"><parent link="base"/><child link="f2"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.1"/><mimic joint="finger_1" multiplier="1" offset="0"/></joint>"#;
    let xml = robot(
        "gripper",
        &[
            link("base", ""),
            link("f1", &inertial(0.1, [0.0; 3], [1e-5, 1e-5, 1e-5])),
            link("f2", &inertial(0.1, [0.0; 3], [1e-5, 1e-5, 1e-5])),
            joint("finger_1", "prismatic", "base", "f1", [0.0; 3], "0 1 0"),
            mimic.to_owned(),
        ],
    );
    let s = one_line(&load(&xml, "gripper.urdf").unwrap_err());
    assert!(
        s.contains("gripper.urdf: joint 'finger_2': mimic joints are not supported")
            && s.contains("follows joint 'finger_1' as q = 1 q_finger_1 + 0"),
        "{s}"
    );
    // without the <mimic>, the same tree loads with two coordinates
    let xml = xml.replace(r#"<mimic joint="finger_1" multiplier="1" offset="0"/>"#, "");
    let m = load(&xml, "gripper.urdf").unwrap();
    assert_eq!(m.dof(), 2);
    check_dynamics(&m);
}

#[test]
fn the_mesh_robot_loads_with_its_package_uris_and_is_consistent() {
    // collision and visual meshes (STL, OBJ, COLLADA with scale) named by
    // package:// URIs play no part in the rigid-body model
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/arm6/arm6_description/urdf/arm6.urdf"
    );
    let m = Model::from_urdf_file(path).unwrap();
    assert_eq!(m.dof(), 6);
    assert!(m.warnings().is_empty());
    check_dynamics(&m);
    let r = flexjoint_model::Robot::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/arm6/arm6.toml"
    ))
    .unwrap();
    assert!(r.joints.iter().all(flexjoint_core::JointParams::is_elastic));
}
