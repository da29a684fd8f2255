#!/usr/bin/env python3
"""The built-in `lqr-point` law as an external Python controller on the GHV bus.

The law comes from the runtime's own export of the design, `ghv design lqr` (JSON):

    u = u_trim - gain * (x[design_states] - x_ref[design_states]),
    each input clamped to its limits (NaN: mid-range),
    elevons = (aileron + elevator, -aileron + elevator)

where x is the 13-state vector named by `state_names`, read from the `Measurement` fields
of the same names, and x_ref the design trim moved to the inner-loop references
(`InnerLoopRef`) as the export's `target` says: phi and theta their references, u and w
the trim's scaled to the reference Mach's airspeed, v from the sideslip reference, the
altitude the measured one (the outer loops fly it). A design exported with
`track_references = false` regulates to x_trim and ignores the references.

Where the design comes from (first that applies):

    --design FILE       a saved `ghv design lqr` output
    --ghv PATH          run `PATH design lqr` (also --mach/--alt-ft/--weight-lb)
    $GHV_LQR_DESIGN     like --design
    $GHV_BIN            like --ghv

With a `ghv` binary it also trims and linearizes at the design point
(`ghv trim ... --json`, `ghv linearize --operating-point op.json --json`) and logs the
open-loop and closed-loop eigenvalues of the design model, A - B K on the design states,
refusing to fly (exit 1) if the closed loop is not stable.

Then `ghv_bus.peer.run_controller(step)` does the bus (bus-schema/README.md); with
`--native`, `ghv_bus.native.run_controller(step)` does (the runtime's controller node,
in Rust, calls `step` once a tick; `hold_m6_python_native.toml`). Needs the `ghv_bus`
package (`pip install ./bindings/python`, which brings `iceoryx2==0.10.0`); numpy only for
the eigenvalue log of the sanity check.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

try:
    from ghv_bus import messages
    from ghv_bus.peer import run_controller
except ImportError:  # run from a checkout without PYTHONPATH: use the repository's bindings
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bindings" / "python"))
    from ghv_bus import messages
    from ghv_bus.peer import run_controller


def fail(text):
    print(f"error: {text}", file=sys.stderr, flush=True)
    sys.exit(1)


def ghv_json(ghv, *args):
    """Run `ghv ARGS` and parse its stdout as JSON."""
    try:
        out = subprocess.run([ghv, *args], check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        detail = getattr(e, "stderr", "") or ""
        fail(f"`{ghv} {' '.join(args)}` failed: {e} {detail.strip()[:200]}")
    return json.loads(out)


class LqrLaw:
    """The exported design, as arrays, and the control law."""

    def __init__(self, design):
        if design.get("controller") != "lqr-point":
            fail(f"the design file is for {design.get('controller')!r}, not 'lqr-point'")
        self.state_names = design["state_names"]
        self.design_states = [int(i) for i in design["design_states"]]
        self.input_names = design["input_names"]
        self.gain = [[float(g) for g in row] for row in design["gain"]]
        self.x_trim = [float(v) for v in design["x_trim"]]
        self.u_trim = [float(v) for v in design["u_trim"]]
        limits = design["limits"]
        self.lo = [float(limits[n][0]) for n in self.input_names]
        self.hi = [float(limits[n][1]) for n in self.input_names]
        self.elevon = limits.get("elevon_deg")
        self.law = design.get("law", "")
        self.design = design
        self.track = bool(design.get("track_references", False))
        self.v_trim = float(design.get("v_trim_fps", 0.0))
        self._index = {n: k for k, n in enumerate(self.state_names[i] for i in self.design_states)}
        self._design_fields = [(self.state_names[i], float(self.x_trim[i]))
                               for i in self.design_states]
        self._gain_rows = self.gain
        self._u_trim = self.u_trim
        expected = (len(self.input_names), len(self.design_states))
        shape = (len(self.gain), len(self.gain[0]) if self.gain else 0)
        if shape != expected or any(len(row) != expected[1] for row in self.gain):
            fail(f"gain is {shape}, expected {expected}")
        missing = [n for n in self.state_names if not hasattr(messages.Measurement, n)]
        if missing:
            fail(f"states {missing} are not Measurement fields")
        if self.input_names != ["aileron_deg", "elevator_deg", "rudder_deg", "equivalence_ratio"]:
            fail(f"unexpected input order {self.input_names}")

    def target(self, m, r):
        """The state regulated to: the design trim, moved to the references (the same
        operations, in the same order, as the built-in law's `target_state`)."""
        t = [v for _, v in self._design_fields]
        if not (self.track and r is not None and r.mach_ref > 0 and math.isfinite(r.mach_ref)):
            return t
        v_ref = r.mach_ref * (m.vt_fps / m.mach)
        scale = v_ref / self.v_trim
        i = self._index
        t[i["alt_ft"]] = m.alt_ft
        t[i["u_fps"]] = self._design_fields[i["u_fps"]][1] * scale
        t[i["w_fps"]] = self._design_fields[i["w_fps"]][1] * scale
        t[i["v_fps"]] = v_ref * math.sin(r.beta_ref_rad)
        t[i["phi_rad"]] = r.phi_ref_rad
        t[i["theta_rad"]] = r.theta_ref_rad
        return t

    def step(self, measurement, reference):
        # Plain floats, each gain row summed left to right in design-state order: this
        # reproduces the built-in controller bit for bit (numpy's `gain @ dx` rounds
        # differently, ~1e-16 relative per step).
        target = self.target(measurement, reference)
        dx = [getattr(measurement, n) - t for (n, _), t in zip(self._design_fields, target)]
        u = []
        for row, trim in zip(self._gain_rows, self._u_trim):
            acc = 0.0
            for g, d in zip(row, dx):
                acc += g * d
            u.append(trim - acc)
        sat = 0
        bits = (messages.sat.AILERON, messages.sat.ELEVATOR, messages.sat.RUDDER,
                messages.sat.EQUIVALENCE_RATIO)
        for i in range(4):
            if math.isnan(u[i]):
                u[i] = 0.5 * (self.lo[i] + self.hi[i])
            elif u[i] < self.lo[i] or u[i] > self.hi[i]:
                u[i] = min(max(u[i], self.lo[i]), self.hi[i])
                sat |= bits[i]
        ail, ele, rud, er = u
        if self.elevon is not None:  # reported only: the law does not clamp the elevons
            lo, hi = self.elevon
            if not lo <= ail + ele <= hi:
                sat |= messages.sat.LEFT_ELEVON
            if not lo <= -ail + ele <= hi:
                sat |= messages.sat.RIGHT_ELEVON
        return ail, ele, rud, er, sat


def eigen_lines(title, values):
    """Log lines (short enough for the Log channel's 160 characters) of eigenvalues."""
    values = sorted(values, key=lambda z: (z.real, z.imag))
    text = [f"{z.real:.5g}{z.imag:+.5g}j" if abs(z.imag) > 0 else f"{z.real:.5g}" for z in values]
    lines = [f"INFO {title} (max real part {max(z.real for z in values):.6g}):"]
    for i in range(0, len(text), 5):
        lines.append("INFO   " + ", ".join(text[i:i + 5]))
    return lines


def sanity_check(ghv, law):
    """Open- and closed-loop eigenvalues of the design model at the design point (with
    numpy; without it, the closed-loop abscissa the export carries)."""
    exported = law.design.get("closed_loop_abscissa")
    try:
        import numpy as np
    except ImportError:
        if exported is None or not exported < 0:
            fail(f"the exported closed loop is not stable (max real part {exported})")
        print(f"INFO closed-loop abscissa {exported:.6g} (from the export; install numpy to "
              "recompute the eigenvalues here)", flush=True)
        return
    p = law.design["design_point"]
    op = ghv_json(ghv, "trim", "--mach", str(p["mach"]), "--alt-ft", str(p["alt_ft"]),
                  "--weight-lb", str(p["weight_lb"]), "--json")
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(op, f)
    try:
        lin = ghv_json(ghv, "linearize", "--operating-point", f.name, "--json")
    finally:
        os.unlink(f.name)
    if lin["state_names"] != law.state_names or lin["input_names"] != law.input_names:
        fail("`ghv linearize` and `ghv design lqr` name the states or inputs differently")
    ds = law.design_states
    a = np.array(lin["A"], dtype=float)[np.ix_(ds, ds)]
    b = np.array(lin["B"], dtype=float)[ds, :]
    open_loop = np.linalg.eigvals(a)
    closed_loop = np.linalg.eigvals(a - b @ np.array(law.gain))
    names = ", ".join(law.state_names[i] for i in ds)
    print(f"INFO design model: {len(ds)} states ({names})", flush=True)
    for line in eigen_lines("open-loop eigenvalues of A", open_loop):
        print(line, flush=True)
    for line in eigen_lines("closed-loop eigenvalues of A - B K", closed_loop):
        print(line, flush=True)
    abscissa = max(z.real for z in closed_loop)
    if exported is not None:
        print(f"INFO closed-loop abscissa {abscissa:.6g} (the export says {exported:.6g})",
              flush=True)
    if not abscissa < 0:
        fail(f"the closed loop A - B K is not stable (max real part {abscissa:.6g})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--design", help="a saved `ghv design lqr` JSON file")
    ap.add_argument("--ghv", help="the `ghv` binary: run `ghv design lqr` and the sanity check")
    ap.add_argument("--mach", type=float, default=6.0)
    ap.add_argument("--alt-ft", type=float, default=80000.0)
    ap.add_argument("--weight-lb", type=float, default=200000.0)
    ap.add_argument("--native", action="store_true",
                    help="fly through ghv_bus.native (the runtime's controller node hosts step)")
    args = ap.parse_args()
    design_file = args.design or (None if args.ghv else os.environ.get("GHV_LQR_DESIGN"))
    ghv = args.ghv or os.environ.get("GHV_BIN")
    if design_file:
        try:
            with open(design_file) as f:
                design = json.load(f)
        except (OSError, ValueError) as e:
            fail(f"cannot read the design {design_file}: {e}")
    elif ghv:
        design = ghv_json(ghv, "design", "lqr", "--mach", str(args.mach),
                          "--alt-ft", str(args.alt_ft), "--weight-lb", str(args.weight_lb))
    else:
        fail("no design: give --design FILE or --ghv PATH (or GHV_LQR_DESIGN / GHV_BIN)")
    law = LqrLaw(design)
    p = design["design_point"]
    print(f"INFO lqr-point at Mach {p['mach']}, {p['alt_ft']} ft, {p['weight_lb']} lb", flush=True)
    for i, part in enumerate(law.law.split("; ")):  # the Log channel cuts lines at 160
        print(f"INFO {'law: ' if i == 0 else '     '}{part[:150]}", flush=True)
    if ghv:
        sanity_check(ghv, law)
    else:
        print("WARN no ghv binary given: eigenvalue check skipped", flush=True)
    if args.native:
        try:
            from ghv_bus import native
        except ImportError:
            sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bindings" / "python"))
            from ghv_bus import native
        native.run_controller(law.step)
    run_controller(law.step)


if __name__ == "__main__":
    main()
