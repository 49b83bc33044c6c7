"""`run_study`: every run of a study through an executor, written as each one finishes.

The output folder holds

* ``study.json``: the study (`StudySpec.to_dict`), the executor, how many
  runs finished, ``"partial"`` while runs are missing (interrupted);
* ``runs.csv``: one row per run (`~pontryagin_cov.studies.worker.COLUMNS`:
  inputs, totals, counts, status, wall time), appended as each run finishes
  (so an interrupted study keeps every finished run), and rewritten in the
  study's order at the end;
* ``summary.csv``: one row per point and mode (`~pontryagin_cov.studies.summary`);
* ``study.png`` (and ``.pdf``/``.svg`` on request): the figure
  (`~pontryagin_cov.viz.study.plot_study`).

A folder that holds another study is refused; ``resume=True`` continues the
same study (its settings unchanged, the seed count may grow), skipping the
runs it finished; ``force=True`` replaces it.
"""

import concurrent.futures
import contextlib
import csv
import io
import json
import math
import os
import signal
import time

from scipy.optimize import OptimizeResult

from .._io import atomic_write_text, check_output_folder, jsonable
from .spec import StudySpec, run_inputs
from .summary import summarize, summary_columns
from .worker import COLUMNS, run_plan

__all__ = ["StudyResult", "run_study", "read_runs", "STUDY_FILES"]

#: The files of a study in its output folder (figures: ``study.<format>``).
STUDY_FILES = ("study.json", "runs.csv", "summary.csv")
_FIGURE = "study"

_INT = {"point", "seed", "n_obstacles", "n_slices", "n_solved", "n_failed", "n_infeasible",
        "plan_status"}
_STR = {"run", "mode", "status", "message", "worker"}


class StudyResult(OptimizeResult):
    """The result of `run_study`, an attribute dict.

    Attributes
    ----------
    spec : StudySpec
    runs : list of dict
        Every finished run's row, in the study's order.
    summary : list of dict
        One row per (mode, point) (`~pontryagin_cov.studies.summary.summarize`).
    counts : dict
        Runs by status: ``solved``, ``infeasible``, ``failed``, ``error``.
    executor : str
        Where the runs ran.
    skipped : int
        Runs found finished in the folder (``resume``).
    elapsed : float
        Wall time of this call, s.
    files : list of str
        The files written.
    """


