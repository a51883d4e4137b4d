"""Case files: TOML read with tomllib, validated into typed pydantic models.

``load_case(path)`` returns a :class:`Case` or raises :class:`fsi.errors.CaseError`
listing every problem at once (file, key path, what is expected), before any
computation. The sections follow DESIGN.md §4.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import re
import tomllib
from pathlib import Path
from typing import Any, Optional, get_args, get_origin

import tomli_w
from pydantic import Field, PrivateAttr, ValidationError, model_validator

from ..errors import CaseError
from .aero import Aero, Drag
from .base import Section
from .batch import Batch
from .dynamics import Dynamics
from .general import CaseInfo, Flight, Run, Vehicle
from .stability import Derivatives, Stability, Trim
from .structure import Coupling, Structure
from .tail import Tail
from .wing import Kinematics, Wing

__all__ = ["Case", "load_case", "parse_case", "case_to_toml", "sections_hash", "format_validation_error"]


class Case(Section):
    """One vehicle and one analysis: the whole case file."""

    case: CaseInfo = Field(..., description="what this case is")
    flight: Flight = Field(..., description="flight condition")
    vehicle: Vehicle = Field(..., description="mass properties")
    wing: Wing = Field(..., description="planform and lattice")
    kinematics: Kinematics = Field(..., description="prescribed wing motion")
    tail: Optional[Tail] = Field(None, description="horizontal tail, a second lifting surface")
    aero: Aero = Field(default_factory=Aero, description="unsteady vortex-lattice run")
    drag: Drag = Field(default_factory=Drag, description="parasite-drag model")
    structure: Structure = Field(default_factory=Structure, description="wing structure")
    coupling: Coupling = Field(default_factory=Coupling, description="fluid-structure coupling")
    trim: Optional[Trim] = Field(None, description="trim search (stage trim)")
    derivatives: Optional[Derivatives] = Field(None, description="stability derivatives (stage derivatives)")
    stability: Optional[Stability] = Field(None, description="eigen-analysis and CG sweep (stages stability, sweep)")
    dynamics: Optional[Dynamics] = Field(None, description="multi-body simulation (stage dynamics)")
    run: Run = Field(default_factory=Run, description="where and how the work runs")
    batch: Optional[Batch] = Field(None, description="a sweep of this case over key paths (fsi batch)")

    _source: Optional[Path] = PrivateAttr(None)

    @model_validator(mode="before")
    @classmethod
    def _tunable_tail_default(cls, data):
        """[trim] tail is false by default in a case with a [tail] section: the tail surface's moment is in the runs
        (and its incidence may trim it), so a tunable moment on top would hide it; true without one."""
        if isinstance(data, dict) and isinstance(data.get("tail"), dict) and isinstance(data.get("trim"), dict) \
                and "tail" not in data["trim"]:
            return {**data, "trim": {**data["trim"], "tail": False}}
        return data

    @model_validator(mode="after")
    def _hover_wake(self):
        # a prescribed wake moves with the flight speed alone: in hover its rows stay on the trailing edge, and a run
        # gave "periodic" loads of no meaning without a word (a user's trial, told so by a divergence message)
        if self.flight.velocity == 0.0 and self.aero.wake == "prescribed":
            raise ValueError("aero.wake: a prescribed wake is carried by the flight speed alone, and in hover "
                             "(flight.velocity = 0) it would stay on the trailing edge; hover needs wake = 'free'")
        return self

    @model_validator(mode="after")
    def _weight_from_lift(self):
        # m = L / g: a trial's case without gravity passed fsi check, flew the trim's runs and ended in a division by
        # zero and an infinite mass
        t = self.trim
        if t is not None and not t.given and t.mass == "from-lift" and self.flight.gravity == 0.0:
            raise ValueError("trim.mass: 'from-lift' takes the weight from the mean lift, m = L / g, and "
                             "flight.gravity is 0: give [trim] mass = 'given' with [vehicle] mass, or a gravity")
        return self

    @model_validator(mode="after")
    def _one_tail(self):
        if self.trim is not None and "tail_incidence" in self.trim.unknowns and self.tail is None:
            raise ValueError("trim.unknowns: 'tail_incidence' needs a [tail] section")
        if self.tail is not None and self.trim is not None and self.trim.tail and not self.trim.given:
            raise ValueError("trim.tail: the case has a [tail], whose moment the runs compute: a tunable tail moment "
                             "on top of it would hide it; set [trim] tail = false")
        return self

    @property
    def source(self) -> Optional[Path]:
        """The case file this case was read from (None when built in code)."""
        return self._source

    def resolve_path(self, relative: str) -> Path:
        """A path named in the case file, relative to the case file's folder."""
        p = Path(relative).expanduser()
        if p.is_absolute() or self._source is None:
            return p
        return (self._source.parent / p).resolve()


