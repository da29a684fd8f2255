//! `ghv-guidance`: the guidance process of the GHV runtime (see `ghv::nodes::guidance`).

fn main() -> std::process::ExitCode {
    ghv::nodes::node_main(ghv::nodes::guidance::run)
}
