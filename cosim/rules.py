"""Rules of a run that no single FMU can check, because they span FMUs or need the communication
step. They come from the packages of the FMUs, so that the master names no model: a package
registers a :class:`RunRules` under the entry-point group ``cosim.run_rules`` (the snake's is
:mod:`snake_system.rules`, declared in pyproject.toml), or at run time with :func:`register`.

Before the first step, :func:`cosim.master.simulate` (so ``run`` and ``sweep``) asks each rules
object that :meth:`RunRules.applies` to the run's system:

* ``refuse(run)``: ValueError, naming the variable and its value, for what cannot finish;
* ``warnings(run)``: (category, text) for each bound of the method the run is past;
* ``meta(run)``: what the result's metadata says of the system's model;
* ``draws(result)`` and ``plot(result, path, title, **references)``: the figure of a result of
  the package's systems (what ``SimulationResult.plot`` writes); ``view(result, compare)``: its
  interactive page (what ``SimulationResult.viewer`` shows in a notebook);
* ``input_uses``: {FMU model identifier: its input-use rules (fmu_framework.table.InputUse)}, from
  which :func:`connection_warnings` warns where the run's values make an FMU read an input that
  the archive leaves unconnected (an FMU cannot see its connections).
"""
from __future__ import annotations

import functools
import os
from collections.abc import Mapping, Sequence
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, Protocol

from .notices import ConnectionWarning, SimulationWarning
from .run import Run
from .system import SystemInfo

#: the entry-point group the FMU packages register their rules under
GROUP = "cosim.run_rules"

#: a warning of a rule: its category and its text
Said = tuple[type[SimulationWarning], str]


class RunRules(Protocol):
    """What a package of FMUs tells the master about the systems its FMUs make up."""

    input_uses: Mapping[str, Sequence[Any]]

    def applies(self, system: SystemInfo) -> bool:
        """Whether the system holds this package's FMUs."""

    def refuse(self, run: Run) -> None:
        """Raise ValueError for a run that cannot finish."""

    def warnings(self, run: Run) -> list[Said]:
        """The bounds the run is past (none where it is within them)."""

    def meta(self, run: Run) -> dict:
        """What the result's metadata records of the system's model."""

    def draws(self, result: Any) -> bool:
        """Whether :meth:`plot` can draw the result (it has the columns the figure needs)."""

    def plot(self, result: Any, path: str | os.PathLike, title: str = "", **references: Any) -> Path:
        """Write the result's figure to ``path``."""

    def view(self, result: Any, compare: Any = None) -> Any:
        """The result's interactive page: an object with ``_repr_html_`` and ``save(path)``."""


_registered: list[RunRules] = []


def register(rules: RunRules) -> None:
    """Add ``rules`` to those of the installed packages (once)."""
    if rules not in _registered:
        _registered.append(rules)


@functools.cache
def installed() -> tuple[RunRules, ...]:
    """The rules the installed packages declare under :data:`GROUP`."""
    found = []
    for point in entry_points(group=GROUP):
        try:
            found.append(point.load())
        except Exception as e:
            raise ImportError(f"the run rules {point.name} = {point.value} (entry-point group "
                              f"{GROUP}) cannot be loaded: {e}") from e
    return tuple(found)


def rules_of(system: SystemInfo) -> list[RunRules]:
    """The rules that apply to ``system``, the installed ones first."""
    return [rules for rules in (*installed(), *_registered) if rules.applies(system)]


def refuse(run: Run) -> None:
    """ValueError, from the first rule that refuses the run."""
    for rules in rules_of(run.system):
        rules.refuse(run)


def warnings_of(run: Run) -> list[Said]:
    """Every rule's warnings of the run, then the unconnected inputs it reads."""
    said = [found for rules in rules_of(run.system) for found in rules.warnings(run)]
    return said + [(ConnectionWarning, text) for text in connection_warnings(run)]


def meta_of(run: Run) -> dict:
    """What the rules record of the run's models, for its metadata."""
    meta: dict = {}
    for rules in rules_of(run.system):
        meta |= rules.meta(run)
    return meta


def plotter_of(result: Any) -> RunRules:
    """The rules that draw ``result``; ValueError where no installed package draws it."""
    for rules in (*installed(), *_registered):
        if rules.draws(result):
            return rules
    raise ValueError(f"no installed package draws a result of the columns {list(result.dtype.names)[:4]}...: "
                     f"plot its columns with matplotlib")


def readable(run: Run) -> bool:
    """Whether the archive's FMUs can be read (else loading them says why, naming the FMU)."""
    try:
        return run.system.variables is not None
    except Exception:
        return False


def connection_warnings(run: Run) -> list[str]:
    """One text per input-use rule that holds under the run's values while the archive leaves
    some of its inputs unconnected (each rule names its inputs and what the FMU does then)."""
    if not readable(run):
        return []
    uses = {identifier: found for rules in (*installed(), *_registered)
            for identifier, found in rules.input_uses.items()}
    fed = {(end, connector) for _, _, end, connector in run.system.connections}
    said = []
    for comp, info in run.system.components.items():
        for rule in uses.get(Path(info.source).stem, ()):
            if not rule.applies(lambda name, default, comp=comp: run.value(f"{comp}.{name}", default)):
                continue
            loose = [name for name in run.system.variables.get(comp, {})
                     if name.partition("[")[0] in rule.inputs and (comp, name) not in fed]
            if loose:
                one = len(loose) == 1
                said.append(f"{comp}.{_listed(loose)} {'is' if one else 'are'} not connected, but "
                            f"{rule.condition} reads {'it' if one else 'them'}: {rule.otherwise}")
    return said


def _listed(names: list[str]) -> str:
    """The names by row, consecutive indices as a range: ``a[1..6], b[1..6]``."""
    rows: dict[str, list[str]] = {}
    for name in names:
        rows.setdefault(name.partition("[")[0], []).append(name)
    return ", ".join(_range(row, found) for row, found in rows.items())


def _range(row: str, names: list[str]) -> str:
    index = [int(n.partition("[")[2].rstrip("]")) for n in names if "[" in n]
    if len(index) < 2 or len(index) != len(names) or index != list(range(index[0], index[-1] + 1)):
        return ", ".join(names)
    return f"{row}[{index[0]}..{index[-1]}]"
