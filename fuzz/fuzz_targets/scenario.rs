//! Scenario files: `Scenario::from_toml_str` (TOML, schema, controller and
//! observer tables, validation); every scenario that parses is built as if
//! it were a file in `robots/rcmm/scenarios/` (so `robot = "../rcmm.toml"`
//! loads the shipped robot) and checked as `flexjoint check` does.
#![no_main]

use flexjoint_fuzz::{assert_one_line, build_and_check};
use flexjoint_scenario::Scenario;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Scenario::from_toml_str(text, "fuzz.toml", &[]) {
        Ok(s) => build_and_check(s, "fuzz.toml"),
        Err(e) => assert_one_line("Scenario::from_toml_str", &e),
    }
});
