"""Parameter studies: the same results serially, on a process pool and on a Dask cluster;
results kept as each run finishes; resume; refusals; the statistics.

Every study here is tiny (a 4 x 4 field, r = 0.5: four sweeps per plan, no
cross-check), so each plan takes a fraction of a second.
"""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from pontryagin_cov.studies.runner import read_runs, run_study
from pontryagin_cov.studies.spec import DEFAULTS, study_spec
from pontryagin_cov.studies.summary import summarize
from pontryagin_cov.studies.worker import TIMING_COLUMNS

TINY = dict(field_size=(4.0, 4.0), radius=0.5, cross_check=None)


def tiny(kind="n-obstacles", values=(0, 2), seeds=2, **kw):
    return study_spec(kind, values=values, seeds=seeds, **{**TINY, **kw})


def sweep_time(length, w):
    """Optimal time of a free sweep of `length` at speed 1 at both ends:
    argmin_T w T + (1 - w) 12 (L - T)^2 / T^3 (tests/test_indirect.py)."""
    f = lambda T: w * T + (1 - w) * 12 * (length - T) ** 2 / T**3  # noqa: E731
    return minimize_scalar(f, bounds=(0.3 * length, 3 * length), method="bounded",
                           options={"xatol": 1e-12}).x


def without_timing(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def same(a, b):
    """Rows equal, NaN equal to NaN."""
    assert [r["run"] for r in a] == [r["run"] for r in b]
    for ra, rb in zip(a, b):
        for k in ra:
            va, vb = ra[k], rb[k]
            if isinstance(va, float) and math.isnan(va):
                assert isinstance(vb, float) and math.isnan(vb), (ra["run"], k)
            else:
                assert va == vb, (ra["run"], k, va, vb)


def test_serial_pool_and_dask_give_identical_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = tiny()
    serial = run_study(spec, tmp_path / "serial", workers=1, figure=False)
    pool = run_study(spec, tmp_path / "pool", workers=2, figure=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        dask = run_study(spec, tmp_path / "dask", client=client, figure=False)
    assert serial.executor == "serial" and pool.executor.startswith("process pool")
    assert dask.executor.startswith("dask") and "2 workers" in dask.executor
    same(without_timing(serial.runs), without_timing(pool.runs))
    same(without_timing(serial.runs), without_timing(dask.runs))
    # the files too: runs.csv identical but for the timing columns
    files = [read_runs(tmp_path / name / "runs.csv") for name in ("serial", "pool", "dask")]
    same(without_timing(files[0]), without_timing(files[2]))
    for name in ("serial", "pool", "dask"):
        assert (tmp_path / name / "summary.csv").read_bytes() == \
            (tmp_path / "serial" / "summary.csv").read_bytes()
    # the conditions were derived when each worker started, never inside a task
    assert not any(r["derived"] for res in (serial, pool, dask) for r in res.runs)
    assert len({r["worker"] for r in pool.runs}) <= 2
    # real values: an obstacle-free plan is 4 free sweeps of length 4
    free = [r for r in serial.runs if r["n_obstacles"] == 0]
    assert len(free) == 2 and all(r["status"] == "solved" for r in free)
    for r in free:
        assert r["time"] == pytest.approx(4 * sweep_time(4.0, 0.5), rel=1e-8)
        assert r["coverage_fraction"] == pytest.approx(1.0, abs=1e-9)
        assert r["path_ratio"] == pytest.approx(1.0, abs=1e-12)
    assert all(r["n_obstacles"] == 2 and r["n_slices"] >= 4 for r in serial.runs
               if r["point"] == 1)


def test_interrupted_study_keeps_its_runs_and_resume_finishes_it(tmp_path):
    spec = tiny(values=(0, 1), seeds=2)
    out = tmp_path / "study"

    def stop_after_two(state):
        if state["done"] == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(spec, out, workers=1, progress=stop_after_two)
    info = json.loads((out / "study.json").read_text())
    assert info["finished"] == 2 and info["partial"] == {"interrupted_by": "KeyboardInterrupt",
                                                         "missing": 2}
    kept = read_runs(out / "runs.csv")
    assert [r["run"] for r in kept] == ["complete/0/0", "complete/0/1"]
    assert not (out / "study.png").exists()
    with pytest.raises(ValueError, match="already holds a study.*--resume"):
        run_study(spec, out, workers=1)
    with pytest.raises(ValueError, match=r"another study \(it differs in \['values'\]\)"):
        run_study(tiny(values=(0, 3), seeds=2), out, workers=1, resume=True)
    seen = []
    res = run_study(spec, out, workers=1, resume=True, figure=False,
                    progress=lambda s: seen.append(s["row"]["run"]))
    assert res.skipped == 2 and seen == ["complete/1/0", "complete/1/1"]
    assert "partial" not in json.loads((out / "study.json").read_text())
    fresh = run_study(spec, tmp_path / "fresh", workers=1, figure=False)
    same(without_timing(res.runs), without_timing(fresh.runs))
    # more seeds on resume: only the new ones run
    more = run_study(study_spec("n-obstacles", values=(0, 1), seeds=3, **TINY), out,
                     workers=1, resume=True, figure=False)
    assert more.skipped == 4 and len(more.runs) == 6
    # --force replaces it
    other = run_study(tiny(values=(0,), seeds=1), out, workers=1, force=True, figure=False)
    assert [r["run"] for r in read_runs(out / "runs.csv")] == [r["run"] for r in other.runs]


def test_a_row_cut_short_is_dropped_and_rerun(tmp_path):
    spec = tiny(values=(0,), seeds=2)
    out = tmp_path / "s"
    run_study(spec, out, workers=1, figure=False)
    text = (out / "runs.csv").read_text().splitlines()
    (out / "runs.csv").write_text("\n".join(text[:2] + [text[2][:40]]) + "\n")  # killed mid-row
    assert len(read_runs(out / "runs.csv")) == 1
    res = run_study(spec, out, workers=1, resume=True, figure=False)
    assert res.skipped == 1 and len(res.runs) == 2


def test_summary_statistics_are_those_of_the_rows():
    spec = tiny(values=(0,), seeds=4)
    rows = []
    times = [10.0, 11.0, 13.0, 20.0]
    for s, (t, status) in enumerate(zip(times, ("solved", "infeasible", "solved", "failed"))):
        rows.append({"run": f"complete/0/{s}", "point": 0, "mode": "complete", "status": status,
                     "n_infeasible": int(status == "infeasible"),
                     "n_failed": int(status == "failed"),
                     **{k: t for k in ("time", "energy", "cost", "area_covered",
                                       "coverage_fraction", "path_length", "path_ratio",
                                       "overlap", "residue_area")}})
    (row,) = summarize(spec, rows)
    used = np.array(times[:3])  # the failed plan is counted, not averaged
    assert (row["runs"], row["solved"], row["infeasible"], row["failed"]) == (4, 2, 1, 1)
    assert row["in_statistics"] == 3 and row["slices_failed"] == 1
    assert row["time_mean"] == pytest.approx(used.mean(), rel=1e-15)
    assert row["time_std"] == pytest.approx(used.std(ddof=1), rel=1e-15)
    assert (row["time_min"], row["time_max"]) == (10.0, 13.0)
    # Student's t with 2 degrees of freedom in closed form: t_p = (2p - 1) / sqrt(2 p (1 - p))
    t975 = 0.95 / math.sqrt(2 * 0.975 * 0.025)
    assert row["time_ci95"] == pytest.approx(t975 * used.std(ddof=1) / 3**0.5, rel=1e-12)


def _close_totals(spec, seeds):
    """Run rows whose totals differ in the fifth digit: matplotlib would offset the axes."""
    from pontryagin_cov.studies.worker import TOTALS

    return [{"run": f"complete/{i}/{s}", "point": i, "mode": "complete", "status": "solved",
             "n_infeasible": 0, "n_failed": 0,
             **{k: 99.251 + 0.001 * i + 1e-4 * s for k in TOTALS}}
            for i in range(len(spec.values)) for s in range(seeds)]


@pytest.mark.parametrize("seeds, caption", [(1, "1 seed per point"), (3, "3 seeds per point")])
def test_study_figure_has_no_axis_offset_and_counts_its_seeds(seeds, caption):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from pontryagin_cov.viz.study import study_figure

    spec = study_spec("w", values=(0.3, 0.5, 0.7), seeds=seeds, n_obstacles=1, **TINY)
    fig = study_figure(spec, summarize(spec, _close_totals(spec, seeds)))
    FigureCanvasAgg(fig).draw()
    assert caption in fig._suptitle.get_text() and "1 disc (" in fig._suptitle.get_text()
    assert len(fig.axes) == 5
    for ax in fig.axes:
        assert ax.yaxis.get_offset_text().get_text() == ""
        assert ax.xaxis.get_offset_text().get_text() == ""
    labels = [t.get_text() for t in fig.axes[0].get_yticklabels()]
    assert any(lab.startswith("99.25") for lab in labels), labels
    counts = fig.axes[-1].get_yticks()  # plans: whole numbers
    assert len(counts) >= 2 and all(c == int(c) for c in counts)


def test_the_report_settings_are_the_defaults():
    w = study_spec("w")
    assert w.values == tuple(round(0.10 + 0.05 * k, 2) for k in range(17))
    assert (w.radius, w.n_obstacles, w.rad_scale, w.seeds, w.modes) == (
        0.125, 7, 0.06, 10, ("complete",))
    n = study_spec("n-obstacles")
    assert n.values == (2, 4, 6, 8, 10, 12, 14, 16, 18, 20)
    assert (n.radius, n.rad_scale, n.w) == (0.25, 0.22, 0.5)
    r = study_spec("obstacle-radius")
    assert r.values == tuple(round(0.1 * k, 1) for k in range(1, 21))
    assert (r.radius, r.n_obstacles, r.modes) == (0.25, 10, ("report", "complete"))
    assert len(r.runs()) == 20 * 2 * 10
    s = study_spec("obstacle-speed")
    assert s.values == tuple(round(0.1 * k, 1) for k in range(11))
    assert (s.radius, s.n_obstacles, s.rad_scale, s.turns, s.modes) == (
        0.25, 10, 0.06, "optimal", ("complete",))
    assert set(DEFAULTS) == {"w", "n-obstacles", "obstacle-radius", "obstacle-speed"}


def test_the_speed_study_moves_the_same_discs_the_same_ways():
    """Every speed of a seed: the field's draw at rest, each disc moving at that speed in its
    own direction, the same at every speed; at speed 0 the discs are at rest."""
    from pontryagin_cov.coverage.field import Field, random_obstacles
    from pontryagin_cov.studies.spec import RunKey, run_inputs

    spec = study_spec("obstacle-speed", values=(0.0, 0.2, 0.6), seeds=2)
    still = random_obstacles(Field.rectangle(10, 10), 10, seed=1, rad_scale=0.06)
    runs = [run_inputs(spec, RunKey(i, v, "complete", 1)) for i, v in enumerate(spec.values)]
    assert runs[0]["obstacles"] == still and not any(o.moving for o in runs[0]["obstacles"])
    assert runs[0]["turns"] == "optimal"
    for inputs, speed in zip(runs[1:], spec.values[1:]):
        for disc, at_rest, slow in zip(inputs["obstacles"], still, runs[1]["obstacles"]):
            assert (disc.x, disc.y, disc.r) == (at_rest.x, at_rest.y, at_rest.r)
            assert math.hypot(*disc.velocity) == pytest.approx(speed, rel=1e-12)
            assert np.allclose(np.array(disc.velocity) / speed,
                               np.array(slow.velocity) / 0.2, atol=1e-12)
    other = run_inputs(spec, RunKey(1, 0.2, "complete", 0))["obstacles"]
    assert [o.velocity for o in other] != [o.velocity for o in runs[1]["obstacles"]]
    with pytest.raises(ValueError, match=r"`turns` must be 'optimal' in study 'obstacle-speed'"):
        study_spec("obstacle-speed", turns="straight")
    with pytest.raises(ValueError, match=r"`values\[1\]` must be >= 0"):
        study_spec("obstacle-speed", values=(0.0, -0.5))


def test_a_speed_study_runs_and_records_its_speeds(tmp_path):
    """A tiny speed study: every plan solved; at speed 0 the discs at rest are kept out of
    the free area, moving discs block none of it."""
    spec = study_spec("obstacle-speed", values=(0.0, 0.3), seeds=1, n_obstacles=2, **TINY)
    res = run_study(spec, tmp_path / "s", workers=1, figure=False)
    rows = read_runs(tmp_path / "s" / "runs.csv")
    assert [r["status"] for r in rows] == ["solved", "solved"]
    assert math.isnan(rows[0]["obstacle_radius"]) and rows[1]["obstacle_speed"] == 0.3
    assert rows[0]["obstacle_speed"] == 0.0
    assert res.summary[1]["value"] == 0.3
    free = [r["area_covered"] / r["coverage_fraction"] for r in rows]
    discs = run_inputs_of(spec, 0)
    assert free[0] == pytest.approx(16.0 - sum(math.pi * d.r ** 2 for d in discs), rel=1e-3)
    assert free[1] == pytest.approx(16.0, rel=1e-12)


def run_inputs_of(spec, point):
    from pontryagin_cov.studies.spec import RunKey, run_inputs

    return run_inputs(spec, RunKey(point, spec.values[point], "complete", 0))["obstacles"]


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(kind="w", values=[0.5, 1.5]), ValueError, r"`values\[1\]` must lie in the open interval"),
    (dict(kind="w", values=["0.5"]), TypeError, r"`values\[0\]` must be a real number"),
    (dict(kind="n-obstacles", values=[2, 2.5]), TypeError, r"`values\[1\]` must be an integer"),
    (dict(kind="obstacle-radius", values=[0.1, -1]), ValueError, r"`values\[1\]` must be > 0"),
    (dict(kind="w", values=[]), ValueError, r"`values` must be a non-empty sequence"),
    (dict(kind="w", values=[0.3, 0.3]), ValueError, r"`values` must be distinct"),
    (dict(kind="w", seeds=0), ValueError, r"`seeds` must be >= 1"),
    (dict(kind="w", modes=["fast"]), ValueError, r"`modes` must be distinct names"),
    (dict(kind="weight"), ValueError, r"`kind` must be one of"),
    (dict(kind="w", radius=0), ValueError, r"`radius` must be > 0"),
    (dict(kind="w", colour="red"), TypeError, r"unknown setting\(s\) \['colour'\]"),
])
def test_bad_study_settings_are_refused_by_name(kwargs, error, match):
    kind = kwargs.pop("kind")
    with pytest.raises(error, match=match):
        study_spec(kind, **kwargs)


