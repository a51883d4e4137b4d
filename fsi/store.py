"""The results store: atomic file writes and the per-case folder lock.

Every file is written to a temporary file in the same folder and renamed over
its final name (``os.replace`` is atomic on POSIX), so a run killed at any moment
leaves either the old file or the new one, never a torn file.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import io
import json
import math
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .errors import UserError


def _umask() -> int:
    """The process umask, read from /proc where Linux gives it (setting it, the only portable way to read it,
    would leave it 0 for a moment to every other thread)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _payload_bytes(value: Any) -> int:
    """The bytes of the arrays in a (nested) result, uncompressed: an upper bound of what a write needs."""
    if isinstance(value, dict):
        return sum(_payload_bytes(v) for v in value.values())
    if isinstance(value, (list, tuple)) and value and not isinstance(value[0], (int, float, str)):
        return sum(_payload_bytes(v) for v in value)
    if isinstance(value, str):
        return len(value)
    return int(np.asarray(value).nbytes)


def require_space(folder: str | Path, needed: float) -> None:
    """Refuse a write of ``needed`` bytes (plus 1 MB) into ``folder`` that the file system cannot hold, before it
    starts (UserError with the path and the figures): HDF5 does not survive a full disk (it crashes the process)."""
    folder = Path(folder)
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    free = shutil.disk_usage(folder).free
    if free < needed + 2**20:
        raise UserError(f"not enough free space in {folder}: the results need about {needed / 2**20:.3g} MB, "
                        f"{free / 2**20:.3g} MB are free")


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside `path`; on success rename it to `path`, with the permissions any file the
    user writes gets (0666 less the umask: mkstemp's own 0600 would hide results from the user's group)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as error:  # an unwritable folder
        raise UserError(f"cannot write {path}: {error.strerror or error}") from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, path)
    except OSError as error:  # a full disk (ENOSPC), a quota: the path and the reason, never a torn file
        raise UserError(f"cannot write {path}: {error.strerror or error}") from None
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write bytes atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | Path, text: str) -> None:
    """Write text (UTF-8) atomically."""
    write_bytes(path, text.encode("utf-8"))


def _json_key(key: Any) -> str:
    """A dict key as JSON writes it (True as 'true', None as 'null'), so that a record's digest (:func:`record_digest`)
    is that of its text read back, whichever way it was written."""
    return key if isinstance(key, str) else json.dumps(to_jsonable(key, allow_nonfinite=True))


def to_jsonable(value: Any, allow_nonfinite: bool = False) -> Any:
    """numpy scalars/arrays to plain Python; non-finite floats refused (they are a bug, not a result) unless
    ``allow_nonfinite`` (a job's record may hold NaN)."""
    if isinstance(value, dict):
        return {_json_key(k): to_jsonable(v, allow_nonfinite) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v, allow_nonfinite) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist(), allow_nonfinite)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not (allow_nonfinite or math.isfinite(v)):
            raise ValueError(f"non-finite number {v} in a result")
        return v
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path: str | Path, obj: Any) -> None:
    """Write JSON atomically (indented, keys in the given order)."""
    write_text(path, json.dumps(to_jsonable(obj), indent=2) + "\n")


def read_json(path: str | Path) -> Any:
    return json.loads(Path(path).read_text())


