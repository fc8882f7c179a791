//! Certificate bytes (`check_certificate_text`): never a panic, bounded work; a certificate
//! that verifies proves exactly what a genuine certificate of the committed corpus proves
//! (the same vehicle digest, parameters, claims and verdicts; only the free-text vehicle
//! name may differ). A mutant of a genuine certificate that verifies with other claims, or
//! a verified certificate of a vehicle no genuine certificate covers, is a finding (a
//! forged certificate passing, or a new genuine one to add to the corpus after review).
#![no_main]

use std::sync::OnceLock;

use hinged_quad::certificate::checker::check_certificate_text;
use hinged_quad::certificate::report::Report;
use libfuzzer_sys::fuzz_target;

const GENUINE: [&[u8]; 2] = [
    include_bytes!("../corpus/certificate/genuine-experimental-paper.json"),
    include_bytes!("../corpus/certificate/genuine-experimental-full-thrust.json"),
];

fn genuine() -> &'static [Report] {
    static REPORTS: OnceLock<Vec<Report>> = OnceLock::new();
    REPORTS.get_or_init(|| {
        GENUINE
            .iter()
            .map(|b| check_certificate_text(b).expect("a genuine certificate verifies"))
            .collect()
    })
}

fuzz_target!(|data: &[u8]| {
    let genuine = genuine();
    match check_certificate_text(data) {
        Ok(mut report) => {
            let g = genuine
                .iter()
                .find(|g| {
                    g.vehicle_digest == report.vehicle_digest && g.force_model == report.force_model
                })
                .unwrap_or_else(|| {
                    panic!(
                        "verified a certificate of vehicle {} ({:?}) no genuine one covers",
                        report.vehicle_digest, report.force_model
                    )
                });
            report.vehicle_name.clone_from(&g.vehicle_name);
            assert!(
                report == *g,
                "verified claims that differ from the genuine certificate's"
            );
        }
        Err(e) => assert!(!e.to_string().trim().is_empty(), "an empty error"),
    }
});
