//! The `pitwall` binary: everything lives in the library.

fn main() -> std::process::ExitCode {
    pitwall::cli::main()
}
