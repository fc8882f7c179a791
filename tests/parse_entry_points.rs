//! The parsing entry points a fuzzer drives — vehicle, campaign and scenario files, an
//! `allocate` line, `merge`'s shard texts — on the committed seed corpus
//! (`fuzz/corpus/<entry point>/`, each file named `valid_*` or `invalid_*` for what it must
//! give) and on thousands of mutants of it: every call returns `Ok` or `Err`, none panics.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use hinged_quad::comparison::campaign::{self, Campaign, SHARD_TEXT_SEPARATOR};
use hinged_quad::request_line::parse_request_line;
use hinged_quad::scenario::ScenarioFile;
use hinged_quad::vehicle_file::parse_vehicle;

/// An entry point: `Ok(true)` when it accepted the text, `Ok(false)` when it refused it.
type Entry = fn(&str) -> bool;

const ENTRIES: [(&str, Entry); 5] = [
    ("vehicle", |t| parse_vehicle(t).is_ok()),
    ("campaign", |t| Campaign::parse(t).is_ok()),
    ("scenario", |t| ScenarioFile::parse(t).is_ok()),
    ("allocate_line", |t| parse_request_line(t).is_ok()),
    ("merge", |t| {
        let texts: Vec<&str> = t.split(SHARD_TEXT_SEPARATOR).collect();
        campaign::merge_texts(&texts).is_ok()
    }),
];

fn corpus(entry: &str) -> Vec<(PathBuf, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(entry);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect()
}

/// Calls `entry` on `text`; a panic fails the test with the input saved to a file.
fn call(name: &str, entry: Entry, text: &str) -> bool {
    match catch_unwind(AssertUnwindSafe(|| entry(text))) {
        Ok(accepted) => accepted,
        Err(_) => {
            let path = std::env::temp_dir().join(format!(
                "hinged-quad-panic-{name}-{}.txt",
                std::process::id()
            ));
            let _ = std::fs::write(&path, text);
            panic!("{name} panicked on the input saved in {}", path.display());
        }
    }
}

#[test]
fn the_seed_corpus_is_what_its_names_say() {
    for (name, entry) in ENTRIES {
        let files = corpus(name);
        assert!(files.len() >= 4, "{name}: {} files", files.len());
        for (path, text) in files {
            let file = path.file_name().unwrap().to_string_lossy().into_owned();
            let want = file.starts_with("valid_");
            assert!(want || file.starts_with("invalid_"), "{file}");
            assert_eq!(call(name, entry, &text), want, "{name}/{file}");
        }
    }
}

/// SplitMix64: a deterministic stream for the mutations.
struct Stream(u64);

impl Stream {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Tokens a mutation inserts: extreme numbers, structure, the separator.
const TOKENS: [&str; 24] = [
    "1e308",
    "-1e308",
    "5e-324",
    "-1",
    "0",
    "nan",
    "inf",
    "-0.0",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "10000000",
    "\"",
    "[",
    "]",
    "{",
    "}",
    ",",
    "=",
    ":",
    "\n",
    "[[scenario]]\n",
    "%%",
    "null",
];

/// `text` with one to three mutations: a character replaced, a range deleted or repeated, a
/// token inserted, a number replaced by a token.
fn mutate(text: &str, s: &mut Stream) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for _ in 0..1 + s.below(3) {
        let n = chars.len();
        let at = s.below(n + 1);
        match s.below(5) {
            0 if n > 0 => {
                let pool = b"0123456789.-e,\"[]{}=:\n x";
                let c = pool[s.below(pool.len())] as char;
                chars[at.min(n - 1)] = c;
            }
            1 => {
                let end = (at + 1 + s.below(64)).min(n);
                chars.drain(at.min(end)..end);
            }
            2 => {
                let end = (at + 1 + s.below(256)).min(n);
                let piece: Vec<char> = chars[at.min(end)..end].to_vec();
                chars.splice(at..at, piece);
            }
            3 => {
                let t = TOKENS[s.below(TOKENS.len())];
                chars.splice(at..at, t.chars());
            }
            _ => {
                // The number starting at or after `at`, replaced by a token.
                let Some(start) = (at..n).find(|k| chars[*k].is_ascii_digit()) else {
                    continue;
                };
                let end = (start..n)
                    .find(|k| !(chars[*k].is_ascii_digit() || ".e-+".contains(chars[*k])))
                    .unwrap_or(n);
                let t = TOKENS[s.below(12)];
                chars.splice(start..end, t.chars());
            }
        }
    }
    chars.into_iter().collect()
}