def test_discs_too_large_for_the_field_are_refused_before_solving(tmp_path):
    spec = study_spec("obstacle-radius", values=(0.5, 3.0), seeds=1, **TINY)
    with pytest.raises(ValueError, match=r"`values\[1\]` = 3.0, seed 0: `n`: could not place"):
        run_study(spec, tmp_path / "s", workers=1)
    assert not os.path.exists(tmp_path / "s" / "runs.csv")


def test_missing_dask_names_the_extra(monkeypatch):
    import sys

    from pontryagin_cov.studies.executors import make_executor

    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ImportError, match=r'pip install "pontryagin_cov\[dask\]"'):
        make_executor(scheduler="tcp://127.0.0.1:1")


def test_cli_study_writes_its_files_and_refuses_bad_input(tmp_path, capsys):
    from pontryagin_cov.cli import main

    out = tmp_path / "cli"
    args = ["study", "w", "--values", "0.3", "0.7", "--seeds", "1", "--field-size", "4", "4",
            "--radius", "0.5", "--n-obstacles", "0", "--no-cross-check", "--workers", "1",
            "--out", str(out)]
    assert main(args) == 0
    printed = capsys.readouterr()
    assert "2 points x 1 mode x 1 seed = 2 plans" in printed.err and "2/2 runs" in printed.err
    assert {"study.json", "runs.csv", "summary.csv", "study.png"} <= set(os.listdir(out))
    with open(out / "summary.csv", newline="") as fh:
        summary = list(csv.DictReader(fh))
    for row, w in zip(summary, (0.3, 0.7)):
        assert float(row["time_mean"]) == pytest.approx(4 * sweep_time(4.0, w), rel=1e-8)
    assert main(args) == 2
    assert "already holds a study" in capsys.readouterr().err
    for bad, named in [(["--values", "1.5"], "`--values[0]` must lie"),
                       (["--seeds", "0"], "`--seeds` must be >= 1"),
                       (["--w", "0.5"], "`--w` is what study 'w' varies"),
                       (["--resume", "--force"], "`--resume` and `--force` exclude"),
                       (["--workers", "0"], "`--workers` must be >= 1")]:
        assert main(args[:2] + bad + ["--out", str(tmp_path / "x")]) == 2, bad
        assert named in capsys.readouterr().err, bad
    assert not (tmp_path / "x").exists()


