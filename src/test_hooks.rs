//! Test-only knobs read from the environment. Nothing here is for users: the bench
//! tests use them to make a run measurably slower in one known place.
//!
//! `LIGHTSUM_TEST_SLOW_PASS=tonemap:N` makes every frame dispatch the tonemap pass N
//! times in all instead of once (the pass reads the HDR image and writes the LDR
//! image, so repeating it changes no pixel; only its GPU timestamp grows), and a
//! frame that would fold the tonemapping into its last HDR pass runs the separate
//! pass instead (`tonemap:1`: the frame as it was before the fold, to measure it).
//! Only `tonemap` is wired; the variable is read once per process.
//!
//! `LIGHTSUM_TEST_SHARED_BOUNDS=1` makes the tile-bounds pass reduce each block
//! through shared memory, as on devices whose subgroups are smaller than a block's
//! row, instead of with subgroup operations (`tests/bench.rs` compares the two).
//!
//! `LIGHTSUM_TEST_SHADE_LOOPS=rolled|unrolled` makes every frame take that variant of
//! the shade pass's shared loops where the device has both, whatever their length
//! (`tests/cli.rs` renders the same frames both ways).
//!
//! `LIGHTSUM_TEST_WORKGROUP_BLOCKS=1` makes the far field's block pass run a
//! workgroup of 8×8 invocations per block, as on GPUs, instead of one subgroup per
//! block on CPU devices (`tests/cli.rs` compares the two).
//!
//! `LIGHTSUM_TEST_FACING=on|off` makes every tiled frame's refinement test (or not
//! test) whether each light faces the block, whatever the length of its lists
//! (`tests/cli.rs` renders the same frames both ways).

use std::sync::OnceLock;

/// The variable's name.
const SLOW_PASS_VAR: &str = "LIGHTSUM_TEST_SLOW_PASS";

/// How many times `pass` is to be dispatched per frame: N where
/// `LIGHTSUM_TEST_SLOW_PASS=pass:N`, else 1.
pub(crate) fn slow_pass_repeats(pass: &str) -> u32 {
    slow_pass(pass).unwrap_or(1)
}

/// Whether `LIGHTSUM_TEST_SLOW_PASS` names `pass`: then a frame runs it as a pass of
/// its own even where it would fold it into another (the tonemap into the last HDR
/// dispatch), so that `tonemap:1` measures the frame with the separate pass.
pub(crate) fn pass_forced(pass: &str) -> bool {
    slow_pass(pass).is_some()
}

/// Whether the tile bounds are to take their shared-memory path on any device.
pub(crate) fn shared_tile_bounds() -> bool {
    static SHARED: OnceLock<bool> = OnceLock::new();
    *SHARED
        .get_or_init(|| std::env::var_os("LIGHTSUM_TEST_SHARED_BOUNDS").is_some_and(|v| v == "1"))
}

/// Whether the far field's block pass is to run 8×8 workgroups on any device.
pub(crate) fn workgroup_blocks() -> bool {
    static WORKGROUP: OnceLock<bool> = OnceLock::new();
    *WORKGROUP.get_or_init(|| {
        std::env::var_os("LIGHTSUM_TEST_WORKGROUP_BLOCKS").is_some_and(|v| v == "1")
    })
}

/// `Some(true)` where the variable `var` is `yes`, `Some(false)` where it is `no`,
/// `None` where it is unset (or anything else, which is reported once).
fn forced_choice(var: &str, yes: &str, no: &str) -> Option<bool> {
    match std::env::var(var).ok()? {
        v if v == yes => Some(true),
        v if v == no => Some(false),
        other => {
            eprintln!("lightsum: ignoring {var}={other} (expected {no} or {yes})");
            None
        }
    }
}

/// The shade loops' variant forced by `LIGHTSUM_TEST_SHADE_LOOPS`: `Some(true)`
/// unrolled, `Some(false)` rolled, `None` as the frame's loops ask.
pub(crate) fn forced_shade_loops() -> Option<bool> {
    static FORCED: OnceLock<Option<bool>> = OnceLock::new();
    *FORCED.get_or_init(|| forced_choice("LIGHTSUM_TEST_SHADE_LOOPS", "unrolled", "rolled"))
}

/// Whether tiled refinement tests facing, forced by `LIGHTSUM_TEST_FACING=on|off`;
/// `None` as the frame's lists ask.
pub(crate) fn forced_facing() -> Option<bool> {
    static FORCED: OnceLock<Option<bool>> = OnceLock::new();
    *FORCED.get_or_init(|| forced_choice("LIGHTSUM_TEST_FACING", "on", "off"))
}

fn slow_pass(pass: &str) -> Option<u32> {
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
        Some((name, n)) if name == pass => Some(*n),
        _ => None,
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
