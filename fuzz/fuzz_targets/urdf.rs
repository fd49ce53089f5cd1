//! URDF text: `parse_urdf` (the nesting cap, the regrouping of link
//! children, urdf-rs) and `Model::from_urdf_str` (the tree, joints and
//! inertials), then the dynamics of every model that loads.
#![no_main]

use flexjoint_fuzz::{assert_one_line, exercise_model};
use flexjoint_model::{parse_urdf, Model};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(e) = parse_urdf(text, "fuzz.urdf") {
        assert_one_line("parse_urdf", &e);
    }
    match Model::from_urdf_str(text, "fuzz.urdf") {
        Ok(model) => exercise_model(&model),
        Err(e) => assert_one_line("Model::from_urdf_str", &e),
    }
});
