//! Bad robot descriptions and bad arguments give errors, never panics, and
//! every message names the file, the element at fault and the value.
//!
//! Files are written into a fresh directory under `std::env::temp_dir()`
//! (one per test, named after the process id and the test) and loaded
//! through the file APIs, so that the messages must carry the real path.

use flexjoint_testkit::TempDir;

use flexjoint::model::{
    base_regressor, coriolis_matrix, crba, gravity, kinetic_energy, potential_energy, regressor,
    rnea, BaseParameters, Data, Model, ModelError, Robot,
};
use nalgebra::DVector;

/// Runs `f` and turns a panic into a test failure that says so.
fn no_panic<T>(what: &str, f: impl FnOnce() -> T) -> T {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(x) => x,
        Err(_) => panic!("{what}: panicked instead of returning an error"),
    }
}

/// Asserts that `message` contains every one of `parts`.
#[track_caller]
fn assert_mentions(message: &str, parts: &[&str]) {
    for p in parts {
        assert!(
            message.contains(p),
            "message does not mention {p:?}:\n  {message}"
        );
    }
    assert!(
        !message.contains('\n'),
        "message is not one line:\n  {message}"
    );
}

const MASS: &str = r#"<inertial><origin xyz="0 0 0.1"/><mass value="1.5"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>"#;

