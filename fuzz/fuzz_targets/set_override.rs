//! `--set KEY=VALUE` overrides: each line of the input is one override,
//! applied to the shipped `robots/rcmm/scenarios/pd.toml`; a scenario that
//! still parses is built and checked as `flexjoint check` does.
#![no_main]

use flexjoint_fuzz::{assert_one_line, build_and_check};
use flexjoint_scenario::Scenario;
use libfuzzer_sys::fuzz_target;

const BASE: &str = include_str!("../../robots/rcmm/scenarios/pd.toml");

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let overrides: Vec<String> = text.lines().map(str::to_owned).collect();
    match Scenario::from_toml_str(BASE, "pd.toml", &overrides) {
        Ok(s) => build_and_check(s, "pd.toml"),
        Err(e) => assert_one_line("Scenario::from_toml_str with --set", &e),
    }
});
