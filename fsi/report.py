"""`fsi report`: what has been computed for a case, its key figures and plots."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .pipeline import case_folder, default_stages, read_stages, resolve_order, stage_hash
from .stages import ORDER, REGISTRY, StageResult

_KEYS = {
    "geometry": ("panels", "wing_area", "span", "aspect_ratio", "mean_aerodynamic_chord", "nodes", "elements", "wing_mass",
                 "tail_area", "tail_volume"),
    "modes": ("frequencies_hz",),
    "aero": ("mean", "lift", "thrust", "periodic", "cycles"),
    "fsi": ("mean", "lift", "thrust", "coupling_iterations", "tip_deflection_amplitude", "energy_per_cycle"),
    "trim": ("velocity", "angle_of_attack_deg", "mass", "tail_moment", "tail_incidence_deg", "pitch_inertia",
             "residual", "residual_axes"),
    "derivatives": ("Xu", "Xw", "Zu", "Zw", "Mu", "Mw", "fit_r2", "periodic_tolerance"),
    "stability": ("eigenvalues", "stable"),
    "sweep": ("parameter", "unit", "critical"),
    "dynamics": ("final_state",),
}

UNITS = {
    "wing_area": "m^2", "span": "m", "mean_aerodynamic_chord": "m", "wing_mass": "kg (wing pair)", "tail_area": "m^2",
    "frequencies_hz": "Hz", "lift": "N", "thrust": "N", "tip_deflection_amplitude": "m", "velocity": "m/s",
    "angle_of_attack_deg": "deg", "mass": "kg", "tail_moment": "N m", "tail_incidence_deg": "deg",
    "pitch_inertia": "kg m^2", "Xu": "N s/m", "Xw": "N s/m", "Zu": "N s/m", "Zw": "N s/m", "Mu": "N s", "Mw": "N s",
    "eigenvalues": "1/s",
}
"""Units of the reported figures (SI, DESIGN.md section 3); keys not listed are dimensionless or counts."""
_MEMBER_UNITS = {"X": "N", "Y": "N", "Z": "N", "L": "N m", "M": "N m", "N": "N m"}  # means and residuals


def _fmt(value) -> str:
    """A figure as a reader writes it: numbers to 6 digits, yes/no, 'none', lists and mappings spelled out."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if value is None:
        return "none"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        return ", ".join(f"{k} = {_fmt(v)}{' ' + _MEMBER_UNITS[k] if k in _MEMBER_UNITS and _is_number(v) else ''}"
                         for k, v in value.items())
    if isinstance(value, list):
        shown = ", ".join(_fmt(v) for v in value[:6])
        return f"[{shown}{', ...' if len(value) > 6 else ''}]"
    return str(value)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass
class CaseResults:
    """What is stored for a case: its folder, each computed stage's result (in ORDER) and whether it is up to
    date with the case file (its inputs' hash matches and every stage it needs is up to date: a result computed
    from a stale one is stale too); ``missing``: the stages `fsi run` runs for the case that have no result;
    ``not_run``: stages that apply but are not among those (``[run] stages``) and have no result."""

    case: object
    folder: Path
    results: dict[str, StageResult] = field(default_factory=dict)
    fresh: dict[str, bool] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)
    not_run: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    """Stages without a result whose last computation failed: why (fsi.store.FAILURE_RECORD), with "(with earlier
    inputs)" where the case changed since."""


def load_results(case, out: str | Path) -> CaseResults:
    """The stored results of the stages that apply to ``case`` under the results folder ``out``."""
    found = CaseResults(case, case_folder(case, out).resolve())
    planned = set(resolve_order(default_stages(case)))
    found.results, found.fresh, states = read_stages(case, found.folder)
    for name, state in states.items():
        if state["state"] in ("failed", "not computed"):
            (found.missing if name in planned else found.not_run).append(name)
        if state["state"] == "failed":
            found.failed[name] = state["error"] + ("" if state.get("inputs_hash") == _hash_now(name, case, found)
                                                   else " (with earlier inputs: the case or an upstream result changed "
                                                        "since)")
    return found


def _hash_now(name: str, case, found: CaseResults) -> str | None:
    """The inputs hash stage ``name`` has now, where every stage it needs is stored (None otherwise)."""
    stage = REGISTRY[name]
    inputs = {n: found.results[n] for n in stage.needs if n in found.results}
    return stage_hash(stage, case, inputs) if len(inputs) == len(stage.needs) else None


def report(case, out: str | Path) -> str:
    """A plain-text report: one block per stage (computed, stale or missing)."""
    return report_text(load_results(case, out))


def report_text(found: CaseResults) -> str:
    """The plain-text report of results already loaded (:func:`load_results`)."""
    lines = [f"case {found.case.case.name}: results in {found.folder}"]
    for name in ORDER:
        if name in found.failed:
            lines.append(f"\n{name}: FAILED in its last run: {found.failed[name]}")
        elif name in found.missing:
            lines.append(f"\n{name}: not computed")
        elif name in found.not_run:
            lines.append(f"\n{name}: not among the stages fsi run runs for this case ([run] stages)")
        if name not in found.results:
            continue
        result = found.results[name]
        state = "up to date" if found.fresh[name] else "STALE (inputs changed; rerun)"
        lines.append(f"\n{name}: {state} ({result.summary.get('wall_time_s', 0):.2f} s)")
        for key in _KEYS.get(name, ()):
            if key in result.summary:
                unit = f" {UNITS[key]}" if key in UNITS and result.summary[key] is not None else ""
                lines.append(f"  {key}: {_fmt(result.summary[key])}{unit}")
        for plot in sorted(result.dir.glob("*.png")):
            lines.append(f"  plot: {plot}")
    return "\n".join(lines)
