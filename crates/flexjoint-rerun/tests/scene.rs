//! The scene without Rerun: link poses from the URDF chain against
//! flexjoint-model's forward kinematics, the trace reader's errors.

use std::path::Path;

use flexjoint_model::{forward_kinematics, Data, Model};
use flexjoint_rapier::MeshOptions;
use flexjoint_rerun::scene::{RobotScene, Shape};
use flexjoint_rerun::TraceTable;
use nalgebra::DVector;

fn rcmm() -> (urdf_rs::Robot, Model) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/rcmm/rcmm.urdf");
    let text = std::fs::read_to_string(&path).unwrap();
    let urdf = flexjoint_model::parse_urdf(&text, "rcmm.urdf").unwrap();
    let model = Model::from_urdf_str(&text, "rcmm.urdf").unwrap();
    (urdf, model)
}

#[test]
fn link_poses_equal_forward_kinematics() {
    let (urdf, model) = rcmm();
    let scene = RobotScene::from_urdf(&urdf, &MeshOptions::default(), "rcmm.urdf").unwrap();
    let mut data = Data::new(&model);
    let names: Vec<String> = model.joint_names().map(str::to_owned).collect();
    for q in [[0.0, 0.0, 0.0], [0.3, -0.4, 0.05], [-1.2, 0.9, 0.11]] {
        let poses = scene.poses(&|j| names.iter().position(|n| n == j).map(|i| q[i]));
        forward_kinematics(&model, &mut data, &DVector::from_row_slice(&q)).unwrap();
        for (i, body) in model.bodies().iter().enumerate() {
            let k = scene.link_index(&body.link).unwrap();
            let dp = (poses[k].translation - data.body_position(i)).norm();
            let dr = (poses[k].rotation - data.body_rotation(i)).norm();
            assert!(
                dp < 1e-12 && dr < 1e-12,
                "{} at {q:?}: {dp}, {dr}",
                body.link
            );
        }
    }
    // every link of the URDF, the fixed ones included, with the visuals of the file
    assert_eq!(scene.links.len(), urdf.links.len());
    let link2 = &scene.links[scene.link_index("link2").unwrap()];
    assert!(matches!(link2.visuals[0].shape, Shape::Box(_)));
    assert!(matches!(link2.visuals[1].shape, Shape::Cylinder { .. }));
}

#[test]
fn bad_traces_are_one_line_naming_the_file_and_line() {
    let e = |text: &str| {
        TraceTable::parse(text.as_bytes(), "trace.csv")
            .unwrap_err()
            .to_string()
    };
    assert!(e("").contains("trace.csv: empty file"));
    assert!(e("x [s],q.q1 [rad]\n").contains("first column must be `t [s]`"));
    assert_eq!(
        e("t [s],q.q1 [rad]\n0,1\n0.001,abc\n"),
        "trace.csv: line 3: `abc` is not a number"
    );
    assert!(e("t [s],q.q1 [rad]\n0,1,2\n").contains("line 2: expected 2 fields"));
    assert!(e("t [s],q.q1 [rad]\n0\n").contains("line 2: expected 2 fields"));
    let t = TraceTable::parse(
        "t [s],q.q1 [rad],port_clearance [m]\n0,1,inf\n".as_bytes(),
        "x",
    )
    .unwrap();
    assert_eq!(t.len(), 1);
    assert_eq!(t.column("q.q1"), Some(&[1.0][..]));
    assert_eq!(t.column("port_clearance"), Some(&[f64::INFINITY][..]));
}

#[test]
fn a_cycle_in_the_joints_is_an_error_not_a_hang() {
    let urdf = flexjoint_model::parse_urdf(
        r#"<robot name="c"><link name="r"/><link name="a"/><link name="b"/>
        <joint name="j1" type="fixed"><parent link="r"/><child link="a"/></joint>
        <joint name="j2" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="j3" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
        "c.urdf",
    );
    // the parser may refuse it itself; if it does not, the scene must
    if let Ok(urdf) = urdf {
        assert!(RobotScene::from_urdf(&urdf, &MeshOptions::default(), "c.urdf").is_err());
    }
}
