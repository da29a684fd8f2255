//! `ghv-recorder`: the recorder process of the GHV runtime (see `ghv::nodes::recorder`).

fn main() -> std::process::ExitCode {
    ghv::nodes::recorder::main_from(std::env::args_os())
}
