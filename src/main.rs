//! The `atomcast` binary: parses the command line and hands over to [`atomcast::cli`].

fn main() -> std::process::ExitCode {
    atomcast::cli::main()
}
