"""Runs that never destroy data nor hide how they ended: the output path is checked
before anything runs, a rerun replaces a file only once it has something to show, a
reader holding the file open does not stop the run, the end state and the stop reason
are always written, and every error a user can cause is one line with its exit code."""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from workbench.cli import main

TANK = ["hydrostatic-tank-2d", "--quiet"]
SHORT = ["--set", "numerics.end_time=0.05", "--set", "outputs.interval=0.02"]


def _run(tmp_path, *extra, out="run.nc"):
    return main(["run", *TANK, "-o", str(tmp_path / out), *SHORT, *extra])


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert err, "no message on stderr"
    assert not any("Traceback" in line for line in err)
    return err[-1]


def test_output_onto_an_existing_file_is_refused_unless_forced(tmp_path, capsys):
    assert _run(tmp_path) == 0
    first = (tmp_path / "run.nc").read_bytes()
    assert _run(tmp_path) == 2
    line = _error_line(capsys)
    assert "exists; add --force to replace it" in line
    assert (tmp_path / "run.nc").read_bytes() == first
    assert _run(tmp_path, "--force") == 0
    with xr.open_dataset(tmp_path / "run.nc") as ds:
        assert ds.attrs["stop_reason"] == "completed"
    assert not list(tmp_path.glob(".*partial"))


def test_the_scene_file_is_never_an_output(tmp_path, capsys):
    scene = tmp_path / "my.toml"
    shutil.copy(Path(__file__).parents[3] / "datasets" / "scenes" / "hydrostatic-tank-2d.toml", scene)
    text = scene.read_text()
    alias = tmp_path / "alias.nc"  # another name of the scene file
    alias.symlink_to(scene)
    for output in (scene, alias):
        assert main(["run", str(scene), "-o", str(output), "--force", "--quiet"]) == 2
        line = _error_line(capsys)
        assert "not a scene" in line or "is the scene file itself" in line
    assert scene.read_text() == text


def test_a_failed_forced_rerun_keeps_the_old_file(tmp_path, capsys):
    """A rerun whose pressure solve fails at its first step: the old file stays whole."""
    out = tmp_path / "run.nc"
    assert main(["run", "dam-break-2d-semi-implicit", "-o", str(out), "--quiet", "--set", "numerics.d0=0.02",
                 "--set", "numerics.end_time=0.004", "--set", "outputs.interval=0.002"]) == 0
    before = out.read_bytes()
    capsys.readouterr()
    assert main(["run", "dam-break-2d-semi-implicit", "-o", str(out), "--force", "--quiet",
                 "--set", "numerics.d0=0.02", "--set", "semi_implicit.max_iterations=1"]) == 3
    line = _error_line(capsys)
    assert "pressure solve (cg-amg) did not converge at step 1" in line and "is unchanged" in line
    assert out.read_bytes() == before
    assert not list(tmp_path.glob(".*partial"))


def test_end_state_and_stop_reason_are_written(tmp_path):
    """An end time between two snapshots, a run cut by max_steps and a run that blows up
    each say how they ended; the first two end on their end state."""
    assert main(["run", *TANK, "-o", str(tmp_path / "a.nc"), "--set", "numerics.end_time=0.23"]) == 0
    with xr.open_dataset(tmp_path / "a.nc") as ds:
        np.testing.assert_allclose(ds.time.values, [0.0, 0.1, 0.2, 0.23], atol=1e-12)
        assert ds.attrs["stop_reason"] == "completed"
        assert ds.attrs["stop_time"] == pytest.approx(0.23, abs=1e-12)
        assert int(ds.attrs["stop_step"]) == int(ds.step.values[-1])
    assert main(["run", *TANK, "-o", str(tmp_path / "b.nc"), "--set", "numerics.max_steps=7"]) == 0
    with xr.open_dataset(tmp_path / "b.nc") as ds:
        assert ds.attrs["stop_reason"] == "max_steps"
        assert "numerics.max_steps = 7 reached" in ds.attrs["stop_detail"]
        assert ds.sizes["time"] == 2 and int(ds.step.values[-1]) == 7
    # a sound speed of 1 m/s blows the dam break up within 0.02 s (docs/sweeps.md)
    assert main(["run", "dam-break-2d", "--quiet", "-o", str(tmp_path / "c.nc"), "--set", "numerics.d0=0.02",
                 "--set", "numerics.sound_speed=1", "--set", "numerics.end_time=0.1",
                 "--set", "outputs.interval=0.01"]) == 3
    with xr.open_dataset(tmp_path / "c.nc") as ds:
        assert ds.attrs["stop_reason"] == "unstable"
        assert ds.attrs["stop_detail"].startswith("simulation unstable at t = ")
        kind = ds.kind.values
        moving = (kind == 0) | (kind == 4)
        assert np.isfinite(ds.x.values[moving]).all()  # the unstable state is not written


