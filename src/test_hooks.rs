//! Test-only knobs read from the environment. Nothing here is for users: the bench
//! tests use them to make a run measurably slower in one known place.
//!
//! `LIGHTSUM_TEST_SLOW_PASS=tonemap:N` makes every frame dispatch the tonemap pass N
//! times in all instead of once (the pass reads the HDR image and writes the LDR
//! image, so repeating it changes no pixel; only its GPU timestamp grows). Only
//! `tonemap` is wired; the variable is read once per process.

use std::sync::OnceLock;

/// The variable's name.
const SLOW_PASS_VAR: &str = "LIGHTSUM_TEST_SLOW_PASS";

/// How many times `pass` is to be dispatched per frame: N where
/// `LIGHTSUM_TEST_SLOW_PASS=pass:N`, else 1.
pub(crate) fn slow_pass_repeats(pass: &str) -> u32 {
    static SLOW: OnceLock<Option<(String, u32)>> = OnceLock::new();
    let slow = SLOW.get_or_init(|| {
        let value = std::env::var(SLOW_PASS_VAR).ok()?;
        let parsed = parse(&value);
        if parsed.is_none() {
            eprintln!("lightsum: ignoring {SLOW_PASS_VAR}={value} (expected tonemap:N)");
        }
        parsed
    });
    match slow {
        Some((name, n)) if name == pass => *n,
        _ => 1,
    }
}

/// `PASS:N` with N in 1..=10000.
fn parse(value: &str) -> Option<(String, u32)> {
    let (pass, n) = value.split_once(':')?;
    let n: u32 = n.trim().parse().ok().filter(|n| (1..=10_000).contains(n))?;
    (pass.trim() == "tonemap").then(|| (pass.trim().to_string(), n))
}

#[cfg(test)]
mod tests {
    #[test]
    fn parses_only_the_wired_pass_with_a_count() {
        assert_eq!(super::parse("tonemap:8"), Some(("tonemap".into(), 8)));
        assert_eq!(super::parse("shade:8"), None);
        assert_eq!(super::parse("tonemap"), None);
        assert_eq!(super::parse("tonemap:0"), None);
    }
}