def _key_path(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


_EXPECTED = {
    "extra_forbidden": "unknown key (not part of this section; check the spelling)",
    "missing": "missing required value",
}


def _section_keys(loc: tuple[Any, ...]) -> list[str]:
    """The keys the section holding the key at ``loc`` takes (its model's fields), following the case's models
    through optional sections and lists of tables; [] where the path leaves them."""
    model = Case
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return []
        model = _section_model(field.annotation)
        if model is None:
            return []
    return list(model.model_fields)


def _section_model(annotation) -> type | None:
    """The Section model inside a field's annotation (Optional[X], list[X], X), or None."""
    if isinstance(annotation, type) and issubclass(annotation, Section):
        return annotation
    for argument in get_args(annotation):
        found = _section_model(argument)
        if found is not None:
            return found
    return None


def _sections_with_key(name: str, model=None, path: str = "", table: bool = False) -> list[str]:
    """The sections whose model takes the key ``name``, as a case file heads them ('[kinematics]',
    '[stability.cg_sweep]', '[[structure.rods]]' for a list of tables)."""
    model = Case if model is None else model
    found = [f"[[{path}]]" if table else f"[{path}]"] if path and name in model.model_fields else []
    for key, field in model.model_fields.items():
        inner = _section_model(field.annotation)
        if inner is not None:
            listed = any(get_origin(a) is list for a in (field.annotation, *get_args(field.annotation)))
            found += _sections_with_key(name, inner, f"{path}.{key}" if path else key, listed)
    return found


SHOWN_CHARACTERS = 120
"""The most characters of a refused value a message repeats."""


def _shown(value: Any) -> str:
    """``repr(value)``, cut to SHOWN_CHARACTERS with the length named (a refused 10-million-character description was
    repeated whole on the terminal; a review)."""
    text = repr(value)
    if len(text) <= SHOWN_CHARACTERS:
        return text
    return f"{text[:SHOWN_CHARACTERS]}... ({len(text)} characters)"


_KEY_PREFIX = re.compile(r"([A-Za-z_]\w*(?:\.[A-Za-z_]\w*|\[\d+\])*): (.*)", re.DOTALL)


def _named_key(loc: tuple[Any, ...], message: str) -> tuple[tuple[Any, ...], str]:
    """A section's or the case's own check names the key it is about at the head of its message ("unknowns: ..."):
    that key's path then becomes the problem's (trim.unknowns), not the section's or "(top level)"."""
    match = _KEY_PREFIX.fullmatch(message)
    if match is None:
        return loc, message
    parts = tuple(int(p[1:-1]) if p.startswith("[") else p for p in re.findall(r"[A-Za-z_]\w*|\[\d+\]", match[1]))
    if parts[0] not in _section_keys(loc + parts[:1]):
        return loc, message
    return loc + parts, match[2]


def format_validation_error(error: ValidationError) -> list[str]:
    """One line per problem: key path, what is wrong and what is expected; an unknown key with the section's
    nearest key as a suggestion."""
    problems = []
    for e in error.errors(include_url=False):
        loc = tuple(p for p in e["loc"] if not (isinstance(p, str) and p.startswith("function-")))
        message = _EXPECTED.get(e["type"], e["msg"].removeprefix("Value error, "))
        if e["type"] == "value_error":
            loc, message = _named_key(loc, message)
        if e["type"] not in ("missing",):
            given = e.get("input")
            if e["type"] == "extra_forbidden" or not isinstance(given, dict):
                message += f" (got {_shown(given)})"
        if e["type"] == "extra_forbidden" and loc and isinstance(loc[-1], str):
            keys = _section_keys(loc)
            same = [k for k in keys if k.lower() == loc[-1].lower()]  # XU for Xu: no near match by difflib's ratio
            near = difflib.get_close_matches(loc[-1], keys, n=1, cutoff=0.6)
            head, dot, tail = loc[-1].partition(".")
            # a key of one other section, by its exact name (a trial put [kinematics] pitch_axis_chord_fraction under
            # [wing]); one that several sections take (a mass, a name) means something else in each
            elsewhere = _sections_with_key(loc[-1])
            if same:
                message += f"; did you mean {same[0]!r}?"
            elif len(elsewhere) == 1:
                message += f"; it is a key of {elsewhere[0]}: write it there"
            elif near:
                message += f"; did you mean {near[0]!r}?"
            elif len(loc) == 1 and dot and head in keys:  # a quoted "flight.velocity" = 3 at the top level
                message += (f"; a quoted key is one name: write {tail} = ... under [{head}], or {head}.{tail} = ... "
                            "without the quotes")
        problems.append(f"{_key_path(loc)}: {message}")
    return problems


def parse_case(data: dict, source: str | Path = "<case>") -> Case:
    """Validate a case given as a dict (the parsed TOML)."""
    try:
        case = Case.model_validate(data)
    except ValidationError as error:
        raise CaseError(source, format_validation_error(error)) from None
    case._source = Path(source).resolve() if str(source) != "<case>" else None
    problems = _file_problems(case) + _rod_problems(case)
    if problems:
        raise CaseError(source, problems)
    return case


def _rod_problems(case: Case) -> list[str]:
    """Rod points outside the wing's span (wing frame: y from the root, 0 to [wing] semi_span): a rod beyond the tip
    carries no skin and no aerodynamic load, and the transfer would extrapolate the lattice's motion from it."""
    problems = []
    span = case.wing.semi_span
    for k, rod in enumerate(case.structure.rods):
        for j, point in enumerate(rod.points):
            y = float(point[1])
            if y < -1e-9 * span or y > span * (1.0 + 1e-9):
                problems.append(f"structure.rods[{k}].points[{j}]: y = {y:g} m lies outside the wing, whose span runs "
                                f"from the root (y = 0) to wing.semi_span = {span:g} m (wing frame)")
    return problems


def _file_problems(case: Case) -> list[str]:
    """Files the case names must exist (checked before any computation)."""
    problems = []
    named = [("wing.mesh_file", case.wing.mesh_file)]
    if case.dynamics is not None:
        named.append(("dynamics.load_table", case.dynamics.load_table))
    for key, value in named:
        if not value:
            continue
        try:
            path = case.resolve_path(value)
            found, regular = path.exists(), path.is_file()
        except (OSError, ValueError) as error:  # a name too long for the file system, say
            problems.append(f"{key}: not a usable path ({getattr(error, 'strerror', None) or error}): {value!r}")
            continue
        if not found:
            problems.append(f"{key}: file not found: {path}")
        elif not regular:
            problems.append(f"{key}: not a regular file: {path}")
        else:
            problems += _content_problems(case, key, path)
    return problems


def _content_problems(case: Case, key: str, path: Path) -> list[str]:
    """The named files' contents, checked as the stages will read them (before any computation)."""
    from ..errors import UserError

    if key == "dynamics.load_table":
        from ..tables import read_load_table

        try:
            read_load_table(case)
        except UserError as error:
            return [str(error)]
        return []
    from cfd.geometry import read_surface, surface_scale_problem

    try:  # wing.mesh_file: a triangulated surface with finite vertices
        mesh = read_surface(path)
    except ValueError as error:
        return [f"{key}: {path}: {error}"]
    except Exception as error:  # trimesh raises many kinds on files that are no meshes
        return [f"{key}: cannot read a triangulated surface (STL, OBJ, PLY) from {path} ({type(error).__name__})"]
    # the planform's size, as the lattice's extent (a trial's surface in mm passed fsi check and was refused by the run)
    problem = surface_scale_problem(mesh, math.hypot(case.wing.semi_span, case.wing.root_chord))
    return [f"{key}: {path}: {problem}"] if problem else []


CASE_MAX_BYTES = 16 * 2**20
"""The largest case file read [bytes] (the bundled ones take a few kB)."""


def load_case(path: str | Path) -> Case:
    """Read and validate a case file; CaseError on any problem."""
    path = Path(path)
    try:
        # a device or a pipe is no case file (`fsi check /dev/zero` read until memory ran out, a FIFO blocked)
        if path.is_dir():  # a trial gave fsi report a results folder
            copy = " (a results folder keeps its case's copy as case.toml)" if (path / "case.toml").is_file() else ""
            raise CaseError(path, [f"a folder, not a case file: give the case's .toml file{copy}"])
        if path.exists() and not path.is_file():
            raise CaseError(path, ["not a regular file"])
        if path.exists() and path.stat().st_size > CASE_MAX_BYTES:
            raise CaseError(path, [f"{path.stat().st_size / 2**20:.0f} MiB is no case file (at most "
                                   f"{CASE_MAX_BYTES // 2**20} MiB)"])
        text = path.read_bytes().decode("utf-8-sig")  # a byte-order mark as a text editor writes it
    except FileNotFoundError:
        raise CaseError(path, ["file not found"]) from None
    except (OSError, UnicodeDecodeError) as error:
        raise CaseError(path, [f"cannot read the file: {error}"]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise CaseError(path, [f"not valid TOML: {error}"]) from None
    except RecursionError:
        raise CaseError(path, ["nested too deeply (arrays or tables within each other beyond Python's limit)"]) from None
    try:
        return parse_case(data, path)
    except RecursionError:
        raise CaseError(path, ["nested too deeply to validate"]) from None


def case_dict(case: Case) -> dict:
    """The resolved case (defaults filled in) as plain data, without empty values."""
    return case.model_dump(mode="json", exclude_none=True)


FILE_KEYS = (("wing", "mesh_file"), ("dynamics", "load_table"))
"""The keys that name a data file relative to the case file's folder (Case.resolve_path)."""


def case_to_toml(case: Case) -> str:
    """The resolved case as TOML text, read the same from any folder: the data files it names are given by their
    absolute paths, so that the copy a results folder keeps (DIR/<case>/case.toml) names the files the run read, not
    files beside itself (found in a contract audit: `fsi check` of a results folder's case.toml failed on its load
    table). The stages' hashes take a data file by its content (sections_hash), so the copy runs as up to date."""
    data = case_dict(case)
    for section, key in FILE_KEYS:
        if isinstance(data.get(section), dict) and data[section].get(key):
            data[section][key] = str(case.resolve_path(data[section][key]))
    return tomli_w.dumps(data)


PATH_MAX = 4096
"""The longest path a file system opens (Linux's PATH_MAX): a case text longer than this names no file. (Below 1000
characters, before 2026-12-25: a mesh named by a path of 1010 characters was left out of the hash, and an edited mesh
taken as up to date; a hostile-file trial.)"""


def _content_digest(value: Any, case: Case) -> str | None:
    """SHA-256 (hex) of the file a case text names (relative to the case file), or None where it names none."""
    if not (isinstance(value, str) and value and len(value) <= PATH_MAX):  # a longer text names no file: not looked up
        return None
    try:
        path = case.resolve_path(value)
        return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None
    except (OSError, ValueError):
        return None


def _file_digests(value: Any, case: Case, out: dict) -> None:
    # Data files named by a section enter its hash by content, not by name only.
    if isinstance(value, dict):
        for v in value.values():
            _file_digests(v, case, out)
    elif isinstance(value, list):
        for v in value:
            _file_digests(v, case, out)
    elif (digest := _content_digest(value, case)) is not None:
        out[value] = digest


def _lookup(dump: dict, dotted: str) -> Any:
    value: Any = dump
    for part in dotted.split("."):
        value = value.get(part) if isinstance(value, dict) else None
    return value


LATER_KEYS = {"structure.damping_modes": [1, 2]}
"""Keys named by themselves in a stage's or a run's inputs that came after results were stored, with the value that
gives those results: at it they stay out of the hash (the stored results and job records stay the case's)."""

def _inert(dump: dict, name: str) -> bool:
    """Whether the key ``name`` of a case dump is at the value stored results were made with (LATER_KEYS), or
    changes nothing (the Rayleigh fit's modes without damping): it then stays out of the hash."""
    if name in LATER_KEYS and _lookup(dump, name) == LATER_KEYS[name]:
        return True
    return name == "structure.damping_modes" and not _lookup(dump, "structure.damping")


OUTPUT_KEYS = (("aero", "vtk"),)
"""Keys that choose what a stage writes beside its results, not the results: a hash of the stages and runs that
never write it (``outputs=False``) takes their defaults (``vtk = true`` re-flew every trim and derivative run: a
user's trial)."""


def sections_hash(case: Case, sections: tuple[str, ...] | list[str], extra: dict | None = None,
                  outputs: bool = True) -> str:
    """SHA-256 of exactly the named case sections (and the data files they name) plus `extra`.

    A name may be a section ("wing") or a key inside one ("structure.rods"). ``outputs=False``: the OUTPUT_KEYS at
    their defaults (the same hash as a case that leaves them so).
    """
    dump = case.model_dump(mode="json")
    if not outputs:
        for section, key in OUTPUT_KEYS:
            if isinstance(dump.get(section), dict) and key in dump[section]:
                dump[section][key] = type(getattr(case, section)).model_fields[key].default
    # a data file by its content alone: the case file's relative name and a results folder's case.toml's absolute one
    # (case_to_toml) are one input (a review: running the case.toml recomputed the stages that read the file)
    for section, key in FILE_KEYS:
        if isinstance(dump.get(section), dict) and (digest := _content_digest(dump[section].get(key), case)):
            dump[section][key] = "sha256:" + digest
    chosen = {name: _lookup(dump, name) for name in sorted(sections) if not _inert(dump, name)}
    files: dict[str, str] = {}
    _file_digests(chosen, case, files)
    payload = json.dumps({"sections": chosen, "files": files, "extra": extra or {}}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(payload.encode()).hexdigest()