@pytest.mark.slow
def test_a_reader_holding_the_file_open_does_not_stop_the_run(tmp_path):
    """A notebook's xarray (HDF5 file locking on: a process that never imported the
    workbench) opens the running file and keeps it open until the run ends; the run
    appends every snapshot meanwhile."""
    out = tmp_path / "held.nc"
    reader_code = (  # a read that overlaps an append may fail: read again (docs/output-format.md)
        "import sys, time, xarray as xr\n"
        "for attempt in range(100):\n"
        "    try:\n"
        f"        ds = xr.open_dataset({str(out)!r})\n"
        "        first = float(ds['x'].isel(time=0).sum())\n"
        "        break\n"
        "    except (OSError, RuntimeError):\n"
        "        time.sleep(0.05)\n"
        "print(ds.sizes['time'], first, flush=True)\n"
        "sys.stdin.readline()\n"
        "ds.close()\n")
    env = {k: v for k, v in os.environ.items() if k != "HDF5_USE_FILE_LOCKING"}
    run = subprocess.Popen([sys.executable, "-m", "workbench.cli", "run", "hydrostatic-tank-2d", "-o", str(out),
                            "--set", "numerics.end_time=3.0", "--set", "outputs.interval=0.1", "--quiet"],
                           stderr=subprocess.PIPE, text=True)
    reader = None
    try:
        deadline = time.time() + 240
        while not out.exists() and time.time() < deadline and run.poll() is None:
            time.sleep(0.05)
        reader = subprocess.Popen([sys.executable, "-c", reader_code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True, env=env)
        seen = reader.stdout.readline().split()
        assert seen and int(seen[0]) >= 1, reader.stderr.read()
        opened_while_running = run.poll() is None
        _, err = run.communicate(timeout=600)
        reader.stdin.write("\n")
        reader.stdin.flush()
        reader.communicate(timeout=60)
    finally:
        for proc in (run, reader):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.communicate()
    assert opened_while_running, "the run ended before the reader had the file open"
    assert run.returncode == 0, err
    with xr.open_dataset(out) as ds:
        np.testing.assert_allclose(ds.time.values, 0.1 * np.arange(31), atol=1e-9)
        assert ds.attrs["stop_reason"] == "completed"


@pytest.mark.slow
def test_sigint_before_the_first_snapshot_is_one_line(tmp_path):
    """Ctrl-C while the scene is prepared (a start lattice relaxed for 20 s of simulated
    time before t = 0, a minute or more): exit 130, one line, no file. The signal is sent
    once the command has said that it relaxes, so that it lands in the relaxation and not
    in the loading of the modules, however busy the machine."""
    out = tmp_path / "early.nc"
    proc = subprocess.Popen([sys.executable, "-m", "workbench.cli", "run", "hydrostatic-tank-2d", "-o", str(out),
                             "--set", "numerics.relaxation_time=20", "--quiet"], stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    notice = proc.stderr.readline()
    assert notice.startswith("relaxing the start lattice for 20 s"), notice
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "interrupted while building the scene, before the first snapshot; nothing written" in err
    assert not out.exists() and not list(tmp_path.glob(".*partial"))


def test_sigint_through_a_library_exec_still_exits_130(tmp_path):
    """A Ctrl-C that a library's exec() of a string passed on while the scene was built
    (the way it happens when the signal lands while scipy loads) ends `python -m
    workbench.cli` with 130 and the one line, not by SIGINT after the line."""
    (tmp_path / "sitecustomize.py").write_text(
        "import solver.run\n"
        "def _interrupted(self, *args, **kwargs):\n"
        "    exec('raise KeyboardInterrupt')\n"
        "solver.run.Simulation.__init__ = _interrupted\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-m", "workbench.cli", "run", "hydrostatic-tank-2d", "-o",
                           str(tmp_path / "x.nc"), "--quiet"], stderr=subprocess.PIPE, text=True, env=env, timeout=120)
    assert proc.returncode == 130, proc.stderr
    assert "interrupted while building the scene, before the first snapshot; nothing written" in proc.stderr


def test_sigint_while_the_modules_load_is_one_line(monkeypatch, capsys):
    """Ctrl-C in the second or more before a command starts (the sub-commands, the solver
    and its compiled kernels loading): exit 130 and one line, no traceback."""
    import workbench.cli as cli

    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "build_parser", interrupted)
    assert cli.main(["run", "hydrostatic-tank-2d"]) == 130
    assert "interrupted (SIGINT) while loading, before the command started" in _error_line(capsys)


