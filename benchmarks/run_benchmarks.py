"""Print flightsim's speed table: trim, linearize, plant right-hand side, the 200 s closed loop, JSBSim.

Run from the repository root::

    python benchmarks/run_benchmarks.py            # default: --plant nonlinear if available
    python benchmarks/run_benchmarks.py --plant paper-linear --repeats 7 --json

Every timing is repeated (``--repeats``) and reported as median and minimum wall time
(``time.perf_counter``) in this one process, so JSBSim and flightsim run on the same machine under the
same load. The headline is the ratio of our 200 s closed-loop ``paper-case-1`` run to JSBSim flying
200 s of the same aircraft (its twin generated from the same TOML data, :mod:`flightsim.jsbsim_model`)
at 120 Hz. JSBSim is timed twice: the raw ``fdm.run()`` loop (the C++ cost), and
:meth:`~flightsim.jsbsim_plant.JSBSimPlant.step`, which adds the Python input write and state
readout a closed-loop user of JSBSim needs each frame.

Accuracy: the closed-loop run at the scenario's solver settings is compared with a reference run of
the same scenario at ``rtol = 1e-12`` (atol 1e-14): relative difference of the final design-model
state, ||x - x_ref|| / ||x_ref||, and of the final controller state.

This is a measurement, not a test: it asserts nothing and its numbers depend on the machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing

from flightsim.experiment import run_scenario  # noqa: E402
from flightsim.jsbsim_plant import JSBSimPlant  # noqa: E402
from flightsim.linearize import linearize  # noqa: E402
from flightsim.plant import make_plant  # noqa: E402
from flightsim.scenario import load_scenario  # noqa: E402
from flightsim.trim import trim  # noqa: E402

JSBSIM_RATE_HZ = 120.0
DURATION_S = 200.0
REFERENCE_SOLVER = {"rtol": 1e-12, "atol": 1e-14}
"""Tight-tolerance reference run for the accuracy column."""


def machine_info() -> dict:
    """Platform, CPU model (from /proc/cpuinfo where it exists), core count and library versions."""
    import os

    import jsbsim
    import scipy

    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "cpu": cpu, "cores": os.cpu_count(),
            "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
            "jsbsim": getattr(jsbsim, "__version__", "?")}


def timed(fn, repeats: int) -> dict:
    """Median and minimum wall time [s] of ``fn()`` over ``repeats`` calls, and the last return value."""
    times, value = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(times), "min_s": min(times), "value": value}


def bench_trim_linearize(repeats: int) -> dict:
    """Trim at the aircraft's reference condition and linearize about it (plant built once)."""
    plant = make_plant("transport_747_fc9")
    t_trim = timed(lambda: trim(plant), repeats)
    point = t_trim["value"]
    t_lin = timed(lambda: linearize(plant, point), repeats)
    n_calls = 20000
    x, u = np.array(point.x), np.array(point.u)
    f = plant.derivatives

    def rhs_loop():
        for _ in range(n_calls):
            f(0.0, x, u)

    t_rhs = timed(rhs_loop, max(3, repeats // 2))
    return {"trim": t_trim, "linearize": t_lin, "trim_evaluations": point.n_evaluations,
            "rhs_us": {k: 1e6 * t_rhs[k] / n_calls for k in ("median_s", "min_s")}}


def bench_closed_loop(plant_kind: str, repeats: int, duration_s: float) -> dict:
    """The 200 s ``paper-case-1`` closed loop; wall time, RHS evaluations and accuracy."""
    sc = load_scenario("paper-case-1")

    def run(s=sc):
        return run_scenario(s, plant_kind=plant_kind, duration_s=duration_s)

    first = time.perf_counter()
    run()  # first call (imports, caches, any JIT) timed on its own
    first = time.perf_counter() - first
    t = timed(run, repeats)
    res = t["value"]
    ref = run_scenario(dataclasses.replace(sc, solver={**sc.solver, **REFERENCE_SOLVER}), plant_kind=plant_kind,
                       duration_s=duration_s)
    names = res.meta["model_state_names"]
    x = np.array([res.final(n) for n in names])
    x_ref = np.array([ref.final(n) for n in names])
    n_p = res.meta["n_plant_states"]
    c, c_ref = res.meta["final_y"][n_p:], ref.meta["final_y"][n_p:]
    nfev = res.meta["solver"]["nfev"]
    return {"plant_kind": plant_kind, "first_run_s": first, "run": t, "nfev": nfev,
            "us_per_eval": {k: 1e6 * t[k] / nfev for k in ("median_s", "min_s")},
            "solver": {k: v for k, v in res.meta["solver"].items() if k != "nfev"},
            "reference_nfev": ref.meta["solver"]["nfev"],
            "rel_diff_model_state": float(np.linalg.norm(x - x_ref) / np.linalg.norm(x_ref)),
            "rel_diff_controller_state": float(np.linalg.norm(c - c_ref) / np.linalg.norm(c_ref)),
            "final_error_norm": float(res["error_norm"][-1]), "reference_final_error_norm": float(ref["error_norm"][-1])}


def bench_jsbsim(repeats: int, duration_s: float) -> dict:
    """JSBSim flying the twin, trimmed, for ``duration_s`` at 120 Hz: raw fdm.run() loop and step() loop."""
    jp = JSBSimPlant(dt_s=1.0 / JSBSIM_RATE_HZ)
    tj = jp.trim(altitude_ft=40000.0, airspeed_ft_s=774.0)
    n = int(round(duration_s * JSBSIM_RATE_HZ))
    fdm = jp.fdm

    def raw():
        jp.reset(tj.x, tj.u)
        t0 = time.perf_counter()
        for _ in range(n):
            fdm.run()
        return time.perf_counter() - t0

    def stepped():
        jp.reset(tj.x, tj.u)
        t0 = time.perf_counter()
        for _ in range(n):
            jp.step(tj.u)
        return time.perf_counter() - t0

    # time only the loops (reset excluded); timed() supplies the repeats
    r_raw = [raw() for _ in range(repeats)]
    r_step = [stepped() for _ in range(repeats)]
    return {"frames": n, "raw_run": {"median_s": statistics.median(r_raw), "min_s": min(r_raw)},
            "step": {"median_s": statistics.median(r_step), "min_s": min(r_step)}}


def _plant_kind(requested: str) -> tuple[str, str]:
    """The requested plant kind, or paper-linear (with the reason) where the nonlinear one is not available yet."""
    if requested != "auto":
        return requested, ""
    try:
        run_scenario("paper-case-1", plant_kind="nonlinear", duration_s=0.1)
        return "nonlinear", ""
    except ValueError as exc:
        return "paper-linear", f"nonlinear plant not available ({exc})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", default="auto", choices=("auto", "nonlinear", "linear", "paper-linear"),
                    help="plant of the closed-loop run (auto: nonlinear when available, else paper-linear)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats of each timing (default %(default)s)")
    ap.add_argument("--duration", type=float, default=DURATION_S, help="flight time [s] (default %(default)s)")
    ap.add_argument("--json", action="store_true", help="print the results as JSON instead of a table")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    kind, why = _plant_kind(args.plant)
    out = {"machine": machine_info(), "note": why,
           "trim_linearize": bench_trim_linearize(args.repeats),
           "closed_loop": bench_closed_loop(kind, args.repeats, args.duration),
           "jsbsim": bench_jsbsim(args.repeats, args.duration)}
    cl, js = out["closed_loop"], out["jsbsim"]
    out["ratio_to_jsbsim_raw"] = cl["run"]["median_s"] / js["raw_run"]["median_s"]
    out["ratio_to_jsbsim_step"] = cl["run"]["median_s"] / js["step"]["median_s"]
    if args.json:
        for section in (out["trim_linearize"]["trim"], out["trim_linearize"]["linearize"], cl["run"]):
            section.pop("value", None)
        print(json.dumps(out, indent=2))
    else:
        print_table(out, args)
    return 0


def print_table(out: dict, args) -> None:
    m, tl, cl, js = out["machine"], out["trim_linearize"], out["closed_loop"], out["jsbsim"]
    ms = 1e3
    print(f"machine: {m['cpu']}, {m['cores']} cores, {m['platform']}")
    print(f"python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, jsbsim {m['jsbsim']}; "
          f"{args.repeats} repeats, median (min)")
    if out["note"]:
        print(f"note: {out['note']}")
    rows = [
        ("trim (40,000 ft, 774 ft/s)", f"{tl['trim']['median_s'] * ms:.2f} ms ({tl['trim']['min_s'] * ms:.2f})",
         f"{tl['trim_evaluations']} RHS evaluations; target < 50 ms"),
        ("linearize (central differences)", f"{tl['linearize']['median_s'] * ms:.2f} ms "
         f"({tl['linearize']['min_s'] * ms:.2f})", "36 RHS evaluations; target < 20 ms"),
        ("nonlinear plant RHS", f"{tl['rhs_us']['median_s']:.2f} us ({tl['rhs_us']['min_s']:.2f})",
         "Plant.derivatives at the trim"),
        (f"closed loop paper-case-1, {args.duration:g} s, {cl['plant_kind']}",
         f"{cl['run']['median_s'] * ms:.1f} ms ({cl['run']['min_s'] * ms:.1f})",
         f"first run {cl['first_run_s'] * ms:.1f} ms; {cl['solver']['method']} rtol {cl['solver']['rtol']:g}"),
        ("  closed-loop RHS evaluations", f"{cl['nfev']}",
         f"{cl['us_per_eval']['median_s']:.1f} us per evaluation, all costs included"),
        ("  accuracy vs rtol 1e-12 reference", f"{cl['rel_diff_model_state']:.2e}",
         f"final model state, relative; controller state {cl['rel_diff_controller_state']:.2e}; target < 1e-6"),
        (f"JSBSim {args.duration:g} s at {JSBSIM_RATE_HZ:g} Hz, fdm.run()",
         f"{js['raw_run']['median_s'] * ms:.1f} ms ({js['raw_run']['min_s'] * ms:.1f})",
         f"{js['frames']} frames, C++ only"),
        ("  with step(): input write + state readout", f"{js['step']['median_s'] * ms:.1f} ms "
         f"({js['step']['min_s'] * ms:.1f})", "what a Python closed loop around JSBSim pays"),
        ("ratio closed loop / JSBSim fdm.run()", f"{out['ratio_to_jsbsim_raw']:.2f}x", "headline; target <= 1.0x"),
        ("ratio closed loop / JSBSim step()", f"{out['ratio_to_jsbsim_step']:.2f}x", ""),
    ]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"{'quantity':<{w0}}  {'value':>{w1}}  notes")
    print("-" * (w0 + w1 + 40))
    for a, b, c in rows:
        print(f"{a:<{w0}}  {b:>{w1}}  {c}")


if __name__ == "__main__":
    sys.exit(main())
