//! Robot TOML files: `RobotFile::from_toml_str`, its round trip through
//! `to_toml`, and `Robot::from_toml_str` as if the text were a file in
//! `robots/rcmm/` (so `urdf = "rcmm.urdf"` loads the shipped URDF), then
//! the joint check and the dynamics of every robot that loads.
#![no_main]

use flexjoint_fuzz::{assert_one_line, exercise_robot, rcmm_dir};
use flexjoint_model::{Robot, RobotFile};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = rcmm_dir().join("fuzz.toml");
    match RobotFile::from_toml_str(text, &path) {
        Ok(file) => {
            if let Err(e) = file.to_toml() {
                assert_one_line("RobotFile::to_toml", &e);
            }
        }
        Err(e) => assert_one_line("RobotFile::from_toml_str", &e),
    }
    match Robot::from_toml_str(text, &path) {
        Ok(robot) => exercise_robot(&robot),
        Err(e) => assert_one_line("Robot::from_toml_str", &e),
    }
});
