#!/usr/bin/env python3
"""Baseline timings for the native H-infinity synthesis: python-control / slycot on the SAME plant.

Reads a case file in the shared/hinf-cases format (default: the 17-state, 4x4 benchmark plant
exported by the Rust generator, controller/benches/bench_plant_17.json), builds the eq. 5-5
mixed-sensitivity plant exactly like controller::synthesis::mixsyn (state order
[xG, xW1, xW2, xW3]), and times, with one BLAS thread:

  1. control.hinfsyn(P, nmeas, ncon)        (SB10AD job=3 from gamma0 = 1e100: its defaults)
  2. a bisection over SB10AD job=4 to rtol 1e-3 plus the controller at 1.001 x best gamma
     (cold bracket like the Rust code: lo = D11 bound, hi = 1, x4 until feasible)
  3. the same bisection from a warm +-10% bracket
  4. one SB10AD job=4 call at a fixed gamma

Usage: python3 scripts/slycot_baseline.py [CASE.json] [--runs N]

Campaign mode (issue 18): python3 scripts/slycot_baseline.py --campaign PLANTS.json --out REFS.json
reads the plants exported by the Rust generator (controller::synthesis::campaign, written by
`cargo bench -p controller --bench synthesis_campaign -- --export PLANTS.json`) and stores, per
plant, SLICOT's optimum and the time of a slycot synthesis (see campaign_reference below).

Needs: pip install slycot control numpy
"""
import os

# Pin one BLAS/LAPACK thread before numpy loads: default threading made workers 4-35x slower.
for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ[var] = "1"

import argparse
import json
import platform
import statistics
import time

import numpy as np
import control
import slycot

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_CASE = os.path.join(HERE, "..", "controller", "benches", "bench_plant_17.json")


def tf_to_ss(num, den):
    """Controllable canonical realization, as controller::synthesis::Tf::to_ss."""
    num = np.trim_zeros(np.asarray(num, float), "f")
    den = np.trim_zeros(np.asarray(den, float), "f")
    k = len(den) - 1
    lead = den[0]
    alpha = [den[k - i] / lead for i in range(k)]
    beta = np.zeros(k + 1)
    for i, v in enumerate(num[::-1]):
        beta[i] = v / lead
    d = np.array([[beta[k]]])
    if k == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), d
    a = np.zeros((k, k))
    for i in range(k - 1):
        a[i, i + 1] = 1.0
    a[k - 1, :] = -np.array(alpha)
    b = np.zeros((k, 1))
    b[k - 1, 0] = 1.0
    c = np.array([[beta[j] - beta[k] * alpha[j] for j in range(k)]])
    return a, b, c, d


def blkdiag(*ms):
    r = sum(m.shape[0] for m in ms)
    c = sum(m.shape[1] for m in ms)
    out = np.zeros((r, c))
    i = j = 0
    for m in ms:
        out[i:i + m.shape[0], j:j + m.shape[1]] = m
        i += m.shape[0]
        j += m.shape[1]
    return out


def diag_weight(ws):
    parts = [tf_to_ss(w["num"], w["den"]) for w in ws]
    return tuple(blkdiag(*[p[i] for p in parts]) for i in range(4))


