//! `merge`'s inputs (`merge_texts`, the shard texts joined by a line holding only `%%`):
//! never a panic; an error says what was wrong; a merged output holds exactly its
//! campaign's draws, in order, and merging it alone (as `campaign.json`) gives it back.
#![no_main]

use hinged_quad::comparison::campaign::{merge_texts, SHARD_TEXT_SEPARATOR};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let texts: Vec<&str> = text.split(SHARD_TEXT_SEPARATOR).collect();
    match merge_texts(&texts) {
        Ok(out) => {
            assert_eq!(out.runs, out.draws.len());
            assert_eq!(out.runs, out.campaign.runs);
            assert!(out.draws.iter().enumerate().all(|(k, d)| d.draw == k));
            let written = serde_json::to_string(&out).expect("a merged output serialises");
            let again = merge_texts(&[&written])
                .unwrap_or_else(|e| panic!("the merged output is refused: {e}"));
            assert_eq!(again, out, "merging the merged output changed it");
        }
        Err(e) => assert!(!e.to_string().trim().is_empty(), "an empty error"),
    }
});