def write_npz(path: str | Path, **arrays: Any) -> None:
    """Write a compressed .npz atomically."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{k: np.asarray(v) for k, v in arrays.items()})
    write_bytes(path, buffer.getvalue())


def _write_h5_group(group, data: dict) -> None:
    for key, value in data.items():
        if isinstance(value, dict):
            _write_h5_group(group.create_group(str(key)), value)
        elif isinstance(value, str):
            group.attrs[str(key)] = value
        else:
            group.create_dataset(str(key), data=np.asarray(value), compression="gzip" if np.ndim(value) else None)


def write_h5(path: str | Path, data: dict, attrs: dict | None = None) -> None:
    """Write an HDF5 file atomically: arrays as datasets, dicts as groups, strings as attributes."""
    import h5py

    require_space(Path(path).parent, _payload_bytes(data))
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            _write_h5_group(f, data)
            for k, v in (attrs or {}).items():
                f.attrs[k] = v


def pyplot():
    """matplotlib.pyplot on the file-only Agg backend, imported when a stage first plots
    (not at start-up: the import takes about half a second)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure(figsize: tuple[float, float]):
    """A matplotlib Figure outside pyplot's registry of open figures: safe to draw while other threads of this
    process draw theirs (fsi batch flies the trim stages of several cases in threads of one process)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def save_figure(fig, path: str | Path, dpi: int = 120) -> None:
    """Save a matplotlib figure atomically and close it (a pyplot one; a :func:`figure` needs no closing)."""
    path = Path(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip(".") or "png", dpi=dpi, bbox_inches="tight")
    if fig.canvas.manager is not None:
        import matplotlib.pyplot as plt

        plt.close(fig)
    write_bytes(path, buffer.getvalue())


def write_vtu(
    path: str | Path,
    points: np.ndarray,
    cells: list[tuple[str, np.ndarray]],
    point_data: dict[str, np.ndarray] | None = None,
    cell_data: dict[str, list[np.ndarray]] | None = None,
) -> None:
    """Write a ParaView unstructured grid (.vtu, via meshio) atomically.

    cells: [(type, connectivity)], type one of meshio's ('line', 'quad', 'triangle', 'vertex').
    cell_data: {name: [array per cell block]}.
    """
    import meshio

    mesh = meshio.Mesh(
        np.asarray(points, dtype=float),
        [(kind, np.asarray(conn, dtype=np.int64)) for kind, conn in cells],
        point_data={k: np.asarray(v) for k, v in (point_data or {}).items()},
        cell_data={k: [np.asarray(a) for a in v] for k, v in (cell_data or {}).items()},
    )
    with atomic_path(Path(path)) as tmp:
        meshio.write(tmp, mesh, file_format="vtu")


def lattice_cells(vertices: np.ndarray, offset: int) -> np.ndarray:
    """Quad cells (4 vertex indices, counted from ``offset``) of a vertex lattice (rows, cols, 3), for write_vtu."""
    nc, ns = vertices.shape[0] - 1, vertices.shape[1] - 1
    index = np.arange((nc + 1) * (ns + 1)).reshape(nc + 1, ns + 1) + offset
    return np.stack([index[:-1, :-1], index[:-1, 1:], index[1:, 1:], index[1:, :-1]], axis=-1).reshape(-1, 4)


def write_wing_pair_vtu(path: str | Path, surfaces) -> None:
    """A ParaView file of the vehicle and its wake at one step: for every surface given by its right half
    (vertices (nc + 1, ns + 1, 3), pressure jump (nc, ns), wake points, wake ring strengths) — the wing, then the
    tail — that half and its mirror image, quad cells with the pressure jump on the surfaces and the ring
    strength in the wakes ("delta_p_or_gamma"), and "is_wing" (1 on the lifting surfaces)."""
    from cfd.geometry import mirror_left

    points, cells, data, kind = [], [], [], []
    offset = 0
    for left in (False, True):
        for vertices, delta_p, wake, gamma in surfaces:
            for grid, values, is_wing in ((vertices, delta_p, 1.0), (wake, gamma, 0.0)):
                if grid.shape[0] < 2:
                    continue
                p = mirror_left(grid) if left else grid
                v = values[:, ::-1] if left else values
                points.append(p.reshape(-1, 3))
                cells.append(lattice_cells(p, offset))
                offset += p.shape[0] * p.shape[1]
                data.append(v.reshape(-1))
                kind.append(np.full(v.size, is_wing))
    write_vtu(path, np.vstack(points), [("quad", np.vstack(cells))],
              cell_data={"delta_p_or_gamma": [np.concatenate(data)], "is_wing": [np.concatenate(kind)]})


def write_pvd(path: str | Path, entries: list[tuple[float, str]]) -> None:
    """Write a ParaView collection (.pvd) of time steps: [(time, relative .vtu name)]."""
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">', "  <Collection>"]
    lines += [f'    <DataSet timestep="{t:.9g}" part="0" file="{name}"/>' for t, name in entries]
    lines += ["  </Collection>", "</VTKFile>", ""]
    write_text(path, "\n".join(lines))


class FolderLocked(Exception):
    pass


RESULTS_MARKER = ".fsi-results"
"""The file that marks a case's results folder as made by fsi (the only folders it writes into)."""
STAGE_MARKER = ".fsi-stage"
"""The file that marks a stage's folder as made by fsi (the only folders it deletes)."""


