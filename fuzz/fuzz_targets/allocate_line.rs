//! One `allocate` input line (`parse_request_line`): never a panic; an error says what was
//! wrong; an accepted request is finite and, written back as JSON, parses to the same
//! request.
#![no_main]

use hinged_quad::request_line::parse_request_line;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_request_line(text) {
        Ok(r) => {
            assert!(r.wrench.iter().chain(r.omega.iter()).all(|x| x.is_finite()));
            let w = r.wrench;
            let line = serde_json::json!({
                "f_sigma": w[0],
                "tau": [w[1], w[2], w[3]],
                "omega": [r.omega[0], r.omega[1], r.omega[2]],
            })
            .to_string();
            let again = parse_request_line(&line)
                .unwrap_or_else(|e| panic!("the written request is refused: {e}\n{line}"));
            assert_eq!(again, r, "the round trip changed the request\n{line}");
        }
        Err(e) => assert!(!e.trim().is_empty(), "an empty error"),
    }
});
