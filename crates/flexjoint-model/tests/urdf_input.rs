//! URDF element order, the nesting cap and the limits on input files.

use flexjoint_testkit::TempDir;
use std::path::{Path, PathBuf};

use flexjoint_model::{
    crba, parse_urdf, read_input_file, Data, Model, ModelError, Robot, MAX_INPUT_FILE_BYTES,
    MAX_XML_DEPTH,
};
use nalgebra::DVector;

const INERTIAL: &str = r#"<inertial><origin xyz="0.1 0 0.2"/><mass value="1.5"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.04"/></inertial>"#;

fn visual(name: &str) -> String {
    format!(r#"<visual name="{name}"><geometry><box size="0.1 0.2 0.3"/></geometry></visual>"#)
}

fn collision(name: &str) -> String {
    format!(
        r#"<collision name="{name}"><geometry><cylinder radius="0.05" length="0.4"/></geometry></collision>"#
    )
}

/// A one-joint robot whose moving link has `children`, in that order.
fn robot(children: &[String]) -> String {
    format!(
        r#"<robot name="r">
  <link name="base"/>
  <link name="arm">
    {}
  </link>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/>
  </joint>
</robot>"#,
        children.join("\n    ")
    )
}

fn visual_names(r: &urdf_rs::Robot, link: usize) -> Vec<String> {
    r.links[link]
        .visual
        .iter()
        .map(|v| v.name.clone().unwrap_or_default())
        .collect()
}

fn collision_names(r: &urdf_rs::Robot, link: usize) -> Vec<String> {
    r.links[link]
        .collision
        .iter()
        .map(|c| c.name.clone().unwrap_or_default())
        .collect()
}

/// The model of the robot with the inertial first and nothing else.
fn reference_model() -> Model {
    Model::from_urdf_str(&robot(&[INERTIAL.to_owned()]), "reference.urdf").unwrap()
}

#[test]
fn visual_inertial_visual() {
    let xml = robot(&[visual("v1"), INERTIAL.to_owned(), visual("v2")]);
    let parsed = parse_urdf(&xml, "t.urdf").unwrap();
    assert_eq!(visual_names(&parsed, 1), ["v1", "v2"]);
    assert!((parsed.links[1].inertial.mass.value - 1.5).abs() < 1e-15);
    assert_eq!(
        Model::from_urdf_str(&xml, "t.urdf").unwrap(),
        reference_model()
    );
}

#[test]
fn collision_inertial_collision_visual() {
    let xml = robot(&[
        collision("c1"),
        INERTIAL.to_owned(),
        collision("c2"),
        visual("v1"),
    ]);
    let parsed = parse_urdf(&xml, "t.urdf").unwrap();
    assert_eq!(collision_names(&parsed, 1), ["c1", "c2"]);
    assert_eq!(visual_names(&parsed, 1), ["v1"]);
    assert_eq!(
        Model::from_urdf_str(&xml, "t.urdf").unwrap(),
        reference_model()
    );
}

#[test]
fn several_visuals_and_collisions_interleaved() {
    let xml = robot(&[
        visual("v1"),
        collision("c1"),
        "<!-- a comment between children -->".to_owned(),
        visual("v2"),
        INERTIAL.to_owned(),
        collision("c2"),
        visual("v3"),
        collision("c3"),
    ]);
    let parsed = parse_urdf(&xml, "t.urdf").unwrap();
    assert_eq!(visual_names(&parsed, 1), ["v1", "v2", "v3"]);
    assert_eq!(collision_names(&parsed, 1), ["c1", "c2", "c3"]);
    assert_eq!(
        Model::from_urdf_str(&xml, "t.urdf").unwrap(),
        reference_model()
    );
    // visuals and collisions without an inertial, on a link fixed to the root
    let xml = xml.replace(
        "<link name=\"base\"/>",
        &format!(
            "<link name=\"base\">{}{}{}</link>",
            collision("b1"),
            visual("b2"),
            collision("b3")
        ),
    );
    let parsed = parse_urdf(&xml, "t.urdf").unwrap();
    assert_eq!(collision_names(&parsed, 0), ["b1", "b3"]);
    assert_eq!(
        Model::from_urdf_str(&xml, "t.urdf").unwrap(),
        reference_model()
    );
}

#[test]
fn two_inertials_name_the_link_and_lines() {
    let xml = robot(&[INERTIAL.to_owned(), visual("v1"), INERTIAL.to_owned()]);
    let e = Model::from_urdf_str(&xml, "t.urdf").unwrap_err();
    assert!(matches!(e, ModelError::Invalid { .. }), "{e:?}");
    assert_eq!(
        e.to_string(),
        "t.urdf: link 'arm': 2 <inertial> elements (lines 4, 6); a link has at most one"
    );
}

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(name)
}

