"""The native fast path: a controller's ``step`` hosted by the runtime's own controller node.

``run_controller(step)`` has the signature and the exit statuses of
``ghv_bus.peer.run_controller``, but the ports, heartbeats, lockstep waits, real-time
deadlines, failsafe and shutdown run in Rust (``ghv_nodes::controller``, through the
``ghv_bus_native`` extension); Python runs only ``step``, once a tick.

The pure-Python helper (``ghv_bus.peer``) is the reference implementation of the bus
contract (bus-schema/README.md); this one exists for speed (BENCHMARKS.md, "A controller
in Python"). The extension looked for: the ``library`` argument, else ``$GHV_BUS_NATIVE``,
else the one installed with the package (``pip install ./bindings/python`` builds it:
``ghv_bus.ghv_bus_native``), else the release build of the checkout this file is in
(``target/release``, or ``target/release/deps`` after a ``cargo test`` alone). Without any,
``run_controller`` flies through the pure-Python helper and says so on its first line.
"""

import importlib.machinery
import importlib.util
import os
import sys
from pathlib import Path

__all__ = ["load", "run_controller"]


def _default_library():
    env = os.environ.get("GHV_BUS_NATIVE")
    if env:
        return Path(env)
    # `cargo build --release` links it beside the binaries; `cargo test` leaves it in deps/.
    release = Path(__file__).resolve().parents[3] / "target" / "release"
    built = release / "libghv_bus_native.so"
    tested = release / "deps" / "libghv_bus_native.so"
    return built if built.is_file() or not tested.is_file() else tested


def load(library=None):
    """The ``ghv_bus_native`` extension module (``ImportError`` naming the file if absent)."""
    if library is None and not os.environ.get("GHV_BUS_NATIVE"):
        try:
            from . import ghv_bus_native  # installed with the package

            return ghv_bus_native
        except ImportError:
            pass
    path = Path(library) if library else _default_library()
    if not path.is_file():
        raise ImportError(f"ghv_bus_native: {path} not found (build it with "
                          "`cargo build --release`, or set GHV_BUS_NATIVE to the .so)")
    loader = importlib.machinery.ExtensionFileLoader("ghv_bus_native", str(path))
    spec = importlib.util.spec_from_file_location("ghv_bus_native", str(path), loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def run_controller(step, library=None):
    """Run the controller role with ``step`` until the flight ends; never returns.

    Exit status: 0 after the last tick, 130 on SIGINT/SIGTERM, 1 on a failure (the node's
    one-line error, or the exception ``step`` raised), 2 on a bad environment; the error is
    one line on stderr.
    """
    try:
        module = load(library)
    except ImportError as e:
        if library is not None or os.environ.get("GHV_BUS_NATIVE"):
            print(f"error: {e}", file=sys.stderr, flush=True)
            sys.exit(1)
        # Nothing built: the pure-Python helper flies the same step.
        print(f"WARN {e}; flying through the pure-Python helper (ghv_bus.peer)", flush=True)
        from . import peer

        peer.run_controller(step)
    status = 0
    try:
        module.run_controller(step)
    except KeyboardInterrupt:
        status = 130
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr, flush=True)
        status = 2
    except RuntimeError as e:
        print(f"error: {e}", file=sys.stderr, flush=True)
        status = 1
    sys.stdout.flush()
    sys.exit(status)