#[test]
fn no_mutant_of_the_seed_corpus_makes_an_entry_point_panic() {
    let mut s = Stream(0x5EED);
    let mut accepted = [0usize; 5];
    let mut total = [0usize; 5];
    for (k, (name, entry)) in ENTRIES.into_iter().enumerate() {
        // The big merge inputs get fewer mutants (each is 40 kB of JSON).
        let per_file = if name == "merge" { 150 } else { 400 };
        for (_, text) in corpus(name) {
            for _ in 0..per_file {
                let m = mutate(&text, &mut s);
                total[k] += 1;
                accepted[k] += usize::from(call(name, entry, &m));
            }
        }
    }
    // Some mutants are still accepted (a changed comment, an equivalent number) and most are
    // refused: the mutations reach both outcomes of every entry point.
    for (k, (name, _)) in ENTRIES.iter().enumerate() {
        assert!(
            accepted[k] > 0 && accepted[k] < total[k],
            "{name}: {} of {} accepted",
            accepted[k],
            total[k]
        );
    }
}

#[test]
fn hostile_shard_counts_are_refused_without_panicking_or_allocating() {
    let two = corpus("merge")
        .into_iter()
        .find(|(p, _)| p.ends_with("valid_two_shards.txt"))
        .unwrap()
        .1;
    let first = two.split(SHARD_TEXT_SEPARATOR).next().unwrap();
    let base: serde_json::Value = serde_json::from_str(first).unwrap();
    type Edit = fn(&mut serde_json::Value);
    let edits: [(Edit, &str); 7] = [
        (
            |j| j["shard"] = serde_json::json!({"index": 0, "count": 2}),
            "shard 0/2",
        ),
        (
            |j| j["shard"] = serde_json::json!({"index": 3, "count": 2}),
            "shard 3/2",
        ),
        (
            |j| j["shard"] = serde_json::json!({"index": 1, "count": 0}),
            "shard 1/0",
        ),
        (
            |j| j["shard"] = serde_json::json!({"index": u64::MAX, "count": u64::MAX}),
            "more shards",
        ),
        (|j| j["campaign"]["runs"] = 0.into(), "campaign.runs = 0"),
        (
            |j| j["draws"][0]["draw"] = u64::MAX.into(),
            "holds draw 18446744073709551615",
        ),
        (
            |j| j["runs"] = u64::MAX.into(),
            "runs = 18446744073709551615",
        ),
    ];
    for (edit, needle) in edits {
        let mut j = base.clone();
        edit(&mut j);
        let text = j.to_string();
        let e = catch_unwind(|| campaign::merge_texts(&[&text]))
            .unwrap_or_else(|_| panic!("{needle}: panicked"))
            .unwrap_err();
        assert!(e.to_string().contains(needle), "{needle}: {e}");
    }
}

#[test]
fn nesting_a_hundred_thousand_deep_is_refused_not_a_stack_overflow() {
    let n = 100_000;
    let toml = format!("a = {}1{}", "[".repeat(n), "]".repeat(n));
    let inline = format!("a = {}1{}", "{b = ".repeat(n), "}".repeat(n));
    let json = format!("{}1{}", "[".repeat(n), "]".repeat(n));
    for (name, entry) in ENTRIES {
        for text in [&toml, &inline, &json] {
            assert!(!call(name, entry, text), "{name} accepted a deep nest");
        }
    }
}
