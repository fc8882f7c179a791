//! A vehicle file's text (`parse_vehicle`): never a panic; an error says what was wrong; an
//! accepted vehicle written back as its canonical table (`to_toml`) parses to the same
//! vehicle.
#![no_main]

use hinged_quad::vehicle_file::{parse_vehicle, to_toml};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_vehicle(text) {
        Ok(v) => {
            let written = to_toml(&v);
            let again = parse_vehicle(&written)
                .unwrap_or_else(|e| panic!("the written vehicle is refused: {e}\n{written}"));
            assert_eq!(again, v, "the round trip changed the vehicle\n{written}");
        }
        Err(e) => assert!(!e.to_string().trim().is_empty(), "an empty error"),
    }
});
