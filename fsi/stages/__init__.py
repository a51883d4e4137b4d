"""The stage registry, in the order of DESIGN.md §5.

Each stage lives in its own module ``fsi/stages/<name>.py`` defining ``STAGE``.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Iterator, Mapping

from .base import Stage, StageContext, StageResult

ORDER = ("geometry", "modes", "aero", "fsi", "trim", "derivatives", "stability", "sweep", "dynamics")


class _Registry(Mapping):
    """Stage name -> Stage, in ORDER, for the stage modules this version has.

    A stage module is imported when its Stage is first looked up, not when the registry is:
    the stages import the solvers (numba, scipy), and `fsi --help` needs none. `fsi check` looks the stages up
    to say which ones `fsi run` would run and to refuse what it would refuse, and so loads them (0.8 s against
    0.2 s for the case alone, measured on cases/bird-wing.toml).
    """

    def __init__(self) -> None:
        self._names = tuple(name for name in ORDER if importlib.util.find_spec(f"{__name__}.{name}") is not None)
        self._stages: dict[str, Stage] = {}

    def __getitem__(self, name: str) -> Stage:
        if name not in self._names:
            raise KeyError(name)
        if name not in self._stages:
            self._stages[name] = importlib.import_module(f"{__name__}.{name}").STAGE
        return self._stages[name]

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


REGISTRY: Mapping[str, Stage] = _Registry()

__all__ = ["ORDER", "REGISTRY", "Stage", "StageContext", "StageResult"]
