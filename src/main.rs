//! The `pitwall` binary: everything lives in the library.

fn main() -> std::process::ExitCode {
    // Both before any thread starts.
    pitwall::threads::fix_matmul_threads();
    pitwall::model::memory::keep_large_buffers();
    pitwall::cli::main()
}