fn link(name: &str) -> String {
    format!(r#"<link name="{name}">{MASS}</link>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

fn robot(body: &[String]) -> String {
    format!("<robot name=\"bad\">\n  {}\n</robot>\n", body.join("\n  "))
}

/// Loads `xml` from `<dir>/<name>.urdf`, expecting an error; returns its
/// message after checking that it names the file.
fn urdf_error(dir: &TempDir, name: &str, xml: &str) -> (ModelError, String) {
    let file = format!("{name}.urdf");
    let path = dir.write(&file, xml);
    let result = no_panic(name, || Model::from_urdf_file(&path));
    let err = match result {
        Ok(m) => panic!("{name}: loaded a model with {} joints from\n{xml}", m.dof()),
        Err(e) => e,
    };
    let msg = err.to_string();
    assert_mentions(&msg, &[&path.display().to_string()]);
    // the same text through the string API names the given source
    let from_str = Model::from_urdf_str(xml, "given-name.urdf")
        .unwrap_err()
        .to_string();
    assert_mentions(&from_str, &["given-name.urdf"]);
    (err, msg)
}

fn is_invalid(e: &ModelError) -> bool {
    matches!(e, ModelError::Invalid { .. })
}

#[test]
fn malformed_xml() {
    let dir = TempDir::new("flexjoint-bad-input", "malformed_xml");
    let (e, msg) = urdf_error(
        &dir,
        "unclosed",
        "<robot name=\"bad\">\n  <link name=\"base\">\n</robot>\n",
    );
    assert!(matches!(e, ModelError::Parse { .. }), "{e:?}");
    assert_mentions(&msg, &["malformed URDF"]);
    let (e, msg) = urdf_error(&dir, "empty", "");
    assert!(matches!(e, ModelError::Parse { .. }), "{e:?}");
    assert_mentions(&msg, &["malformed URDF"]);
    // a vector with a non-number
    let xml = robot(&[link("base"), link("a"), r#"<joint name="q1" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 x 1"/></joint>"#.to_owned()]);
    let (_, msg) = urdf_error(&dir, "bad_vector", &xml);
    assert_mentions(&msg, &["malformed URDF", "0 x 1"]);
}

#[test]
fn unknown_joint_type() {
    let dir = TempDir::new("flexjoint-bad-input", "unknown_joint_type");
    let xml = robot(&[
        link("base"),
        link("a"),
        link("b"),
        joint("q1", "revolute", "base", "a"),
        joint("q9", "bogus", "a", "b"),
    ]);
    let (e, msg) = urdf_error(&dir, "bogus", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joint 'q9'", "bogus"]);
}

#[test]
fn floating_and_planar_joints() {
    let dir = TempDir::new("flexjoint-bad-input", "floating_and_planar_joints");
    for kind in ["floating", "planar", "spherical"] {
        let xml = robot(&[link("base"), link("a"), joint("free", kind, "base", "a")]);
        let (e, msg) = urdf_error(&dir, kind, &xml);
        assert!(is_invalid(&e), "{e:?}");
        assert_mentions(&msg, &["joint 'free'", kind]);
    }
}

#[test]
fn zero_axis() {
    let dir = TempDir::new("flexjoint-bad-input", "zero_axis");
    let xml = robot(&[
        link("base"),
        link("a"),
        r#"<joint name="q3" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 0"/></joint>"#.to_owned(),
    ]);
    let (e, msg) = urdf_error(&dir, "zero_axis", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joint 'q3'", "axis", "0 0 0"]);
}

#[test]
fn kinematic_cycles() {
    let dir = TempDir::new("flexjoint-bad-input", "kinematic_cycles");
    // a → b → a: no link is free of a parent, so there is no root
    let xml = robot(&[
        link("a"),
        link("b"),
        joint("ab", "revolute", "a", "b"),
        joint("ba", "revolute", "b", "a"),
    ]);
    let (e, msg) = urdf_error(&dir, "two_cycle", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["robot 'bad'", "cycle"]);
    // a root plus a detached cycle c → d → c
    let xml = robot(&[
        link("base"),
        link("a"),
        link("c"),
        link("d"),
        joint("q1", "revolute", "base", "a"),
        joint("cd", "revolute", "c", "d"),
        joint("dc", "revolute", "d", "c"),
    ]);
    let (e, msg) = urdf_error(&dir, "detached_cycle", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["link '", "cycle"]);
    assert!(
        msg.contains("link 'c'") || msg.contains("link 'd'"),
        "{msg}"
    );
    // a joint whose parent is its own child
    let xml = robot(&[
        link("base"),
        link("a"),
        joint("q1", "revolute", "base", "a"),
        joint("self", "revolute", "a", "a"),
    ]);
    let (e, msg) = urdf_error(&dir, "self_loop", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joint 'self'", "link 'a'"]);
}

#[test]
fn two_roots() {
    let dir = TempDir::new("flexjoint-bad-input", "two_roots");
    let xml = robot(&[
        link("base"),
        link("a"),
        link("island"),
        joint("q1", "revolute", "base", "a"),
    ]);
    let (e, msg) = urdf_error(&dir, "two_roots", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["robot 'bad'", "root", "base", "island"]);
}

#[test]
fn missing_parent_or_child_link() {
    let dir = TempDir::new("flexjoint-bad-input", "missing_parent_or_child_link");
    let xml = robot(&[
        link("base"),
        link("a"),
        joint("q1", "revolute", "base", "a"),
        joint("q2", "revolute", "ghost", "a"),
    ]);
    let (e, msg) = urdf_error(&dir, "missing_parent", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joint 'q2'", "parent link 'ghost'"]);
    let xml = robot(&[
        link("base"),
        link("a"),
        joint("q1", "revolute", "base", "a"),
        joint("q2", "prismatic", "a", "phantom"),
    ]);
    let (e, msg) = urdf_error(&dir, "missing_child", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joint 'q2'", "child link 'phantom'"]);
    // no <parent> element at all
    let xml = robot(&[
        link("base"),
        link("a"),
        r#"<joint name="q1" type="continuous"><child link="a"/></joint>"#.to_owned(),
    ]);
    let (_, msg) = urdf_error(&dir, "no_parent_element", &xml);
    assert_mentions(&msg, &["parent"]);
}

#[test]
fn link_with_two_parent_joints() {
    let dir = TempDir::new("flexjoint-bad-input", "link_with_two_parent_joints");
    let xml = robot(&[
        link("base"),
        link("a"),
        link("b"),
        joint("q1", "revolute", "base", "a"),
        joint("q2", "revolute", "base", "b"),
        joint("q3", "revolute", "a", "b"),
    ]);
    let (e, msg) = urdf_error(&dir, "two_parents", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joint 'q3'", "link 'b'", "joint 'q2'"]);
}

#[test]
fn missing_or_bad_mass() {
    let dir = TempDir::new("flexjoint-bad-input", "missing_or_bad_mass");
    // a moving link without <inertial>, and nothing beyond it: its joint
    // moves nothing
    let xml = robot(&[
        link("base"),
        r#"<link name="arm"/>"#.to_owned(),
        joint("q1", "revolute", "base", "arm"),
    ]);
    let (e, msg) = urdf_error(&dir, "no_inertial", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(
        &msg,
        &["joint 'q1'", "no inertia about its axis", "massless"],
    );
    // mass 0 with no inertia tensor
    let zero = r#"<link name="arm"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"#;
    let xml = robot(&[
        link("base"),
        zero.to_owned(),
        joint("q1", "revolute", "base", "arm"),
    ]);
    let (_, msg) = urdf_error(&dir, "zero_mass", &xml);
    assert_mentions(&msg, &["joint 'q1'", "massless"]);
    // negative mass
    let neg = r#"<link name="arm"><inertial><mass value="-2.5"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"#;
    let xml = robot(&[
        link("base"),
        neg.to_owned(),
        joint("q1", "revolute", "base", "arm"),
    ]);
    let (e, msg) = urdf_error(&dir, "negative_mass", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["link 'arm'", "negative mass", "-2.5"]);
    // a massless moving link is fine when a link fixed to it has mass
    let xml = robot(&[
        link("base"),
        r#"<link name="arm"/>"#.to_owned(),
        link("weight"),
        joint("q1", "revolute", "base", "arm"),
        joint("fix", "fixed", "arm", "weight"),
    ]);
    let path = dir.write("massless_with_fixed_mass.urdf", &xml);
    let m = Model::from_urdf_file(&path).expect("mass of the fixed link counts");
    assert!((m.bodies()[0].inertia.mass - 1.5).abs() < 1e-15);
}

#[test]
fn invalid_inertia() {
    let dir = TempDir::new("flexjoint-bad-input", "invalid_inertia");
    let with = |tensor: &str| {
        robot(&[
            link("base"),
            format!(
                r#"<link name="arm"><inertial><mass value="1"/><inertia {tensor}/></inertial></link>"#
            ),
            joint("q1", "revolute", "base", "arm"),
        ])
    };
    // a negative principal moment
    let (e, msg) = urdf_error(
        &dir,
        "negative_moment",
        &with(r#"ixx="0.1" ixy="0" ixz="0" iyy="-0.05" iyz="0" izz="0.1""#),
    );
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(
        &msg,
        &[
            "link 'arm'",
            "negative principal moment",
            "-5e-2",
            "--repair-inertia",
        ],
    );
    // indefinite through a product of inertia
    let (_, msg) = urdf_error(
        &dir,
        "indefinite",
        &with(r#"ixx="0.1" ixy="0.2" ixz="0" iyy="0.1" iyz="0" izz="0.1""#),
    );
    assert_mentions(&msg, &["link 'arm'", "negative principal moment"]);
    // triangle inequality: 0.1 + 0.1 < 0.5
    let (e, msg) = urdf_error(
        &dir,
        "triangle",
        &with(r#"ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.5""#),
    );
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(
        &msg,
        &["link 'arm'", "triangle", "5e-1", "repair_inertia = true"],
    );
    // a non-zero tensor on a zero mass
    let xml = robot(&[
        link("base"),
        link("arm"),
        r#"<link name="ghost"><inertial><mass value="0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"#.to_owned(),
        joint("q1", "revolute", "base", "arm"),
        joint("fix", "fixed", "arm", "ghost"),
    ]);
    let (_, msg) = urdf_error(&dir, "zero_mass_with_tensor", &xml);
    assert_mentions(&msg, &["link 'ghost'", "mass 0"]);
}

#[test]
fn duplicate_names() {
    let dir = TempDir::new("flexjoint-bad-input", "duplicate_names");
    let xml = robot(&[
        link("base"),
        link("arm"),
        link("arm"),
        joint("q1", "revolute", "base", "arm"),
    ]);
    let (e, msg) = urdf_error(&dir, "duplicate_link", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["link 'arm'", "twice"]);
    let xml = robot(&[
        link("base"),
        link("a"),
        link("b"),
        joint("q1", "revolute", "base", "a"),
        joint("q1", "revolute", "a", "b"),
    ]);
    let (e, msg) = urdf_error(&dir, "duplicate_joint", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joint 'q1'", "twice"]);
}

#[test]
fn bad_limits() {
    let dir = TempDir::new("flexjoint-bad-input", "bad_limits");
    let xml = robot(&[
        link("base"),
        link("a"),
        r#"<joint name="q1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="1.5" upper="-1.5" effort="1" velocity="1"/></joint>"#.to_owned(),
    ]);
    let (e, msg) = urdf_error(&dir, "inverted_limits", &xml);
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joint 'q1'", "lower 1.5", "upper -1.5"]);
}

#[test]
fn unreadable_urdf_file() {
    let dir = TempDir::new("flexjoint-bad-input", "unreadable_urdf_file");
    let path = dir.join("does-not-exist.urdf");
    let err = no_panic("missing URDF", || Model::from_urdf_file(&path)).unwrap_err();
    assert!(matches!(err, ModelError::Io { .. }), "{err:?}");
    assert_mentions(
        &err.to_string(),
        &[&path.display().to_string(), "cannot read"],
    );
}

// ---------------------------------------------------------------- robot TOML

/// A valid two-joint URDF (q1, q2 moving; `flange` fixed).
fn good_urdf() -> String {
    robot(&[
        link("base"),
        link("a"),
        link("b"),
        link("tool"),
        joint("q1", "revolute", "base", "a"),
        joint("q2", "continuous", "a", "b"),
        r#"<joint name="flange" type="fixed"><parent link="b"/><child link="tool"/></joint>"#
            .to_owned(),
    ])
}

const GOOD_JOINT: &str = "stiffness = 160.0\ngear_ratio = 100.0\nmotor_inertia = 1e-5\n";

/// Writes `robot.urdf` and `robot.toml` into `dir` and loads the TOML,
/// expecting an error; returns its message after checking that it names
/// the TOML file.
fn toml_error(dir: &TempDir, name: &str, toml: &str) -> (ModelError, String) {
    dir.write("robot.urdf", &good_urdf());
    let path = dir.write(&format!("{name}.toml"), toml);
    let err = match no_panic(name, || Robot::from_file(&path)) {
        Ok(r) => panic!("{name}: loaded robot '{}' from\n{toml}", r.name),
        Err(e) => e,
    };
    let msg = err.to_string();
    assert_mentions(&msg, &[&path.display().to_string()]);
    (err, msg)
}

#[test]
fn robot_toml_that_is_fine() {
    // guards the helpers: the baseline files load
    let dir = TempDir::new("flexjoint-bad-input", "robot_toml_that_is_fine");
    dir.write("robot.urdf", &good_urdf());
    let path = dir.write("ok.toml", &format!("urdf = \"robot.urdf\"\ngravity = [0.0, -9.81, 0.0]\n[joints.q1]\n{GOOD_JOINT}\n[joints.q2]\nrigid = true\ngear_ratio = 50.0\nmotor_inertia = 0.0\n"));
    let r = Robot::from_file(&path).unwrap();
    assert_eq!(r.model.dof(), 2);
    assert_eq!(r.joints[0].stiffness(), Some(160.0));
    assert_eq!(r.joints[1].stiffness(), None);
    assert_eq!(r.model.gravity().y, -9.81);
}

#[test]
fn unreadable_robot_file() {
    let dir = TempDir::new("flexjoint-bad-input", "unreadable_robot_file");
    let path = dir.join("nowhere.toml");
    let err = no_panic("missing TOML", || Robot::from_file(&path)).unwrap_err();
    assert!(matches!(err, ModelError::Io { .. }), "{err:?}");
    assert_mentions(
        &err.to_string(),
        &[&path.display().to_string(), "cannot read"],
    );
    // a TOML whose URDF is missing names the URDF
    let path = dir.write("dangling.toml", "urdf = \"missing.urdf\"\n");
    let err = Robot::from_file(&path).unwrap_err();
    assert_mentions(&err.to_string(), &["missing.urdf", "cannot read"]);
    // a TOML whose URDF is broken names the URDF and the element
    dir.write(
        "broken.urdf",
        &robot(&[link("base"), link("a"), joint("q1", "bogus", "base", "a")]),
    );
    let path = dir.write("broken.toml", "urdf = \"broken.urdf\"\n");
    let err = Robot::from_file(&path).unwrap_err();
    assert_mentions(&err.to_string(), &["broken.urdf", "joint 'q1'", "bogus"]);
}

#[test]
fn malformed_toml() {
    let dir = TempDir::new("flexjoint-bad-input", "malformed_toml");
    let (e, msg) = toml_error(
        &dir,
        "malformed",
        "urdf = \"robot.urdf\"\n[joints.q1\nstiffness = 1\n",
    );
    assert!(matches!(e, ModelError::Parse { .. }), "{e:?}");
    assert_mentions(&msg, &["line 2"]);
    let (_, msg) = toml_error(&dir, "wrong_type", "urdf = \"robot.urdf\"\n[joints.q1]\nstiffness = \"stiff\"\ngear_ratio = 1.0\nmotor_inertia = 1.0\n");
    assert_mentions(&msg, &["line 3", "stiff"]);
    let (_, msg) = toml_error(&dir, "no_urdf_key", "name = \"x\"\n");
    assert_mentions(&msg, &["urdf"]);
}

#[test]
fn unknown_keys() {
    let dir = TempDir::new("flexjoint-bad-input", "unknown_keys");
    let (_, msg) = toml_error(
        &dir,
        "top_level",
        "urdf = \"robot.urdf\"\ncolour = \"red\"\n",
    );
    assert_mentions(&msg, &["colour", "line 2"]);
    let (_, msg) = toml_error(
        &dir,
        "in_joint",
        &format!("urdf = \"robot.urdf\"\n[joints.q1]\n{GOOD_JOINT}stifness = 3.0\n"),
    );
    assert_mentions(&msg, &["stifness", "line 6"]);
    let (_, msg) = toml_error(&dir, "in_friction", &format!("urdf = \"robot.urdf\"\n[joints.q1]\n{GOOD_JOINT}friction = {{ coulomb = 1.0, sticton = 2.0 }}\n"));
    assert_mentions(&msg, &["sticton"]);
}

#[test]
fn flexible_parameters_for_a_joint_that_does_not_move() {
    let dir = TempDir::new(
        "flexjoint-bad-input",
        "flexible_parameters_for_a_joint_that_does_not_move",
    );
    let (e, msg) = toml_error(
        &dir,
        "no_such_joint",
        &format!("urdf = \"robot.urdf\"\n[joints.q9]\n{GOOD_JOINT}"),
    );
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joints.q9", "q9", "q1, q2"]);
    let (e, msg) = toml_error(
        &dir,
        "fixed_joint",
        &format!("urdf = \"robot.urdf\"\n[joints.flange]\n{GOOD_JOINT}"),
    );
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joints.flange", "no moving joint 'flange'"]);
}

#[test]
fn non_positive_transmission_parameters() {
    let dir = TempDir::new(
        "flexjoint-bad-input",
        "non_positive_transmission_parameters",
    );
    for (key, value) in [
        ("stiffness", "0.0"),
        ("stiffness", "-160.0"),
        ("gear_ratio", "0.0"),
        ("gear_ratio", "-2.5"),
        ("motor_inertia", "0.0"),
        ("motor_inertia", "-1e-5"),
    ] {
        let mut fields = vec![
            ("stiffness", "160.0"),
            ("gear_ratio", "100.0"),
            ("motor_inertia", "1e-5"),
        ];
        for f in &mut fields {
            if f.0 == key {
                f.1 = value;
            }
        }
        let body: String = fields.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
        let name = format!("{key}_{}", value.replace(['.', '-'], "_"));
        let (e, msg) = toml_error(
            &dir,
            &name,
            &format!("urdf = \"robot.urdf\"\n[joints.q2]\n{body}"),
        );
        assert!(is_invalid(&e), "{e:?}");
        // the value as f64 prints it: "0", "-160", "-2.5", "-0.00001"
        let shown = value.parse::<f64>().unwrap().to_string();
        assert_mentions(&msg, &["joints.q2", key, &format!("= {shown}")]);
    }
    // negative damping and friction, too
    let (_, msg) = toml_error(
        &dir,
        "damping",
        &format!("urdf = \"robot.urdf\"\n[joints.q1]\n{GOOD_JOINT}motor_damping = -1.0\n"),
    );
    assert_mentions(&msg, &["joints.q1", "motor_damping", "-1"]);
    let (_, msg) = toml_error(
        &dir,
        "friction",
        &format!(
            "urdf = \"robot.urdf\"\n[joints.q1]\n{GOOD_JOINT}friction = {{ viscous = -3.0 }}\n"
        ),
    );
    assert_mentions(&msg, &["joints.q1", "viscous", "-3"]);
}

#[test]
fn rigid_and_stiffness() {
    let dir = TempDir::new("flexjoint-bad-input", "rigid_and_stiffness");
    let (e, msg) = toml_error(
        &dir,
        "both",
        &format!("urdf = \"robot.urdf\"\n[joints.q1]\nrigid = true\n{GOOD_JOINT}"),
    );
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joints.q1", "stiffness", "rigid"]);
    let (e, msg) = toml_error(
        &dir,
        "neither",
        "urdf = \"robot.urdf\"\n[joints.q1]\ngear_ratio = 10.0\nmotor_inertia = 1e-5\n",
    );
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["joints.q1", "stiffness is missing"]);
    // required keys of a joint table
    let (_, msg) = toml_error(
        &dir,
        "no_gear_ratio",
        "urdf = \"robot.urdf\"\n[joints.q1]\nstiffness = 10.0\nmotor_inertia = 1e-5\n",
    );
    assert_mentions(&msg, &["gear_ratio"]);
}

#[test]
fn non_finite_gravity() {
    let dir = TempDir::new("flexjoint-bad-input", "non_finite_gravity");
    let (e, msg) = toml_error(
        &dir,
        "nan_gravity",
        "urdf = \"robot.urdf\"\ngravity = [0.0, nan, -9.81]\n",
    );
    assert!(is_invalid(&e), "{e:?}");
    assert_mentions(&msg, &["gravity", "NaN"]);
    let (_, msg) = toml_error(
        &dir,
        "short_gravity",
        "urdf = \"robot.urdf\"\ngravity = [0.0, -9.81]\n",
    );
    assert_mentions(&msg, &["line 2"]);
}

// ------------------------------------------------------------- dimensions

fn dims(e: &ModelError) -> (&'static str, usize, usize) {
    match e {
        ModelError::DimensionMismatch {
            what,
            expected,
            got,
        } => (*what, *expected, *got),
        other => panic!("expected DimensionMismatch, got {other:?}"),
    }
}

#[test]
fn wrong_lengths_are_dimension_mismatches() {
    let dir = TempDir::new(
        "flexjoint-bad-input",
        "wrong_lengths_are_dimension_mismatches",
    );
    let path = dir.write("robot.urdf", &good_urdf());
    let model = Model::from_urdf_file(&path).unwrap();
    assert_eq!(model.dof(), 2);
    let mut data = Data::new(&model);
    let ok = DVector::zeros(2);
    let short = DVector::zeros(1);
    let long = DVector::zeros(3);
    let check = |r: Result<(), ModelError>, what: &str, got: usize| {
        let e = r.expect_err(what);
        let expected = if what == "inertial parameters" { 20 } else { 2 };
        assert_eq!(dims(&e), (what, expected, got), "{e}");
        assert_mentions(
            &e.to_string(),
            &[what, &format!("expected {expected} values, got {got}")],
        );
    };
    let d = &mut data;
    check(rnea(&model, d, &short, &ok, &ok).map(drop), "q", 1);
    check(rnea(&model, d, &ok, &long, &ok).map(drop), "v", 3);
    check(rnea(&model, d, &ok, &ok, &short).map(drop), "a", 1);
    check(crba(&model, d, &long).map(drop), "q", 3);
    check(gravity(&model, d, &short).map(drop), "q", 1);
    check(coriolis_matrix(&model, d, &ok, &short).map(drop), "v", 1);
    check(kinetic_energy(&model, d, &ok, &long).map(drop), "v", 3);
    check(potential_energy(&model, d, &long).map(drop), "q", 3);
    check(
        regressor(&model, d, &short, &ok, &ok, &ok).map(drop),
        "q",
        1,
    );
    check(
        regressor(&model, d, &ok, &short, &ok, &ok).map(drop),
        "v",
        1,
    );
    check(
        regressor(&model, d, &ok, &ok, &long, &ok).map(drop),
        "v_r",
        3,
    );
    check(
        regressor(&model, d, &ok, &ok, &ok, &short).map(drop),
        "a_r",
        1,
    );
    let base = BaseParameters::compute(&model).unwrap();
    check(
        base_regressor(&model, d, &base, &ok, &ok, &ok, &long).map(drop),
        "a_r",
        3,
    );
    check(
        base.from_standard(&DVector::zeros(7)).map(drop),
        "inertial parameters",
        7,
    );
    check(
        model
            .with_inertial_parameters(&DVector::zeros(19))
            .map(drop),
        "inertial parameters",
        19,
    );
    // and the workspace still works afterwards
    assert!(rnea(&model, &mut data, &ok, &ok, &ok).is_ok());
}

#[test]
fn invalid_programmatic_models() {
    use flexjoint::model::spatial::RigidInertia;
    use flexjoint::model::{Body, JointKind, JointLimits};
    use nalgebra::{Matrix3, Vector3};
    let body =
        |joint: &str, parent: Option<usize>, axis: Vector3<f64>, inertia: RigidInertia| Body {
            joint: joint.to_owned(),
            link: format!("{joint}_link"),
            kind: JointKind::Revolute,
            parent,
            placement_rotation: Matrix3::identity(),
            placement_translation: Vector3::zeros(),
            axis,
            inertia,
            limits: JointLimits::default(),
        };
    let good = RigidInertia::from_com(
        1.0,
        &Vector3::new(0.1, 0.0, 0.0),
        &Matrix3::from_diagonal_element(0.01),
    );
    let cases = [
        (
            vec![body("j0", Some(0), Vector3::z(), good)],
            vec!["<model>", "joint 'j0'", "parent body 0"],
        ),
        (
            vec![body("j0", None, Vector3::zeros(), good)],
            vec!["<model>", "joint 'j0'", "axis (0, 0, 0)"],
        ),
        (
            vec![body("j0", None, Vector3::new(f64::NAN, 0.0, 1.0), good)],
            vec!["joint 'j0'", "axis (NaN, 0, 1)"],
        ),
        (
            vec![body("j0", None, Vector3::z(), RigidInertia::zero())],
            vec!["joint 'j0'", "its subtree is massless"],
        ),
        (
            vec![body(
                "j0",
                None,
                Vector3::z(),
                RigidInertia::from_com(
                    2.0,
                    &Vector3::zeros(),
                    &Matrix3::from_diagonal(&Vector3::new(0.1, 0.1, 0.3)),
                ),
            )],
            vec!["link 'j0_link'", "triangle"],
        ),
    ];
    for (bodies, parts) in cases {
        let e = no_panic("Model::new", || Model::new("m", bodies)).unwrap_err();
        assert!(is_invalid(&e), "{e:?}");
        assert_mentions(&e.to_string(), &parts);
    }
}

#[test]
fn link_inertial_overrides_replace_the_urdf_inertial_and_are_checked() {
    let dir = TempDir::new("flexjoint-bad-input", "link_inertial_overrides");
    dir.write("robot.urdf", &good_urdf());
    let base = format!("urdf = \"robot.urdf\"\n[joints.q1]\n{GOOD_JOINT}\n");
    let ok = dir.write(
        "ok.toml",
        &format!("{base}\n[links.a]\nmass = 2.5\ncom = [0.1, 0.0, -0.2]\ninertia = [0.03, 0.0, 0.001, 0.02, 0.0, 0.025]\n"),
    );
    let r = Robot::from_file(&ok).unwrap();
    let body = &r.model.bodies()[0];
    assert_eq!(body.link, "a");
    assert!((body.inertia.mass - 2.5).abs() < 1e-15);
    let c = body.inertia.com();
    assert!((c.x - 0.1).abs() < 1e-14 && (c.z + 0.2).abs() < 1e-14);
    let ic = body.inertia.inertia_com();
    assert!((ic[(0, 2)] - 0.001).abs() < 1e-14 && (ic[(1, 1)] - 0.02).abs() < 1e-14);
    // the other body keeps its URDF inertial
    let plain = Robot::from_file(dir.write("plain.toml", &base)).unwrap();
    assert_eq!(r.model.bodies()[1].inertia, plain.model.bodies()[1].inertia);

    let (_, msg) = toml_error(
        &dir,
        "unknown_link",
        &format!("{base}\n[links.nope]\nmass = 1.0\ncom = [0.0, 0.0, 0.0]\ninertia = [1.0, 0.0, 0.0, 1.0, 0.0, 1.0]\n"),
    );
    assert_mentions(&msg, &["links.nope", "a, b"]);
    let (_, msg) = toml_error(
        &dir,
        "bad_inertia",
        &format!("{base}\n[links.b]\nmass = 1.0\ncom = [0.0, 0.0, 0.0]\ninertia = [1.0, 0.0, 0.0, 1.0, 0.0, 3.0]\n"),
    );
    assert_mentions(&msg, &["links.b", "triangle"]);
    let (_, msg) = toml_error(
        &dir,
        "negative_mass",
        &format!("{base}\n[links.b]\nmass = -1.0\ncom = [0.0, 0.0, 0.0]\ninertia = [1.0, 0.0, 0.0, 1.0, 0.0, 1.0]\n"),
    );
    assert_mentions(&msg, &["links.b", "-1"]);
}