def _format(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def _parse(name, text):
    if name in _STR:
        return text
    if name == "derived":
        return text == "true"
    if name in _INT:
        return int(text)
    return math.nan if text == "" else float(text)


def _csv_text(columns, rows, header=True):
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    if header:
        writer.writerow(columns)
    for row in rows:
        writer.writerow([_format(row[c]) for c in columns])
    return buf.getvalue()


def read_runs(path):
    """The rows of a runs CSV, typed; a row cut short (a killed process) is dropped.

    Parameters
    ----------
    path : str

    Returns
    -------
    list of dict
    """
    rows = []
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return rows
        if tuple(header) != COLUMNS:
            raise ValueError(f"`out`: {path!r} is not a runs table of this version "
                             f"(columns {header[:4]}...).")
        for cells in reader:
            if len(cells) != len(COLUMNS):
                continue
            try:
                rows.append({c: _parse(c, t) for c, t in zip(COLUMNS, cells)})
            except ValueError:
                continue
    return rows


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM held back (delivered after the block) while a file is written."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, sigs)


def _is_study_file(name):
    return name in STUDY_FILES or name.split(".")[0] == _FIGURE


def _prepare_out(spec, out, resume, force):
    """Check the folder; the finished rows to keep (``resume``), earlier files dropped (``force``)."""
    out = check_output_folder("out", out)
    if not os.path.isdir(out):
        return out, []
    existing = sorted(f for f in os.listdir(out) if _is_study_file(f))
    if not existing:
        return out, []
    if force:
        for f in existing:
            os.unlink(os.path.join(out, f))
        return out, []
    try:
        with open(os.path.join(out, "study.json"), encoding="utf-8") as fh:
            earlier = json.load(fh)["study"]
    except (OSError, ValueError, KeyError, TypeError):
        earlier = None
    if not resume or earlier is None:
        what = "holds a study" if earlier is not None else "holds study files"
        raise ValueError(f"`out` {out!r} already {what} ({', '.join(existing)}); "
                         "use --resume to continue it or --force to replace it.")
    mine = json.loads(json.dumps(jsonable(spec.identity())))
    theirs = {k: v for k, v in earlier.items() if k != "seeds"}
    if theirs != mine:
        diff = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
        raise ValueError(f"`out` {out!r} holds another study (it differs in {diff}); "
                         "use --force to replace it, or another folder.")
    path = os.path.join(out, "runs.csv")
    rows = read_runs(path) if os.path.exists(path) else []
    keys = {k.id for k in spec.runs()}
    return out, [r for r in rows if r["run"] in keys and r["status"] != "error"]


def _write_study_json(spec, out, executor, rows, total, partial=None):
    """study.json: the spec, the executor, the finished `rows` of `total` and their counts."""
    data = {"study": spec.to_dict(), "executor": executor, "finished": len(rows), "runs": total,
            "counts": _counts(rows)}
    if partial is not None:
        data["partial"] = partial
    atomic_write_text(os.path.join(out, "study.json"), json.dumps(jsonable(data), indent=2) + "\n")


def _counts(rows):
    return {s: sum(r["status"] == s for r in rows)
            for s in ("solved", "infeasible", "failed", "error")}


def _in_order(spec, rows):
    by_run = {r["run"]: r for r in rows}
    return [by_run[k.id] for k in spec.runs() if k.id in by_run]


def run_study(spec, out, *, workers=None, scheduler=None, client=None, executor=None,
              resume=False, force=False, progress=None, formats=("png",), figure=True):
    """Run every run of `spec` (a whole coverage plan each) and write the study into `out`.

    Parameters
    ----------
    spec : StudySpec
        The study (`~pontryagin_cov.studies.spec.study_spec`).
    out : str
        Output folder (created if missing); refused if it holds another study.
    workers : int, optional
        Local worker processes (default one per core; 1: serially, in this process).
    scheduler : str, optional
        Address of a Dask scheduler: the runs go to its cluster.
    client : distributed.Client, optional
        A Dask client: the runs go to its cluster.
    executor : concurrent.futures.Executor, optional
        Any executor instead (its workers should run
        `~pontryagin_cov.studies.worker.init_worker` first); not shut down here.
    resume : bool
        Continue the study already in `out`, skipping its finished runs.
    force : bool
        Replace whatever study `out` holds.
    progress : callable, optional
        ``progress(state)`` after each run; ``state`` has ``done``, ``total``,
        ``skipped``, ``elapsed``, ``left`` (estimated seconds), ``row`` and
        ``counts``.
    formats : sequence of str
        Figure formats (``'png'``, ``'pdf'``, ``'svg'``).
    figure : bool
        Draw the figure at the end.

    Returns
    -------
    StudyResult

    Raises
    ------
    KeyboardInterrupt
        Interrupted (SIGINT, or SIGTERM through the CLI): `out` keeps every
        finished run, ``summary.csv`` of them and a ``study.json`` marked
        ``"partial"``; no figure.
    """
    t0 = time.perf_counter()
    if not isinstance(spec, StudySpec):
        raise TypeError(f"`spec` must be a StudySpec (study_spec(...)), got {type(spec).__name__}.")
    formats = _check_formats(formats)
    out, kept = _prepare_out(spec, out, resume, force)
    todo = [k for k in spec.runs() if k.id not in {r["run"] for r in kept}]
    for key in todo:  # every field drawn: discs too large for the field refused before solving
        run_inputs(spec, key)
    if executor is None:
        executor, desc, slots, close = _make(workers, scheduler, client)
    else:
        desc, slots, close = type(executor).__name__, os.cpu_count() or 1, lambda cancel=False: None
    total, rows = len(kept) + len(todo), list(kept)
    os.makedirs(out, exist_ok=True)
    with _signals_held():
        atomic_write_text(os.path.join(out, "runs.csv"), _csv_text(COLUMNS, _in_order(spec, kept)))
        _write_study_json(spec, out, desc, rows, total, {"missing": len(todo)})
    try:
        # a few runs queued per worker keep it busy; a serial executor runs one at submit
        window = 1 if type(executor).__name__ == "SerialExecutor" else 2 * slots
        for row in _finished(executor, spec, todo, window):
            with _signals_held():
                with open(os.path.join(out, "runs.csv"), "a", encoding="utf-8") as fh:
                    fh.write(_csv_text(COLUMNS, [row], header=False))
                    fh.flush()
                    os.fsync(fh.fileno())
            rows.append(row)
            if progress is not None:
                progress(_state(rows, total, len(kept), t0, row))
    except BaseException as exc:
        close(cancel=True)
        if isinstance(exc, KeyboardInterrupt):
            with _signals_held():
                _write_tables(spec, out, rows)
                _write_study_json(spec, out, desc, rows, total,
                                  {"interrupted_by": type(exc).__name__,
                                   "missing": total - len(rows)})
        raise
    close()
    with _signals_held():
        files = _write_tables(spec, out, rows)
    if figure:
        from ..viz.study import plot_study

        files += plot_study(spec, summarize(spec, rows), os.path.join(out, _FIGURE), formats)
    with _signals_held():
        _write_study_json(spec, out, desc, rows, total)
    return StudyResult(spec=spec, runs=_in_order(spec, rows), summary=summarize(spec, rows),
                       counts=_counts(rows), executor=desc, skipped=len(kept),
                       elapsed=time.perf_counter() - t0, out=out,
                       files=[os.path.join(out, f) for f in STUDY_FILES] + files)


def _make(workers, scheduler, client):
    from .executors import make_executor

    return make_executor(workers, scheduler, client)


def _check_formats(formats):
    from ..viz.common import FORMATS

    if isinstance(formats, str):
        formats = (formats,)
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ValueError(f"`formats` must be names from {FORMATS}, got {formats!r}.")
    return tuple(formats)


def _finished(executor, spec, todo, window):
    """Each run's row as it finishes, at most `window` runs submitted at a time."""
    pending, queue = set(), list(reversed(todo))
    while queue or pending:
        while queue and len(pending) < window:
            pending.add(executor.submit(run_plan, spec, queue.pop()))
        done, pending = concurrent.futures.wait(pending, return_when="FIRST_COMPLETED")
        for fut in done:
            yield fut.result()


def _state(rows, total, skipped, t0, row):
    elapsed = time.perf_counter() - t0
    here = len(rows) - skipped
    left = elapsed / here * (total - len(rows)) if here else math.nan
    return {"done": len(rows), "total": total, "skipped": skipped, "elapsed": elapsed,
            "left": left, "row": row, "counts": _counts(rows)}


def _write_tables(spec, out, rows):
    """runs.csv in the study's order and summary.csv; the paths."""
    ordered = _in_order(spec, rows)
    atomic_write_text(os.path.join(out, "runs.csv"), _csv_text(COLUMNS, ordered))
    atomic_write_text(os.path.join(out, "summary.csv"),
                      _csv_text(summary_columns(), summarize(spec, rows)))
    return []
