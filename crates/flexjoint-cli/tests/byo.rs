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

fn arm6() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/arm6")
}

#[test]
fn robot_init_writes_a_file_that_check_and_run_accept() {
    let d = dir("byo-init");
    let urdf = arm6().join("arm6_description/urdf/arm6.urdf");
    let out_file = d.join("robot/arm6.toml");
    let _ = std::fs::remove_file(&out_file);
    let out = run(&[
        "robot",
        "init",
        urdf.to_str().unwrap(),
        "--out",
        out_file.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&out_file).unwrap();
    // every joint value is marked, the package directory is found
    assert_eq!(
        text.matches("to be replaced by measured data").count(),
        6 * 5
    );
    assert!(text.contains("packages = { arm6_description = "), "{text}");
    let robot = flexjoint_model::Robot::from_file(&out_file).unwrap();
    assert_eq!(robot.model.dof(), 6);
    for (j, p) in robot.joints.iter().enumerate() {
        // N^2 J = M_jj(q0) and K = M_jj(q0) (2 pi 10 Hz)^2
        let n2j = p.gear_ratio * p.gear_ratio * p.motor_inertia;
        let k = p.stiffness().unwrap();
        let w = 2.0 * std::f64::consts::PI * 10.0;
        assert!((k / n2j - w * w).abs() < 1e-9 * w * w, "joint {j}");
        assert_eq!(p.gear_ratio, 100.0);
    }
    // the shipped file is this output
    let shipped = std::fs::read_to_string(arm6().join("arm6.toml")).unwrap();
    let strip = |s: &str| {
        s.lines()
            .filter(|l| !l.starts_with("urdf =") && !l.starts_with("packages ="))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(strip(&text), strip(&shipped));
    // a scenario on the written file: check and run
    write(
        &d,
        "robot/scenario.toml",
        "robot = \"arm6.toml\"\nduration = 0.2\ncontrol_rate_hz = 1000.0\n[integrator]\nkind = \"rk4\"\nstep = 2.5e-4\n[trajectory]\nkind = \"sinusoid\"\namplitude = 0.1\nfrequency_hz = 0.5\n[controller]\nkind = \"exact\"\nomega = 15.0\n",
    );
    let scenario = d.join("robot/scenario.toml");
    let out = run(&["check", scenario.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let run_dir = d.join("run");
    let out = run(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        run_dir.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // a second init does not overwrite, --rigid writes rigid joints
    let out = run(&[
        "robot",
        "init",
        urdf.to_str().unwrap(),
        "--out",
        out_file.to_str().unwrap(),
    ]);
    assert_input_error(&out, &["exists", "--force"]);
    let out = run(&[
        "robot",
        "init",
        urdf.to_str().unwrap(),
        "--out",
        out_file.to_str().unwrap(),
        "--rigid",
        "--force",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let robot = flexjoint_model::Robot::from_file(&out_file).unwrap();
    assert!(robot.joints.iter().all(|p| !p.is_elastic()));
}

#[test]
fn robot_init_refuses_bad_input_with_one_line() {
    let d = dir("byo-init-bad");
    let out = run(&[
        "robot",
        "init",
        d.join("none.urdf").to_str().unwrap(),
        "--out",
        d.join("r.toml").to_str().unwrap(),
    ]);
    assert_input_error(&out, &["none.urdf"]);
    let f = write(&d, "hand.urdf", &hand_urdf());
    let out = run(&[
        "robot",
        "init",
        f.to_str().unwrap(),
        "--out",
        d.join("r.toml").to_str().unwrap(),
    ]);
    assert_input_error(&out, &["link 'finger'", "--repair-inertia"]);
    let out = run(&[
        "robot",
        "init",
        f.to_str().unwrap(),
        "--out",
        d.join("r.toml").to_str().unwrap(),
        "--repair-inertia",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(d.join("r.toml")).unwrap();
    assert!(text.contains("repair_inertia = true"));
    assert_eq!(
        flexjoint_model::Robot::from_file(d.join("r.toml"))
            .unwrap()
            .model
            .dof(),
        4
    );
}

#[test]
fn the_shipped_mesh_robot_runs_its_scenarios_and_bad_meshes_exit_2() {
    let exact = arm6().join("scenarios/exact.toml");
    let contact = arm6().join("scenarios/contact.toml");
    for s in [&exact, &contact] {
        let out = run(&["check", s.to_str().unwrap()]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stdout)
        );
    }
    let d = dir("byo-arm6-run");
    let out = run(&[
        "run",
        contact.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert!(
        summary["contact"]["max_force_n"].as_f64().unwrap() > 0.5,
        "{summary}"
    );
    // a copy of the robot whose package points nowhere: one line, exit 2
    let b = dir("byo-arm6-bad");
    let urdf = arm6().join("arm6_description/urdf/arm6.urdf");
    let toml = format!(
        "urdf = \"{}\"\npackages = {{ arm6_description = \"{}\" }}\n[joints.j1]\nrigid = true\ngear_ratio = 100.0\nmotor_inertia = 1e-5\n",
        urdf.display(),
        b.join("nowhere").display()
    );
    write(&b, "arm6.toml", &toml);
    let scenario = std::fs::read_to_string(&contact)
        .unwrap()
        .replace("../arm6_rigid.toml", "arm6.toml");
    let s = write(&b, "contact.toml", &scenario);
    let out = run(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        b.join("run").to_str().unwrap(),
    ]);
    assert_input_error(
        &out,
        &[
            "link 'link1'",
            "package://arm6_description/meshes/link1.stl",
            "nowhere/meshes/link1.stl",
            "cannot read",
        ],
    );
}

#[test]
fn every_new_bad_input_is_one_line_and_exit_2() {
    let d = dir("byo-bad-meshes");
    std::fs::create_dir_all(d.join("meshes")).unwrap();
    std::fs::write(
        d.join("meshes/garbage.stl"),
        b"solid x\nfacet normal 0 0 1 oops\n",
    )
    .unwrap();
    std::fs::write(d.join("meshes/box.ply"), b"ply\n").unwrap();
    std::fs::copy(
        arm6().join("arm6_description/meshes/link1.stl"),
        d.join("meshes/box.stl"),
    )
    .unwrap();
    let scenario = std::fs::read_to_string(arm6().join("scenarios/contact.toml"))
        .unwrap()
        .replace("../arm6_rigid.toml", "robot.toml");
    let urdf = std::fs::read_to_string(arm6().join("arm6_description/urdf/arm6.urdf")).unwrap();
    for (k, (mesh, scale, needles)) in [
        (
            "meshes/garbage.stl",
            "",
            vec!["meshes/garbage.stl", "not a readable mesh"],
        ),
        (
            "meshes/box.ply",
            "",
            vec!["meshes/box.ply", "unsupported mesh format"],
        ),
        (
            "meshes/box.stl",
            " scale=\"1 nan 1\"",
            vec!["meshes/box.stl", "must be finite and non-zero"],
        ),
        (
            "meshes/none.dae",
            "",
            vec!["meshes/none.dae", "cannot read"],
        ),
    ]
    .into_iter()
    .enumerate()
    {
        // the tool's mesh replaced by a bad one
        let bad = urdf.replace(
            "package://arm6_description/meshes/tool_mm.dae\" scale=\"0.001 0.001 0.001\"",
            &format!("{mesh}\"{scale}"),
        );
        assert_ne!(bad, urdf);
        let sub = d.join(format!("case{k}"));
        std::fs::create_dir_all(&sub).unwrap();
        let bad = bad.replace(
            "package://arm6_description/",
            &format!("file://{}/", arm6().join("arm6_description").display()),
        );
        std::fs::write(d.join(format!("arm6_{k}.urdf")), &bad).unwrap();
        write(
            &sub,
            "robot.toml",
            &format!("urdf = \"../arm6_{k}.urdf\"\n"),
        );
        let s = write(&sub, "contact.toml", &scenario);
        for cmd in ["check", "run"] {
            let mut args = vec![cmd, s.to_str().unwrap()];
            let out_dir = sub.join("run");
            if cmd == "run" {
                args.extend(["--out", out_dir.to_str().unwrap()]);
            }
            let out = run(&args);
            let mut all = needles.clone();
            all.push("link 'link6'");
            assert_input_error(&out, &all);
        }
    }
    // repair refused: a negative mass is not repairable
    let f = write(
        &d,
        "neg.urdf",
        &hand_urdf().replace("<mass value=\"0.05\"/>", "<mass value=\"-0.05\"/>"),
    );
    let out = run(&[
        "inspect",
        f.to_str().unwrap(),
        "--q=0,0,0,0",
        "--repair-inertia",
    ]);
    assert_input_error(
        &out,
        &["link 'finger'", "negative mass -0.05", "not repairable"],
    );
}

#[test]
fn check_and_run_show_the_loader_warnings_of_the_robot_file() {
    let d = dir("byo-run-warnings");
    write(&d, "hand.urdf", &hand_urdf());
    let mut toml = String::from("urdf = \"hand.urdf\"\nrepair_inertia = true\n");
    for j in ["wrist_x", "wrist_y", "wrist_z", "finger_j"] {
        toml +=
            &format!("[joints.{j}]\nstiffness = 50.0\ngear_ratio = 10.0\nmotor_inertia = 1e-5\n");
    }
    write(&d, "hand.toml", &toml);
    let s = write(
        &d,
        "s.toml",
        "robot = \"hand.toml\"\nduration = 0.05\ncontrol_rate_hz = 1000.0\n[integrator]\nkind = \"rk4\"\nstep = 1e-3\n[trajectory]\nkind = \"sinusoid\"\namplitude = 0.0\nfrequency_hz = 0.5\n[controller]\nkind = \"exact\"\nomega = 10.0\n",
    );
    let out_dir = d.join("run");
    let out = run(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning: ")).collect();
    assert_eq!(warnings.len(), 3, "{err}");
    assert!(
        warnings[0].contains("link 'finger': inertia repaired"),
        "{err}"
    );
    // --strict on check and run: the first warning is an error, exit 2
    let out = run(&["check", s.to_str().unwrap(), "--strict"]);
    assert_input_error(&out, &["finger", "--strict makes it an error"]);
    let out = run(&[
        "run",
        s.to_str().unwrap(),
        "--out",
        d.join("strict").to_str().unwrap(),
        "--strict",
    ]);
    assert_input_error(&out, &["finger", "--strict makes it an error"]);
}