def cannot_write(error: OSError) -> bool:
    """Whether an OSError says the folder cannot be written (permissions, a read-only file system)."""
    return error.errno in (errno.EACCES, errno.EPERM, errno.EROFS)


def text_or_none(path: Path) -> str | None:
    """A text file's content, or None when it cannot be read as text (absent, a folder, not UTF-8)."""
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError):
        return None


def result_files(folder: str | Path) -> dict[str, int]:
    """Sizes [bytes] of the files a stage wrote into ``folder`` (paths relative to it), but its marker and summary: the
    list its summary keeps, so that a result file deleted, truncated or replaced since makes the stage not up to date
    (fsi.stages.base.StageResult.load) instead of failing the stages that read it."""
    folder = Path(folder)
    return {p.relative_to(folder).as_posix(): p.stat().st_size for p in sorted(folder.rglob("*"))
            if p.is_file() and not p.is_symlink() and p.name not in (STAGE_MARKER, "summary.json")}


def result_digests(folder: str | Path, names) -> dict[str, str]:
    """SHA-256 of the bytes of each file ``names`` in ``folder`` but the ParaView series under vtk/ (which no stage
    reads, and which can be large: every command inspects every stage's files): the summary keeps them beside the
    sizes (:func:`result_files`), so that a file changed in place at its size is found too (a user's trial: one byte
    flipped in aero/history.h5 left the stage up to date and its data unreadable)."""
    return {name: file_digest(Path(folder) / name) for name in names if not name.startswith("vtk/")}


SELF_DIGEST = "record_digest"
"""The key under which a summary or a job record keeps the digest of the rest of itself (:func:`record_digest`)."""


