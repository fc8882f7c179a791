//! A campaign file's text (`Campaign::parse`): never a panic; an error says what was
//! wrong; an accepted campaign written back as TOML parses to the same campaign.
#![no_main]

use hinged_quad::comparison::campaign::Campaign;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Campaign::parse(text) {
        Ok(c) => {
            let written = toml::to_string(&c).expect("an accepted campaign serialises");
            let again = Campaign::parse(&written)
                .unwrap_or_else(|e| panic!("the written campaign is refused: {e}\n{written}"));
            assert_eq!(again, c, "the round trip changed the campaign\n{written}");
        }
        Err(e) => assert!(!e.trim().is_empty(), "an empty error"),
    }
});