def mixsyn(case):
    g = case["G"]
    ag, bg, cg = (np.array(g[k], float) for k in ("A", "B", "C"))
    dg = np.array(g.get("D", np.zeros((cg.shape[0], bg.shape[1]))), float)
    ny, nu = cg.shape[0], bg.shape[1]
    a1, b1, c1, d1 = diag_weight(case["W1"])
    a2, b2, c2, d2 = diag_weight(case["W2"])
    a3, b3, c3, d3 = diag_weight(case["W3"])
    ng, n1, n2, n3 = ag.shape[0], a1.shape[0], a2.shape[0], a3.shape[0]
    n = ng + n1 + n2 + n3
    o1, o2, o3 = ng, ng + n1, ng + n1 + n2
    A = blkdiag(ag, a1, a2, a3)
    A[o1:o1 + n1, :ng] = -b1 @ cg
    A[o3:o3 + n3, :ng] = b3 @ cg
    B = np.zeros((n, ny + nu))
    B[:ng, ny:] = bg
    B[o1:o1 + n1, :ny] = b1
    B[o1:o1 + n1, ny:] = -b1 @ dg
    B[o2:o2 + n2, ny:] = b2
    B[o3:o3 + n3, ny:] = b3 @ dg
    q1, q2, q3 = d1.shape[0], d2.shape[0], d3.shape[0]
    p = q1 + q2 + q3 + ny
    C = np.zeros((p, n))
    D = np.zeros((p, ny + nu))
    C[:q1, :ng] = -d1 @ cg
    C[:q1, o1:o1 + n1] = c1
    D[:q1, :ny] = d1
    D[:q1, ny:] = -d1 @ dg
    C[q1:q1 + q2, o2:o2 + n2] = c2
    D[q1:q1 + q2, ny:] = d2
    r3 = q1 + q2
    C[r3:r3 + q3, :ng] = d3 @ cg
    C[r3:r3 + q3, o3:o3 + n3] = c3
    D[r3:r3 + q3, ny:] = d3 @ dg
    ry = q1 + q2 + q3
    C[ry:, :ng] = -cg
    D[ry:, :ny] = np.eye(ny)
    D[ry:, ny:] = -dg
    return A, B, C, D, ny, nu


def sb10ad4(P, gamma):
    A, B, C, D, nmeas, ncon = P
    n, m, np_ = A.shape[0], B.shape[1], C.shape[0]
    return slycot.sb10ad(n, m, np_, ncon, nmeas, gamma, A, B, C, D, job=4)


def feasible(P, gamma):
    try:
        sb10ad4(P, gamma)
        return True
    except Exception:  # slycot raises SlycotArithmeticError / ValueError on info != 0
        return False


def bisection(P, rtol=1e-3, backoff=1.001, warm=None):
    tests = 0
    # SB10AD exposes no D11 bound; 0 is a valid lower end (the Rust code starts at the bound,
    # 0.5 on the benchmark plant; both then need the same number of calls there).
    lo = 0.0
    if warm is None:
        hi = 1.0
        while True:
            tests += 1
            if feasible(P, hi):
                break
            lo, hi = hi, hi * 4
            if hi > 1e8:
                raise RuntimeError("infeasible")
    else:
        a, b = warm
        tests += 1
        if feasible(P, b):
            hi = b
            tests += 1
            if feasible(P, a):
                hi = a
            else:
                lo = a
        else:
            lo, hi = b, 4 * b
            while True:
                tests += 1
                if feasible(P, hi):
                    break
                lo, hi = hi, hi * 4
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        tests += 1
        if feasible(P, mid):
            hi = mid
        else:
            lo = mid
    out = sb10ad4(P, hi * backoff)
    return hi, tests + 1, out


def closed_loop_certified(P, gamma):
    """SB10AD job=4 at gamma AND its own closed loop stable with AB13DD norm <= gamma (1 + 1e-4).

    Returns (ok, reason). SB10AD's feasibility alone is not enough: on aircraft seed 193 it
    accepts gammas down to 1.06 while its controllers never achieve less than 2.51.
    """
    try:
        out = sb10ad4(P, gamma)
    except Exception as e:  # SlycotArithmeticError / ValueError on info != 0
        return False, "SB10AD: " + " ".join(str(e).split())
    ac, bc, cc, dc = out[5:9]
    ev = np.linalg.eigvals(ac)
    if not np.all(np.isfinite(ev)) or np.max(ev.real) >= 0.0:
        return False, "closed loop of the SB10AD controller is unstable"
    n2, m, p = ac.shape[0], bc.shape[1], cc.shape[0]
    try:
        norm, _ = slycot.ab13dd("C", "I", "N", "D", n2, m, p, ac, np.eye(n2), bc, cc, dc)
    except Exception as e:
        return False, "AB13DD: " + " ".join(str(e).split())
    if not norm <= gamma * (1.0 + 1e-4):
        return False, f"AB13DD norm {norm:.6g} above gamma"
    return True, ""