/// The URDF with the children of every link (`<inertial>`, `<visual>`,
/// `<collision>`, each with the text before it) reordered by `permute`: a
/// test rewrite for the shipped files, whose link children never nest an
/// element of the same name.
fn permute_link_children(xml: &str, permute: fn(&mut Vec<&str>)) -> String {
    let mut out = String::new();
    let mut rest = xml;
    while let Some(open) = rest.find("<link ") {
        let tag_end = open + rest[open..].find('>').unwrap() + 1;
        out.push_str(&rest[..tag_end]);
        rest = &rest[tag_end..];
        if out.ends_with("/>") {
            continue;
        }
        let close = rest.find("</link>").unwrap();
        let body = &rest[..close];
        let mut children = Vec::new();
        let mut from = 0;
        loop {
            let next = ["<inertial", "<visual", "<collision"]
                .iter()
                .filter_map(|t| body[from..].find(t).map(|k| (from + k, &t[1..])))
                .min();
            let Some((start, name)) = next else { break };
            let end = start + body[start..].find(&format!("</{name}>")).unwrap() + name.len() + 3;
            children.push(&body[from..end]);
            from = end;
        }
        permute(&mut children);
        for c in children {
            out.push_str(c);
        }
        out.push_str(&body[from..]);
        rest = &rest[close..];
    }
    out.push_str(rest);
    out
}

fn reverse(children: &mut Vec<&str>) {
    children.reverse();
}

/// The last child first, then the others in file order.
fn last_first(children: &mut Vec<&str>) {
    children.rotate_right(1);
}

#[test]
fn shipped_robots_load_the_same_with_link_children_in_any_order() {
    for name in [
        "rcmm/rcmm.urdf",
        "arm7/arm7.urdf",
        "single-link/single-link.urdf",
    ] {
        let path = shipped(name);
        let xml = std::fs::read_to_string(&path).unwrap();
        let original = Model::from_urdf_file(&path).unwrap();
        let n = original.dof();
        let configurations: Vec<DVector<f64>> = (0..4)
            .map(|k| DVector::from_fn(n, |i, _| (0.37 * (i + 1) as f64 + 1.1 * f64::from(k)).sin()))
            .collect();
        let mut data = Data::new(&original);
        let masses: Vec<_> = configurations
            .iter()
            .map(|q| crba(&original, &mut data, q).unwrap().clone())
            .collect();
        for permute in [reverse as fn(&mut Vec<&str>), last_first] {
            let permuted_xml = permute_link_children(&xml, permute);
            assert_eq!(permuted_xml.len(), xml.len(), "{name}");
            let permuted = Model::from_urdf_str(&permuted_xml, name).unwrap();
            assert_eq!(permuted, original, "{name}");
            let (a, b) = (
                parse_urdf(&xml, name).unwrap(),
                parse_urdf(&permuted_xml, name).unwrap(),
            );
            for (la, lb) in a.links.iter().zip(&b.links) {
                assert_eq!(la.visual.len(), lb.visual.len(), "{name}");
                assert_eq!(la.collision.len(), lb.collision.len(), "{name}");
            }
            let mut data = Data::new(&permuted);
            for (k, (q, m)) in configurations.iter().zip(&masses).enumerate() {
                assert_eq!(
                    crba(&permuted, &mut data, q).unwrap(),
                    m,
                    "{name}, configuration {k}"
                );
            }
        }
    }
    // the rcmm file has two visuals on a link: with the last child first,
    // the inertial sits between them, which urdf-rs alone refuses
    let xml = std::fs::read_to_string(shipped("rcmm/rcmm.urdf")).unwrap();
    let e = urdf_rs::read_from_string(&permute_link_children(&xml, last_first)).unwrap_err();
    assert!(e.to_string().contains("duplicate field `visual`"), "{e}");
}

/// `levels` nested `<tag>` elements.
fn nested(tag: &str, levels: usize) -> String {
    format!(
        "{}{}",
        format!("<{tag}>").repeat(levels),
        format!("</{tag}>").repeat(levels)
    )
}

fn depth_message(path: &str, line: usize) -> String {
    format!("{path}: XML nested deeper than {MAX_XML_DEPTH} levels (line {line})")
}

