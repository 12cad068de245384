//! The `pitwall` binary: everything lives in the library.

fn main() -> std::process::ExitCode {
    pitwall::model::memory::keep_large_buffers();
    pitwall::cli::main()
}
