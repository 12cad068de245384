//! Jobs that both faces run, written once: the CLI prints their progress, the TUI shows it.
//! Each reports progress as data and errors as values.

pub mod training;