def bisect_predicate(pred, rtol, gamma_max=1e8):
    """Smallest gamma passing pred, cold bracket like the Rust code (hi = 1, x4 until it
    passes, then bisection to hi - lo <= rtol hi). Returns (hi, lo, calls, last_reason) or
    (None, gamma_max, calls, reason) when nothing up to gamma_max passes."""
    lo, hi, calls = 0.0, 1.0, 0
    reason = ""
    while True:
        calls += 1
        ok, why = pred(hi)
        if ok:
            break
        reason = why
        lo, hi = hi, hi * 4.0
        if hi > gamma_max:
            calls += 1
            ok, why = pred(gamma_max)
            if not ok:
                return None, gamma_max, calls, why
            hi = gamma_max
            break
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        calls += 1
        ok, _ = pred(mid)
        if ok:
            hi = mid
        else:
            lo = mid
    return hi, lo, calls, reason


def campaign_reference(P, runs):
    """One plant's reference: gamma_opt = smallest gamma (rtol 1e-5) at which SB10AD returns a
    controller whose closed loop is stable and achieves <= gamma (AB13DD); gamma_sb10ad = the
    same bisection over SB10AD's success alone; time_ms = median of `runs` cold syntheses as a
    user would run them (bisection over SB10AD job=4 to rtol 1e-3, then the controller at
    1.001 x the best gamma), or of the failing search for a rejected plant."""
    g_opt, g_lo, calls, reason = bisect_predicate(lambda g: closed_loop_certified(P, g), 1e-5)
    g_raw, _, _, reason_raw = bisect_predicate(lambda g: (feasible(P, g), ""), 1e-5)
    ts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        try:
            bisection(P)
        except Exception:
            pass
        ts.append((time.perf_counter() - t0) * 1e3)
    ref = {
        "solved": g_opt is not None,
        "gamma_opt": g_opt,
        "gamma_opt_lower": g_lo if g_opt is not None else None,
        "gamma_sb10ad": g_raw,
        "time_ms": statistics.median(ts),
    }
    if g_opt is None:
        ref["reason"] = reason
        ref.update(balanced_reference(P))
    return ref


def balanced_reference(P):
    """For a rejected plant: the same certified bisection on SLICOT's own balancing of the
    plant (TB01ID, a diagonal state similarity: same transfer function). A plant that SB10AD
    solves only after balancing was rejected for SB10AD's numerics, not for want of a
    controller."""
    A, B, C, D, nmeas, ncon = P
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    _, ab, bb, cb, _ = slycot.tb01id(n, m, p, 0.0, A.copy(), B.copy(), C.copy(), job="A")
    Pb = (ab, bb, cb, D, nmeas, ncon)
    g, _, _, why = bisect_predicate(lambda g: closed_loop_certified(Pb, g), 1e-5)
    out = {"gamma_opt_balanced": g}
    if g is None:
        out["reason_balanced"] = why
    return out


def update_rejected(args):
    """Recomputes the balanced reference of the rejected plants of an existing --out file."""
    with open(args.campaign) as f:
        plants = {p["index"]: p for p in json.load(f)["plants"]}
    with open(args.out) as f:
        out = json.load(f)
    for r in out["refs"]:
        if not r["solved"]:
            for k in ("gamma_opt_balanced", "reason_balanced"):
                r.pop(k, None)
            r.update(balanced_reference(mixsyn(plants[r["index"]]["case"])))
    with open(args.out, "w") as f:
        json.dump(out, f, indent=0, separators=(",", ":"))
        f.write("\n")
    print(f"updated the rejected plants of {args.out}")


