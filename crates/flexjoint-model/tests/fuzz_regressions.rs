//! Inputs found by the fuzz targets (fuzz/: robot_toml, urdf), reduced to
//! what each one needs: every error displays as one line and nothing
//! panics or overflows the stack.

use std::path::Path;

use flexjoint_model::{describe_location, parse_urdf, Model, Robot, RobotFile};
use flexjoint_testkit::one_line;

fn robots() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots"))
}

fn robot_error(text: &str) -> String {
    let path = robots().join("rcmm/fuzz.toml");
    let file_error = RobotFile::from_toml_str(text, &path).map(|_| ());
    let robot_error = Robot::from_toml_str(text, &path).map(|_| ());
    if let Err(e) = &file_error {
        one_line(e);
    }
    one_line(&robot_error.unwrap_err())
}

fn urdf_error(xml: &str) -> String {
    if let Err(e) = parse_urdf(xml, "fuzz.urdf") {
        one_line(&e);
    }
    one_line(&Model::from_urdf_str(xml, "fuzz.urdf").unwrap_err())
}

#[test]
fn a_lone_carriage_return_ends_the_quoted_line() {
    // TOML refuses a carriage return without a newline; the message quoted
    // the line with the carriage return in it
    let e = robot_error("# a comment\rwith more\nurdf = \"rcmm.urdf\"\n");
    assert!(e.contains(": line 1, column 13 (`# a comment`): "), "{e}");
    let e = robot_error("urdf = \"rcmm.urdf\"\ngravity = [1.\r0, 0.0, 0.0]\n");
    assert!(e.contains(": line 2, column "), "{e}");
    assert!(e.contains(" (`gravity = [1.`): "), "{e}");
}

#[test]
fn control_characters_of_the_quoted_line_are_escaped() {
    let e = robot_error("urdf = \"rcmm.urdf\"\n# nul\0 and escape \u{1b} in a comment\n");
    assert!(
        e.contains("(`# nul\\u{0} and escape \\u{1b} in a comment`)"),
        "{e}"
    );
    assert_eq!(
        describe_location("key\u{0}x = 1", 3),
        "line 1, column 4 (`key\\u{0}x = 1`)"
    );
}

#[test]
fn names_and_paths_with_line_breaks_are_escaped() {
    // a joint table the URDF does not have, named with a line break
    let e = robot_error("urdf = \"rcmm.urdf\"\n[joints.\"q1\\nq2\"]\nstiffness = 1.0\ngear_ratio = 1.0\nmotor_inertia = 1.0\n");
    assert!(
        e.contains(": joints.q1\\nq2: no moving joint 'q1\\nq2' in "),
        "{e}"
    );
    // a URDF path with a line break: the read error names it
    let e = robot_error("urdf = \"no\\nsuch.urdf\"\n");
    assert!(e.contains("no\\nsuch.urdf: cannot read file: "), "{e}");
}

#[test]
fn urdf_names_with_line_breaks_are_escaped() {
    // the robot name, as the fuzzer found it in a comment pasted into it
    let e = urdf_error(
        "<robot name=\"world\n\n  joint 1\r\n\"><link name=\"a\"/><link name=\"b\"/></robot>",
    );
    assert!(
        e.starts_with("fuzz.urdf: robot 'world\\n\\n  joint 1\\r\\n': "),
        "{e}"
    );
    // an unknown joint type named by the raw tag text
    let e = urdf_error(
        "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>\
         <joint name=\"j\n1\" type=\"hinge\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>",
    );
    assert!(e.contains("joint 'j\\n1'"), "{e}");
    // a link name with a character reference for a line break
    let e = urdf_error(
        "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>\
         <joint name=\"j\" type=\"revolute\"><parent link=\"a&#10;x\"/><child link=\"b\"/>\
         <axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint></robot>",
    );
    assert!(e.contains("a\\nx"), "{e}");
}

#[test]
fn deeply_nested_toml_is_refused_with_one_line() {
    // arrays and inline tables nested far deeper than any robot file: the
    // TOML reader stops at its recursion limit instead of overflowing the
    // stack of this (2 MiB) test thread
    for (open, close) in [("[", "]"), ("{a=", "}")] {
        let depth = 200_000;
        let text = format!(
            "urdf = \"rcmm.urdf\"\ngravity = {}1{}\n",
            open.repeat(depth),
            close.repeat(depth)
        );
        let e = robot_error(&text);
        assert!(e.contains("line 2"), "{e}");
    }
    let text = format!(
        "urdf = \"rcmm.urdf\"\n{} = 1\n",
        vec!["a"; 100_000].join(".")
    );
    robot_error(&text);
}
