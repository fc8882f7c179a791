//! A scenario file's text (`ScenarioFile::parse`): never a panic; an error says what was
//! wrong; accepted scenarios written back as TOML parse to the same scenarios.
#![no_main]

use hinged_quad::scenario::ScenarioFile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match ScenarioFile::parse(text) {
        Ok(file) => {
            let written = toml::to_string(&file).expect("accepted scenarios serialise");
            let again = ScenarioFile::parse(&written)
                .unwrap_or_else(|e| panic!("the written scenarios are refused: {e}\n{written}"));
            assert_eq!(
                again, file,
                "the round trip changed the scenarios\n{written}"
            );
        }
        Err(e) => assert!(!e.trim().is_empty(), "an empty error"),
    }
});
