"""Aircraft described as data (TOML), each with a ``*.sources.md`` file naming the source of every number.

This folder is installed with flightsim as the package ``aircraft_data``; :func:`path` finds a bundled
file whether flightsim runs from a checkout or from an installed distribution.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def path(filename: str) -> Path:
    """Absolute path of a bundled data file, e.g. ``path("transport_747_fc9.toml")``."""
    return Path(str(resources.files(__name__).joinpath(filename)))


def bundled_aircraft() -> list[str]:
    """Names of the bundled aircraft (file stems of the ``*.toml`` files)."""
    root = resources.files(__name__)
    return sorted(p.name[: -len(".toml")] for p in root.iterdir() if p.name.endswith(".toml"))