#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    assert_eq!(MAX_XML_DEPTH, 64);
    let base = robot(&[INERTIAL.to_owned()]);
    // 20 000 levels inside <robot>, beside the links
    let deep = base.replace(
        "</robot>",
        &format!("  {}\n</robot>", nested("gazebo", 20_000)),
    );
    assert!(deep.len() > 250_000);
    let e = Model::from_urdf_str(&deep, "deep.urdf").unwrap_err();
    assert!(matches!(e, ModelError::Parse { .. }), "{e:?}");
    assert_eq!(e.to_string(), depth_message("deep.urdf", 10));
    // inside a link
    let deep = base.replace(
        INERTIAL,
        &format!("{INERTIAL}\n{}", nested("visual", 20_000)),
    );
    assert_eq!(
        Model::from_urdf_str(&deep, "deep.urdf")
            .unwrap_err()
            .to_string(),
        depth_message("deep.urdf", 5)
    );
    // garbage: no robot, unclosed, many lines
    let garbage = "<x>\n".repeat(100_000);
    assert_eq!(
        Model::from_urdf_str(&garbage, "garbage.urdf")
            .unwrap_err()
            .to_string(),
        depth_message("garbage.urdf", 65)
    );
    assert_eq!(
        parse_urdf(&nested("a", 100_000), "g.urdf")
            .unwrap_err()
            .to_string(),
        depth_message("g.urdf", 1)
    );
}

#[test]
fn nesting_up_to_the_cap_is_read() {
    let base = robot(&[INERTIAL.to_owned()]);
    // <robot> is level 1: 63 more levels are accepted, 64 are not
    let at_cap = base.replace("</robot>", &format!("{}</robot>", nested("gazebo", 63)));
    assert_eq!(
        Model::from_urdf_str(&at_cap, "t.urdf").unwrap(),
        reference_model()
    );
    let beyond = base.replace("</robot>", &format!("{}</robot>", nested("gazebo", 64)));
    assert_eq!(
        Model::from_urdf_str(&beyond, "t.urdf")
            .unwrap_err()
            .to_string(),
        depth_message("t.urdf", 10)
    );
}

#[test]
fn deep_urdf_named_by_a_robot_file_names_the_urdf() {
    let d = TempDir::new("flexjoint-urdf-input", "deep-robot-file");
    let urdf = d.write(
        "deep.urdf",
        &robot(&[INERTIAL.to_owned()])
            .replace("</robot>", &format!("{}</robot>", nested("a", 20_000))),
    );
    let toml = d.write("robot.toml", "urdf = \"deep.urdf\"\n");
    let e = Robot::from_file(&toml).unwrap_err().to_string();
    assert_eq!(e, depth_message(&urdf.display().to_string(), 10));
}

#[cfg(unix)]
#[test]
fn special_files_are_refused_naming_the_path_and_kind() {
    let e = Robot::from_file("/dev/zero").unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }), "{e:?}");
    assert_eq!(
        e.to_string(),
        "/dev/zero: cannot read file: the robot file is a character device, not a regular file"
    );
    let e = Model::from_urdf_file("/dev/null").unwrap_err().to_string();
    assert_eq!(
        e,
        "/dev/null: cannot read file: the URDF is a character device, not a regular file"
    );
    let d = TempDir::new("flexjoint-urdf-input", "special");
    let e = Robot::from_file(d.path()).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: cannot read file: the robot file is a directory, not a regular file",
            d.path().display()
        )
    );
    // a robot file naming a directory, a FIFO
    d.write("dir.toml", "urdf = \".\"\n");
    let e = Robot::from_file(d.join("dir.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with("cannot read file: the URDF is a directory, not a regular file"),
        "{e}"
    );
    let fifo = d.join("pipe.urdf");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        d.write("fifo.toml", "urdf = \"pipe.urdf\"\n");
        let e = Robot::from_file(d.join("fifo.toml"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            format!(
                "{}: cannot read file: the URDF is a named pipe (FIFO), not a regular file",
                fifo.display()
            )
        );
        let e = Robot::from_file(&fifo).unwrap_err().to_string();
        assert!(e.contains("the robot file is a named pipe (FIFO)"), "{e}");
    }
}

#[test]
fn files_above_the_size_cap_are_refused_naming_the_size() {
    assert_eq!(MAX_INPUT_FILE_BYTES, 16 * 1024 * 1024);
    let d = TempDir::new("flexjoint-urdf-input", "size");
    let big = d.join("big.urdf");
    // a sparse file: no disk space used
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(MAX_INPUT_FILE_BYTES + 1).unwrap();
    drop(f);
    let e = Robot::from_file(&big).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: cannot read file: the robot file is 16.0 MiB (16777217 bytes), above the limit of 16 MiB (16777216 bytes)",
            big.display()
        )
    );
    let ok = d.join("at-cap.txt");
    let f = std::fs::File::create(&ok).unwrap();
    f.set_len(MAX_INPUT_FILE_BYTES).unwrap();
    drop(f);
    assert_eq!(
        read_input_file(&ok, "text").unwrap().len() as u64,
        MAX_INPUT_FILE_BYTES
    );
}
