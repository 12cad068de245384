//! What the study tests share: the tiny study fixture, a refused study file's message, the
//! binary with the machine's thread setting cleared, and a file read that names the file.

#![allow(dead_code, reason = "each test binary uses its own subset")]

use std::path::Path;
use std::process::Command;

use pitwall::study::Study;

/// The tiny study, as a user would write it.
pub const TINY: &str = include_str!("../fixtures/tiny-study.toml");

pub fn parse_err(text: &str) -> String {
    Study::parse(text, "bad.toml").expect_err("the study should be refused").to_string()
}

pub fn pitwall() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_pitwall"));
    cmd.env_remove("PITWALL_THREADS");
    cmd
}

pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}
