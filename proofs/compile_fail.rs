//! Machine-checked statements about the configuration types: every file in `proofs/fail/`
//! is a move the paper does not allow, and must not compile. The compiler's expected output
//! is committed next to each case (`*.stderr`); regenerate with
//! `TRYBUILD=overwrite cargo test --test proofs` after a deliberate change.

#[test]
fn illegal_configuration_moves_do_not_compile() {
    let t = trybuild::TestCases::new();
    t.compile_fail("proofs/fail/*.rs");
}
