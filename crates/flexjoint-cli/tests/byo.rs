//! Bringing a robot: inertia repair and `--strict` on the command line.

use flexjoint_testkit::cli::write_file as write;

mod common;
use common::*;

/// A hand whose finger violates the triangle inequality by 20 % and whose
/// spherical wrist has two massless intermediate links.
fn hand_urdf() -> String {
    let inertial = |m: f64, i: [f64; 3]| {
        format!(
            r#"<inertial><origin xyz="0 0 0.05"/><mass value="{m}"/><inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/></inertial>"#,
            i[0], i[1], i[2]
        )
    };
    let j = |name: &str, p: &str, c: &str, axis: &str| {
        format!(
            r#"<joint name="{name}" type="revolute"><parent link="{p}"/><child link="{c}"/><axis xyz="{axis}"/><limit lower="-1" upper="1" effort="5" velocity="2"/></joint>"#
        )
    };
    format!(
        r#"<robot name="hand">
  <link name="base"/>
  <link name="wx"/>
  <link name="wy"/>
  <link name="palm">{}</link>
  <link name="finger">{}</link>
  {}
  {}
  {}
  {}
</robot>"#,
        inertial(0.5, [1e-3, 1e-3, 1e-3]),
        inertial(0.05, [1e-5, 1e-5, 2.5e-5]),
        j("wrist_x", "base", "wx", "1 0 0"),
        j("wrist_y", "wx", "wy", "0 1 0"),
        j("wrist_z", "wy", "palm", "0 0 1"),
        j("finger_j", "palm", "finger", "1 0 0"),
    )
}

#[test]
fn a_triangle_violation_is_refused_with_the_way_forward() {
    let d = dir("byo-refused");
    let f = write(&d, "hand.urdf", &hand_urdf());
    let out = run(&["inspect", f.to_str().unwrap(), "--q=0,0,0,0"]);
    assert_input_error(
        &out,
        &["link 'finger'", "triangle inequality", "--repair-inertia"],
    );
    let out = run(&["bench", "--robot", f.to_str().unwrap(), "--samples", "2"]);
    assert_input_error(&out, &["link 'finger'", "triangle inequality"]);
}

#[test]
fn repair_and_massless_links_are_warnings_one_line_each() {
    let d = dir("byo-repair");
    let f = write(&d, "hand.urdf", &hand_urdf());
    let out = run(&[
        "inspect",
        f.to_str().unwrap(),
        "--q=0,0,0,0",
        "--repair-inertia",
        "--json",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 3, "{err}");
    assert!(lines.iter().all(|l| l.starts_with("warning: ")), "{err}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("link 'finger': inertia repaired")),
        "{err}"
    );
    assert!(lines
        .iter()
        .any(|l| l.contains("link 'wx'") && l.contains("no mass")));
    assert!(lines.iter().any(|l| l.contains("link 'wy'")));
    let j = flexjoint_testkit::cli::stdout_json(&out);
    assert_eq!(j["dof"], 4);
    // --strict: the first warning is an error
    let out = run(&[
        "inspect",
        f.to_str().unwrap(),
        "--q=0,0,0,0",
        "--repair-inertia",
        "--strict",
    ]);
    assert_input_error(&out, &["link 'finger'", "inertia repaired", "--strict"]);
    // a robot file can ask for the repair itself
    let toml = write(
        &d,
        "hand.toml",
        "urdf = \"hand.urdf\"\nrepair_inertia = true\n",
    );
    let out = run(&[
        "bench",
        "--robot",
        toml.to_str().unwrap(),
        "--samples",
        "2",
        "--strict",
    ]);
    assert_input_error(&out, &["inertia repaired", "--strict"]);
    let out = run(&["bench", "--robot", toml.to_str().unwrap(), "--samples", "2"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
