"""``flightsim run SCENARIO``: fly a scenario, write histories (CSV), summary (JSON) and plots (PNG).

The library functions here are also what the notebooks use: :func:`plant_setup` (the one place a
plant kind becomes a plant, its design model and coordinates), :func:`run_scenario` and
:func:`summarize`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.recoverability import analyze_pattern

from ..closed_loop import IdentityCoordinates, simulate_closed_loop
from ..linear_plant import load_linear_plant
from ..scenario import build_controller, build_failures, load_scenario

PLANT_KINDS = ("nonlinear", "linear", "paper-linear")


@dataclass(frozen=True, eq=False)
class PlantSetup:
    """What the runner needs to fly one plant kind.

    Attributes
    ----------
    plant : object with ``derivatives(t, x, u)``
    model : object with A, B and state/input names and units: the design model of the controller
    coordinates : object with ``state_to_paper``, ``input_from_paper``, ``input_to_paper``
    x0_plant : ndarray
        Initial plant state (the trim state, or zeros for a perturbation plant).
    input_limiter : callable or None
        Position limits ``(t, u_plant) -> u_plant`` applied after failures.
    """

    plant: object
    model: object
    coordinates: object
    x0_plant: np.ndarray
    input_limiter: object = None


def plant_setup(scenario, plant_kind: str) -> PlantSetup:
    """Build the plant, design model and coordinates for ``plant_kind`` (one of :data:`PLANT_KINDS`).

    Raises
    ------
    ValueError
        For an unknown kind, or a kind not available yet (``nonlinear`` and ``linear`` need the trim and
        linearization of the nonlinear aircraft).
    """
    if plant_kind == "paper-linear":
        plant = load_linear_plant(scenario.linear_plant)
        return PlantSetup(plant=plant, model=plant, coordinates=IdentityCoordinates(),
                          x0_plant=np.zeros(plant.n_states))
    if plant_kind in ("nonlinear", "linear"):
        raise ValueError(f"--plant {plant_kind} is not available yet (needs trim and linearization of "
                         f"{scenario.aircraft}); use --plant paper-linear")
    raise ValueError(f"--plant {plant_kind!r}: expected one of {list(PLANT_KINDS)}")


def run_scenario(scenario, *, plant_kind: str = "paper-linear", controller_type: str | None = None,
                 duration_s: float | None = None):
    """Fly a scenario (name, path or :class:`~flightsim.scenario.Scenario`); returns the SimResult."""
    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    setup = plant_setup(sc, plant_kind)
    controller = build_controller(sc, setup.model, controller_type=controller_type)
    plant_inputs = getattr(setup.plant, "input_names", setup.model.input_names)
    failures = build_failures(sc, coordinates=setup.coordinates, plant_input_names=plant_inputs,
                              model_input_names=setup.model.input_names)
    duration = sc.duration_s if duration_s is None else float(duration_s)
    if not np.isfinite(duration) or duration <= 0:
        raise ValueError(f"--duration {duration_s!r}: expected a positive number of seconds")
    return simulate_closed_loop(setup.plant, controller, t_final_s=duration, model=setup.model,
                                coordinates=setup.coordinates, failures=failures, x0_plant=setup.x0_plant,
                                input_limiter=setup.input_limiter, sample_dt_s=sc.sample_dt_s, **sc.solver,
                                meta={"scenario": sc.name, "plant_kind": plant_kind,
                                      "controller_type": controller_type or sc.controller.type,
                                      "design_B": np.asarray(setup.model.B)})


def summarize(result) -> dict:
    """JSON-ready summary: final and maximum tracking error (design-model units), final states, failures."""
    meta = result.meta
    names, units = meta["model_state_names"], meta["model_state_units"]
    x_final = {n: result.final(n) for n in names}
    xd_final = {n: result.final(f"{n}_d") for n in names}
    t_fail = min((f["t_s"] for f in meta["failure_descriptions"]), default=0.0)
    after = result.t_s >= t_fail
    e = np.asarray(result["error_norm"])
    summary = {
        "scenario": meta.get("scenario"), "plant": meta.get("plant_kind"), "controller": meta.get("controller_type"),
        "duration_s": float(result.t_s[-1]),
        "final_error_norm": float(e[-1]),
        "max_error_norm_after_failure": float(np.max(e[after])),
        "final_error": {n: x_final[n] - xd_final[n] for n in names},
        "x_final": x_final, "x_desired_final": xd_final,
        "states": [{"name": n, "unit": u} for n, u in zip(names, units)],
        "failures": meta["failure_descriptions"],
        "failure_pattern": meta["failure_pattern"],
        "wall_time_s": meta["wall_time_s"],
    }
    if "design_B" in meta and meta["failure_pattern"]:
        a = analyze_pattern(meta["design_B"], meta["failure_pattern"], state_names=names,
                            input_names=meta["model_input_names"])
        summary["recoverable"] = a.recoverable
        summary["unmatched_state_channels"] = a.unmatched
    return summary


def register(sub) -> None:
    p = sub.add_parser("run", help="fly a scenario; write CSV histories, JSON summary and PNG plots")
    p.add_argument("scenario", nargs="?", default="paper-case-1",
                   help="bundled scenario name (see 'flightsim scenarios') or TOML file (default: %(default)s)")
    p.add_argument("--plant", choices=PLANT_KINDS, default="nonlinear",
                   help="plant to fly (default: %(default)s)")
    p.add_argument("--controller", choices=("adaptive", "lq"), default=None,
                   help="override the scenario's controller ('lq' is the fixed comparison)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="override the duration [s]")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write history.csv (states, desired states, errors, inputs), estimates.csv (adaptive "
                        "parameter estimates), summary.json and PNG plots here")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    result = run_scenario(args.scenario, plant_kind=args.plant, controller_type=args.controller,
                          duration_s=args.duration)
    summary = summarize(result)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        from ..plotting import plot_controls, plot_error_norm, plot_states

        estimates = [n for n in result.names if n.startswith(("K_hat_", "kappa_hat_", "theta_hat_"))]
        result.to_csv(out / "history.csv", names=[n for n in result.names if n not in estimates])
        if estimates:
            result.to_csv(out / "estimates.csv", names=estimates)
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        plot_states(result, path=out / "states.png")
        plot_controls(result, path=out / "controls.png")
        plot_error_norm({summary["controller"]: result}, path=out / "error_norm.png")
        summary["files"] = sorted(str(p) for p in out.iterdir() if p.suffix in (".csv", ".json", ".png"))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{summary['scenario']} on {summary['plant']} with {summary['controller']} controller, "
              f"{summary['duration_s']:g} s ({summary['wall_time_s']:.2f} s wall)")
        described = [f"{f['kind']} {f['input']} at {f['t_s']:g} s" for f in summary["failures"]]
        print("  failures: " + (", ".join(described) or "none"))
        print(f"  final ||x - x_d|| = {summary['final_error_norm']:.4g}, max after failure "
              f"{summary['max_error_norm_after_failure']:.4g} (model units)")
        if args.out:
            print(f"  wrote {len(summary['files'])} files to {args.out}")
    return 0