def run_campaign(args):
    with open(args.campaign) as f:
        doc = json.load(f)
    plants = doc["plants"]
    if args.limit:
        plants = plants[: args.limit]
    out = {
        "generator": doc["generator"],
        "seed": doc["seed"],
        "count": len(plants),
        "reference": "SLICOT SB10AD (job=4) + AB13DD via slycot "
        f"{slycot.__version__}, python-control {control.__version__}, numpy {np.__version__}; "
        "gamma_opt: smallest gamma (bisection, rtol 1e-5) whose SB10AD controller gives a stable "
        "closed loop with AB13DD norm <= gamma (1 + 1e-4); gamma_sb10ad: the same bisection over "
        "SB10AD success alone; time_ms: median of cold rtol-1e-3 bisections + controller; "
        "gamma_opt_balanced (rejected plants): gamma_opt of the TB01ID-balanced plant",
        "machine": f"nproc {os.cpu_count()}, {cpu_model()}",
        "refs": [],
    }
    t_start = time.perf_counter()
    for k, pl in enumerate(plants):
        P = mixsyn(pl["case"])
        ref = campaign_reference(P, args.runs)
        ref = {"index": pl["index"], "class": pl["class"], "nstates": int(P[0].shape[0]), **ref}
        out["refs"].append(ref)
        if (k + 1) % 50 == 0 or k + 1 == len(plants):
            solved = sum(r["solved"] for r in out["refs"])
            print(f"{k + 1}/{len(plants)} plants, {solved} solved, "
                  f"{time.perf_counter() - t_start:.0f} s", flush=True)
    with open(args.out, "w") as f:
        json.dump(out, f, indent=0, separators=(",", ":"))
        f.write("\n")
    print(f"wrote {args.out}")


def median_ms(fn, runs):
    fn()  # warm-up
    ts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(ts), min(ts)


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case", nargs="?", default=DEFAULT_CASE)
    ap.add_argument("--runs", type=int, default=None,
                    help="timing runs (default 21; 3 per plant in --campaign mode)")
    ap.add_argument("--campaign", help="plants JSON exported by the Rust campaign generator")
    ap.add_argument("--out", help="references JSON to write (--campaign mode)")
    ap.add_argument("--limit", type=int, default=0, help="only the first N campaign plants")
    ap.add_argument("--update-rejected", action="store_true",
                    help="only recompute the balanced reference of the rejected plants in --out")
    args = ap.parse_args()
    if args.campaign:
        if not args.out:
            ap.error("--campaign needs --out")
        args.runs = args.runs or 3
        if args.update_rejected:
            update_rejected(args)
        else:
            run_campaign(args)
        return
    args.runs = args.runs or 21
    with open(args.case) as f:
        case = json.load(f)
    P = mixsyn(case)
    A, B, C, D, nmeas, ncon = P
    print(f"case {case.get('name', args.case)}: {A.shape[0]} states, {nmeas} meas, {ncon} controls")
    print(f"machine: nproc {os.cpu_count()}, {cpu_model()}; slycot {slycot.__version__}, "
          f"control {control.__version__}, numpy {np.__version__}")
    print("BLAS threads pinned to 1 (OPENBLAS/OMP/MKL/BLIS_NUM_THREADS=1)")

    Pss = control.ss(A, B, C, D)
    K, CL, gam_hinfsyn, rcond = control.hinfsyn(Pss, nmeas, ncon)
    cl_poles = np.linalg.eigvals(CL.A)
    print(f"control.hinfsyn: gamma {gam_hinfsyn:.6f}, closed loop stable {bool(np.all(cl_poles.real < 0))}")

    g_bis, tests, _ = bisection(P)
    print(f"SB10AD job=4 bisection: best feasible gamma {g_bis:.6f} after {tests} calls")
    g_warm, tests_w, _ = bisection(P, warm=(0.9 * g_bis, 1.1 * g_bis))
    print(f"  warm +-10% bracket: gamma {g_warm:.6f} after {tests_w} calls")
    expected = case.get("expected", {}).get("gamma_opt_full")
    if expected:
        print(f"expected gamma_opt (Rust, rtol 1e-6): {expected:.6f}")

    rows = [
        ("control.hinfsyn (job=3, gamma0=1e100)", lambda: control.hinfsyn(Pss, nmeas, ncon)),
        ("bisection over SB10AD job=4, rtol 1e-3, cold", lambda: bisection(P)),
        ("bisection over SB10AD job=4, rtol 1e-3, warm +-10%", lambda: bisection(P, warm=(0.9 * g_bis, 1.1 * g_bis))),
        ("one SB10AD job=4 at 1.001 x gamma", lambda: sb10ad4(P, 1.001 * g_bis)),
    ]
    print(f"\nmedian / min of {args.runs} runs (ms):")
    for name, fn in rows:
        med, mn = median_ms(fn, args.runs)
        print(f"  {name:55s} {med:9.3f} {mn:9.3f}")


if __name__ == "__main__":
    main()
