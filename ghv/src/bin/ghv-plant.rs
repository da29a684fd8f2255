//! `ghv-plant`: the plant process of the GHV runtime (see `ghv::nodes::plant`).

fn main() -> std::process::ExitCode {
    ghv::nodes::node_main(ghv::nodes::plant::run)
}