def test_a_signalled_study_keeps_its_finished_runs_and_resumes(tmp_path):
    """SIGTERM after the first finished run (the progress bar says so): exit 143, the
    folder holds every finished run and says it is partial; resume finishes it."""
    out = tmp_path / "s"
    cli = [sys.executable, "-c", "import sys; from pontryagin_cov.cli import main; "
           "sys.exit(main())", "study", "n-obstacles", "--values", "1", "2", "--seeds", "3",
           "--field-size", "4", "4", "--radius", "0.5", "--mode", "report", "--workers", "2",
           "--out", str(out)]
    proc = subprocess.Popen(cli, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=dict(os.environ, MPLBACKEND="Agg"))
    os.set_blocking(proc.stderr.fileno(), False)
    seen, end = b"", time.monotonic() + 120
    while b"/6 runs" not in seen and proc.poll() is None and time.monotonic() < end:
        seen += proc.stderr.read() or b""
        time.sleep(0.005)
    proc.send_signal(signal.SIGTERM)
    proc.wait(60)
    seen += proc.stderr.read() or b""
    assert proc.returncode == 143, seen.decode()
    assert b"interrupted by SIGTERM while solving" in seen and b"--resume continues" in seen
    info = json.loads((out / "study.json").read_text())
    rows = read_runs(out / "runs.csv")
    assert 1 <= len(rows) == info["finished"] < 6
    assert info["partial"] == {"interrupted_by": "Terminated", "missing": 6 - len(rows)}
    assert not (out / "study.png").exists()
    spec = study_spec("n-obstacles", values=(1, 2), seeds=3, modes=("report",),
                      field_size=(4, 4), radius=0.5)
    res = run_study(spec, out, workers=1, resume=True, figure=False)
    assert res.skipped == len(rows) and len(read_runs(out / "runs.csv")) == 6


def _worker_that_inherited_a_handler(ready):
    from pontryagin_cov.studies.worker import init_worker

    signal.signal(signal.SIGTERM, lambda *a: (_ for _ in ()).throw(KeyboardInterrupt))
    init_worker()
    ready.set()
    time.sleep(60)  # a long plan


def test_a_pool_worker_ends_at_sigterm_whatever_its_parent_installed():
    """The CLI's SIGTERM handler is inherited by forked workers; init_worker restores the
    default, so the pool's terminate() ends a worker that is in a long plan."""
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    ready = ctx.Event()
    proc = ctx.Process(target=_worker_that_inherited_a_handler, args=(ready,))
    proc.start()
    assert ready.wait(60)
    proc.terminate()
    proc.join(10)
    assert proc.exitcode == -signal.SIGTERM
