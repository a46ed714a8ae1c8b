//! The integration tests, as one test binary: each file beside this one is a module
//! of it (`cargo test --test suite culling::` runs one file's tests). One binary links
//! once and lets libtest spread every file's tests over the cores together, where
//! sixteen binaries ran one after another, each ending on its slowest test. The soak
//! (`tests/soak.rs`) stays a binary of its own: it measures its own process's memory.

mod common;

mod api;
mod backfaces;
mod bench;
mod cli;
mod culling;
mod farfield;
mod faults;
mod fuzz_regressions;
mod gallery;
mod loaders;
mod materials;
mod models;
mod shading;
mod stress;
mod untrusted;