@pytest.mark.parametrize("damage", ["truncated", "byte-flipped", "foreign"])
@pytest.mark.parametrize("command", ["export-vtu", "front", "profile"])
def test_a_damaged_or_foreign_run_file_is_one_line(tmp_path, capsys, damage, command):
    good = tmp_path / "good.nc"
    assert _run(tmp_path, out="good.nc") == 0
    bad = tmp_path / "bad.nc"
    data = bytearray(good.read_bytes())
    if damage == "truncated":
        bad.write_bytes(data[: len(data) // 3])
    elif damage == "byte-flipped":
        for i in range(0, len(data), 61):
            data[i] ^= 0xFF
        bad.write_bytes(data)
    else:
        xr.Dataset({"a": ("x", np.zeros(3))}).to_netcdf(bad)
    capsys.readouterr()
    args = {"export-vtu": [str(bad), str(tmp_path / "vtu")], "front": [str(bad)],
            "profile": [str(bad), "--station", "0.1", "--time", "0.02"]}[command]
    assert main([command, *args]) == 2
    line = _error_line(capsys)
    assert "bad.nc" in line
    assert not (tmp_path / "vtu").exists()  # nothing made for a file that cannot be read


def test_output_path_errors_are_one_line(tmp_path, capsys, monkeypatch):
    (tmp_path / "folder").mkdir()
    assert _run(tmp_path, out="folder") == 2
    assert "is a directory" in _error_line(capsys)
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda path, mode: False if Path(path) == locked else real_access(path, mode))
    assert _run(tmp_path, out="locked/x.nc") == 2
    assert "cannot write in the directory" in _error_line(capsys)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes in read-only directories")
def test_a_read_only_directory_is_refused(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert _run(tmp_path, out="ro/x.nc") == 2
        assert "permission denied" in _error_line(capsys)
    finally:
        ro.chmod(0o755)


def test_a_toml_syntax_error_names_the_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[numerics\nd0 = 0.01\n")
    assert main(["run", str(bad), "-o", str(tmp_path / "x.nc")]) == 2
    line = _error_line(capsys)
    assert str(bad) in line and "not valid TOML" in line and "line 1, column" in line


def test_a_scene_too_large_for_the_memory_is_refused_before_it_is_built(tmp_path, capsys):
    t0 = time.perf_counter()
    assert main(["run", *TANK, "-o", str(tmp_path / "x.nc"), "--set", "numerics.d0=1e-5"]) == 2
    assert time.perf_counter() - t0 < 10.0  # no lattice was allocated
    line = _error_line(capsys)
    assert "'numerics.d0' = 1e-05 m needs about" in line and "GiB" in line and "--skip-memory-check" in line
    assert not (tmp_path / "x.nc").exists()


def test_an_unreachable_scheduler_is_one_line(tmp_path, capsys, monkeypatch):
    import workbench.studies.sweep

    monkeypatch.setattr(workbench.studies.sweep, "SCHEDULER_TIMEOUT_S", 1.0)
    code = main(["sweep", "hydrostatic-tank-2d", "--param", "numerics.courant=0.5", "--scheduler",
                 "tcp://127.0.0.1:9", "--out", str(tmp_path / "s.nc"), "--cache-dir", str(tmp_path / "cache")])
    assert code == 2
    line = _error_line(capsys)
    assert "--scheduler 'tcp://127.0.0.1:9': no Dask scheduler answered within 1 s" in line
