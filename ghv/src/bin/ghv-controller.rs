//! `ghv-controller`: the controller process of the GHV runtime (see `ghv::nodes::controller`).

fn main() -> std::process::ExitCode {
    ghv::nodes::node_main(ghv::nodes::controller::run)
}