def record_digest(record: dict) -> str:
    """SHA-256 (hex) of a JSON record but its own SELF_DIGEST (sorted keys, compact): a summary.json or a job record
    that keeps it and was edited since it was written no longer matches and is computed again (a user's trial set a
    summary's lift to 999 and a job's X one newton up: both were taken as results, Xu turning from -0.008 to
    +0.989). It guards against edits and damage, not against one who recomputes it."""
    body = {key: value for key, value in record.items() if key != SELF_DIGEST}
    text = json.dumps(to_jsonable(body, allow_nonfinite=True), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def self_digest_holds(record: Any) -> bool:
    """Whether a record read back is as written: its SELF_DIGEST matches it, or it has none (an earlier version's
    record, taken as it is: an accidental edit leaves the key in place; False for no object or a digest that is no
    text)."""
    if not isinstance(record, dict):
        return False
    if SELF_DIGEST not in record:
        return True
    if not isinstance(record[SELF_DIGEST], str):
        return False
    try:
        return record_digest(record) == record[SELF_DIGEST]
    except (TypeError, ValueError):
        return False


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def claim_results_folder(folder: str | Path) -> bool:
    """Make ``folder`` a results folder of fsi, or check that it is one: a new or empty folder (or one holding only
    the lock of a run starting beside this one) gets the marker;
    an existing folder without it holds someone else's files and is refused (UserError naming it), so that no
    case file (its [run] output_directory and [case] name) can make fsi overwrite or delete them. Returns whether
    this call made the folder a results folder (wrote its marker). A case's folder that is a symbolic link is refused
    (a hostile-file trial placed one pointing at an empty folder elsewhere, and fsi wrote there)."""
    folder = Path(folder)
    refuse_link(folder)
    try:
        if (folder / RESULTS_MARKER).is_file():
            return False
        ours = (".lock",)  # a run starting beside this one: its lock, and the marker it is writing
        if folder.exists() and (not folder.is_dir() or any(p.name not in ours and not p.name.startswith(
                f".{RESULTS_MARKER}.") for p in folder.iterdir())):
            raise UserError(f"{folder} exists and was not made by fsi (no {RESULTS_MARKER} in it): fsi writes only "
                            "into results folders of its own; choose another [run] output_directory / --out or [case] "
                            "name, or empty that folder")
        folder.mkdir(parents=True, exist_ok=True)
        write_text(folder / RESULTS_MARKER, "results folder of flapping-fsi: its stage folders are rewritten by fsi\n")
        return True
    except OSError as error:  # a file where a folder should be, no permission, a full disk
        raise UserError(f"cannot use the results folder {folder}: {error.strerror or error}") from None


def staging_folder(folder: str | Path) -> Path:
    """Where a stage is computed before its result replaces the one in ``folder``: a hidden sibling."""
    folder = Path(folder)
    return folder.with_name(f".{folder.name}.new")


def _retired_folder(folder: Path) -> Path:
    """Where :func:`install_stage_folder` moves the old result for the moment of the swap."""
    return folder.with_name(f".{folder.name}.old")


def refuse_link(path: str | Path) -> None:
    """A UserError naming ``path`` when it is a symbolic link: fsi follows no link inside its results folders, where a
    link would send its writes and deletions to the folder it points to (another case's results, a user's files)."""
    if Path(path).is_symlink():
        raise UserError(f"{path} is a symbolic link: fsi does not follow links inside its results folders (its writes "
                        "and deletions would land where the link points); remove the link")


def _refuse_foreign(folder: Path, verb: str) -> None:
    """A UserError naming ``folder`` unless fsi made it (STAGE_MARKER) and it is no link: it is not ``verb``."""
    refuse_link(folder)
    if not (folder / STAGE_MARKER).is_file():
        raise UserError(f"{folder} was not made by fsi (no {STAGE_MARKER} in it): it is not {verb}; move it away")


def _remove_stage_folder(folder: Path) -> None:
    """Delete a stage folder fsi made (STAGE_MARKER); anything else there is refused (UserError naming it). The summary
    goes first (a folder without it is not up to date) and the marker last, so that a run killed while it deletes
    leaves a folder that no run takes for a result and the next one still knows for its own."""
    refuse_link(folder)  # a link, dangling or not, is neither deleted through nor taken for a folder
    if folder.exists():
        _refuse_foreign(folder, "deleted")
        marker = folder / STAGE_MARKER
        (folder / "summary.json").unlink(missing_ok=True)
        for path in folder.iterdir():
            if path == marker:
                continue
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
        marker.unlink()
        folder.rmdir()


def fresh_stage_folder(folder: str | Path) -> Path:
    """Make the staging folder of a stage's ``folder`` for a new computation and return it (DESIGN.md §6: a run killed
    at any moment leaves the old result or the new one): the stage writes there, and :func:`install_stage_folder`
    puts it in place when it is done. The old result stays as it is until then; a staging folder a killed run left is
    deleted. Only folders fsi made (STAGE_MARKER) are deleted or replaced: anything else is refused (UserError)."""
    folder = Path(folder)
    if folder.exists():
        _refuse_foreign(folder, "replaced")
    staging = staging_folder(folder)
    _remove_stage_folder(staging)
    staging.mkdir(parents=True)
    write_stage_marker(staging)
    return staging


def write_stage_marker(folder: str | Path) -> None:
    """Mark ``folder`` as a stage folder fsi made (STAGE_MARKER): a stage's result taken as up to date (its summary's
    own digest holds, its files are as written) gets it back where it was deleted (a user's trial: such a result was
    taken, and its next recomputation refused the folder as not fsi's)."""
    write_text(Path(folder) / STAGE_MARKER,
               "stage folder of flapping-fsi: deleted and rewritten when the stage reruns\n")


FAILURE_RECORD = "failure.json"
"""In a stage folder without a summary: why the stage's last computation failed (``error``, the ``inputs_hash`` and
``version`` it ran with), beside what it wrote (a diverged coupling's iterations.csv): `fsi report` names the failure
instead of "not computed" (a user's trial)."""

KEPT_LIST = ".fsi-kept"
"""In a stage folder: the files moved into it that fsi did not write (:func:`install_stage_folder`), so that they are
known as the user's even where the folder has no summary (a failed stage's partial result)."""


def foreign_files(folder: str | Path) -> list[str]:
    """The files in a stage's ``folder`` that fsi did not write (paths relative to it): those its summary does not list
    as the stage's, or without a summary (a failed stage's partial result) those its KEPT_LIST names; [] for a folder
    without either (a staging folder, an earlier version's result: everything in it is the stage's)."""
    folder = Path(folder)
    summary = text_or_none(folder / "summary.json")
    try:
        listed = json.loads(summary).get("result_files") if summary else None
    except (ValueError, AttributeError):
        listed = None
    if isinstance(listed, dict):
        known = set(listed) | {STAGE_MARKER, "summary.json", KEPT_LIST}
        return [p.relative_to(folder).as_posix() for p in sorted(folder.rglob("*"))
                if p.is_file() and not p.is_symlink() and p.relative_to(folder).as_posix() not in known]
    try:
        kept = json.loads(text_or_none(folder / KEPT_LIST) or "[]")
    except ValueError:
        kept = []
    return [name for name in kept if isinstance(name, str) and (folder / name).is_file()
            and not (folder / name).is_symlink()] if isinstance(kept, list) else []


def _carry(names: list[str], old: Path, new: Path) -> list[str]:
    """Move the files ``names`` of ``old`` into ``new`` (a name the new result uses gets '.kept' and a count) and
    list them in its KEPT_LIST; returns where they went (relative paths)."""
    moved = []
    for name in names:
        target = new / name
        count = 0
        while target.exists():
            count += 1
            target = new / f"{name}.kept{'' if count == 1 else count}"
        target.parent.mkdir(parents=True, exist_ok=True)
        (old / name).rename(target)
        moved.append(target.relative_to(new).as_posix())
    if moved:
        write_text(new / KEPT_LIST, json.dumps(moved) + "\n")
    return moved


def install_stage_folder(staging: str | Path, folder: str | Path) -> list[str]:
    """Put a stage's computed folder ``staging`` (:func:`fresh_stage_folder`) in place of ``folder``: the old result
    is renamed aside, the new one renamed in, the old one deleted. Each rename is atomic; a run killed between the
    two leaves both, and :func:`recover_stage_folder` puts one back. Files in the old result that it did not write
    (:func:`foreign_files`: a user's notes) are moved into the new one first, never deleted (a trial found them
    deleted without a word); returns where they went."""
    staging, folder = Path(staging), Path(folder)
    retired = _retired_folder(folder)
    _remove_stage_folder(retired)
    kept = []
    if folder.exists():
        _refuse_foreign(folder, "replaced")
        kept = _carry(foreign_files(folder), folder, staging)
        folder.rename(retired)
    staging.rename(folder)
    _remove_stage_folder(retired)
    return kept


def discard_staging(staging: str | Path) -> None:
    """Delete a stage's staging folder (an interrupted computation's partial files; the old result stays)."""
    _remove_stage_folder(Path(staging))


def discard_stage_folders(staging: str | Path, folder: str | Path) -> None:
    """Delete a stage's staging folder and its old result (a stage that failed on a problem of the case leaves
    nothing), but an old result holding files it did not write (:func:`foreign_files`) is left as it is: it is not
    up to date with the case, and the user's files stay."""
    _remove_stage_folder(Path(staging))
    if not foreign_files(folder):
        _remove_stage_folder(Path(folder))


def recover_stage_folder(folder: str | Path) -> None:
    """After a run killed inside :func:`install_stage_folder`, between its renames: the new result in place when its
    summary was written (it is complete), else the old one back."""
    folder = Path(folder)
    refuse_link(folder)
    if folder.exists():
        return
    staging, retired = staging_folder(folder), _retired_folder(folder)
    refuse_link(staging)
    refuse_link(retired)
    if (staging / STAGE_MARKER).is_file() and (staging / "summary.json").is_file():
        staging.rename(folder)
        _remove_stage_folder(retired)
    elif (retired / STAGE_MARKER).is_file():
        retired.rename(folder)


@contextmanager
def folder_lock(folder: str | Path, wait: bool = True, name: str = ".lock") -> Iterator[None]:
    """Exclusive lock on a case's results folder (an flock on `.lock` inside it; ``name``: another lock file there,
    fsi batch's on its tables' folder).

    A second run on the same folder waits (wait=True) or raises FolderLocked.
    The lock dies with its process, so a killed run never leaves it stale.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    try:  # not through a link (it would create or lock the file it points to)
        handle = open(folder / name, "a+", opener=lambda path, flags: os.open(path, flags | os.O_NOFOLLOW, 0o666))
    except OSError:
        refuse_link(folder / name)
        raise
    with handle:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            raise FolderLocked(str(folder)) from None
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
