//! The `scorbot-sim` binary: see `scorbot-sim --help`.

fn main() -> std::process::ExitCode {
    scorbot_sim::cli::main()
}
