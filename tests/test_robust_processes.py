"""Interrupts and processes: Ctrl-C during a run, killed sweep parents, Dask addresses and a real
local Dask cluster, the web viewer's address and lifetime."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from railflex.errors import ConfigError
from railflex.tuning.sweep import DASK_CONNECT_TIMEOUT_S, run_sweep

ENV = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
RAILFLEX = [sys.executable, "-m", "railflex"]
SHORT = ["settle=0.1", "cases=[\"bending\"]", "variants=[\"uncontrolled\"]"]


def _wait(pred, timeout, step=0.2):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return pred()


def test_ctrl_c_during_a_run_prints_one_line_and_leaves_no_finished_result(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "COMPLETE").write_text("{}")  # an earlier finished run of the folder
    (out / "metrics.json").write_text("{}")
    # 600 s at a 0.1 ms step: on an idle machine the 300 s run at 0.25 ms ended (at over 40x
    # real time) before the interrupt came
    # recorded at 400 Hz (output 200 Hz): at the default 1 kHz output the 600 s run holds 5.3 GB of
    # full-rate records before the decimation, too much beside the other CI worker
    long_run = ["--set", "duration=600", "--set", "timestep=0.0001", "--set", "output_rate_hz=200",
                *sum((["--set", s] for s in SHORT), [])]
    # a short run of the same configuration first: numba's disk cache is then warm, so the
    # interrupt below lands in the time simulation, not in compiling (seen: a KeyboardInterrupt
    # inside numba's compiler after a source change had invalidated the cache)
    t0 = time.monotonic()
    warm = subprocess.run(RAILFLEX + ["run", "carbody-alone", *long_run, "--set", "duration=0.2", "--no-recording",
                                      "--no-figures", "--out", str(tmp_path / "warm")],
                          env=ENV, capture_output=True, text=True, timeout=600)
    warm_s = time.monotonic() - t0  # start-up, design, build and a 0.2 s run on this machine now
    assert warm.returncode == 0, warm.stderr[-2000:]
    # SIGINT to its default in the child: a test runner started in the background (a CI job,
    # `cmd &` in a script) hands SIGINT down as ignored, and Python then keeps ignoring it
    proc = subprocess.Popen(RAILFLEX + ["run", "carbody-alone", *long_run,
                                        "--no-recording", "--no-figures", "--out", str(out)],
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert _wait(lambda: not (out / "COMPLETE").exists(), 60), "the old marker goes before the run"
        # into the time simulation: design and build take a few seconds, as in the warm run
        # (a fixed 8 s came too early on a loaded machine: "interrupted outside the time simulation")
        time.sleep(min(max(8.0, 1.5 * warm_s), 30.0))  # the run itself lasts about 50 s here
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    lines = err.strip().splitlines()
    assert proc.returncode == 130, err[-3000:]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("interrupted at t = ") and f"partial results in {out}, not marked complete" in lines[0]
    assert not (out / "COMPLETE").exists() and not (out / "metrics.json").exists()
    assert json.loads((out / "failed.json").read_text())["status"] == "interrupted"


def test_an_interrupt_between_chunks_carries_the_simulated_time():
    """Seen in CI: an interrupt that came between two chunks of a run (outside the compiled
    loop's own handler) was reported as "outside the time simulation"."""
    from types import SimpleNamespace

    from railflex.mjcf.chunked import run_chunked

    class Interrupted:
        model = SimpleNamespace(opt=SimpleNamespace(timestep=1e-3))
        data = SimpleNamespace(time=0.0)

        def reset(self):
            self.data.time = 0.0

        def run(self, duration, reset=False, **kwargs):
            self.data.time += 0.25  # a chunk simulated, then the interrupt before it returns
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt) as info:
        run_chunked(Interrupted(), 1.0, chunk_s=0.5)
    assert info.value.sim_time_s == pytest.approx(0.25)


def test_an_interrupt_while_writing_leaves_no_metrics(tmp_path, monkeypatch):
    import railflex.viz.report as report
    from railflex.scenarios.runner import run_scenario

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "write_report", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_scenario("bounce", out_dir=tmp_path / "r", recording=False, figures=True)
    files = sorted(p.name for p in (tmp_path / "r").iterdir())
    assert "metrics.json" not in files and "COMPLETE" not in files and "failed.json" in files
    assert not [f for f in files if ".tmp" in f]


_SWEEP = """
import sys
from railflex.tuning.sweep import DASK_CONNECT_TIMEOUT_S, run_sweep
if __name__ == "__main__":  # spawned workers import this file too
    run_sweep("carbody-alone", {"seed": ["1", "2"]}, out_dir=sys.argv[1], workers=2,
              overrides=["duration=300", "settle=0.1", 'cases=["bending"]', 'variants=["uncontrolled"]'])
"""


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_sweep_parent_leaves_no_worker(tmp_path, sig):
    script = tmp_path / "sweep.py"
    script.write_text(_SWEEP)
    if sig == signal.SIGTERM:  # the CLI's handler (railflex.cli) turns SIGTERM into an orderly stop
        cmd = RAILFLEX + ["sweep", "carbody-alone", "--grid", "seed=1,2", "--workers", "2", "--out", str(tmp_path / "s"),
                          "--set", "duration=300", *sum((["--set", s] for s in SHORT), [])]
    else:
        cmd = [sys.executable, str(script), str(tmp_path / "s")]
    parent = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        proc = psutil.Process(parent.pid)
        runs = tmp_path / "s" / "runs"
        assert _wait(lambda: runs.is_dir() and len([d for d in runs.iterdir() if d.is_dir()]) >= 2, 120), \
            "both workers are inside their points (run_point made their folders)"
        time.sleep(1.0)
        workers = proc.children(recursive=True)
        os.kill(parent.pid, sig)
        parent.wait(timeout=30)
        gone, alive = psutil.wait_procs(workers, timeout=10)
        assert not alive, f"left running: {[p.pid for p in alive]}"
    finally:
        if parent.poll() is None:
            parent.kill()
        for p in psutil.Process().children(recursive=True):
            if p.pid != os.getpid() and parent.pid in [a.pid for a in p.parents()]:
                p.kill()


@pytest.mark.parametrize("address", ["localhost:8786", "tcp://127.0.0.1", "tcp://host:99999", "http://x:1",
                                     "missing-scheduler.json"])
def test_malformed_dask_address_fails_at_once_without_a_folder(tmp_path, address):
    pytest.importorskip("distributed")  # imported before the clock starts (slow on a loaded machine)
    t0 = time.monotonic()
    with pytest.raises(ConfigError, match="address"):
        run_sweep("bounce", {"duration": ["1"]}, out_dir=tmp_path / "s", address=address)
    assert time.monotonic() - t0 < DASK_CONNECT_TIMEOUT_S  # refused before any connection attempt
    assert not (tmp_path / "s").exists()


def test_unreachable_dask_scheduler_fails_within_seconds_without_a_folder(tmp_path):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    with pytest.raises(ConfigError, match="no Dask scheduler reachable"):
        run_sweep("bounce", {"duration": ["1"]}, out_dir=tmp_path / "s", address=f"tcp://127.0.0.1:{port}")
    assert time.monotonic() - t0 < 15.0
    assert not (tmp_path / "s").exists()


def _dask(*args):
    return [str(Path(sys.executable).with_name("dask")), *args]


def test_two_point_sweep_on_a_real_local_dask_scheduler_and_two_workers(tmp_path):
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen(_dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                    "--scheduler-file", str(sched_file)),
                              env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        assert _wait(sched_file.is_file, 60), "the scheduler writes its file"
        for _ in range(2):
            procs.append(subprocess.Popen(_dask("worker", "--scheduler-file", str(sched_file), "--nworkers", "1",
                                                "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"),
                                          env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(scheduler_file=str(sched_file), timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            address = client.scheduler.address
        summary = run_sweep("bounce", {"duration": ["2", "4"]}, out_dir=tmp_path / "s", address=address)
        assert summary["counts"] == {"ok": 2, "failed": 0, "pending": 0}
        hosts = {json.loads((Path(p["folder"]) / "status.json").read_text())["pid"] for p in summary["points"]}
        assert all(pid != os.getpid() for pid in hosts), "the points ran on the workers"
        again = run_sweep("bounce", {"duration": ["2", "4"]}, out_dir=tmp_path / "s", address=str(sched_file))
        assert all(p.get("resumed") for p in again["points"]), "a rerun resumes (scheduler file as the address)"
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_replay_web_listens_on_localhost_and_its_viewer_dies_with_railflex(tmp_path):
    import rerun as rr

    rrd = tmp_path / "recording.rrd"
    rec = rr.RecordingStream("railflex-test")
    rec.save(str(rrd))
    rec.log("points", rr.Points3D([[0.0, 0.0, 0.0]]))
    rec.flush()
    del rec
    assert _wait(lambda: rrd.is_file() and rrd.stat().st_size > 0, 10)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(ENV)
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    parent = subprocess.Popen(RAILFLEX + ["replay", "--web", "--port", str(port), str(rrd)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        proc = psutil.Process(parent.pid)

        def listening():
            conns = [c for p in proc.children(recursive=True) for c in _conns(p) if c.status == psutil.CONN_LISTEN]
            return conns if any(c.laddr.port == port for c in conns) else None

        conns = _wait(listening, 60) and listening()
        assert conns, "the web viewer listens on the port"
        assert {c.laddr.ip for c in conns} <= {"127.0.0.1"}, [c.laddr for c in conns]
        viewers = proc.children(recursive=True)
        os.kill(parent.pid, signal.SIGKILL)  # railflex ends without any cleanup of its own
        parent.wait(timeout=10)
        _, alive = psutil.wait_procs(viewers, timeout=10)
        assert not alive
    finally:
        if parent.poll() is None:
            parent.kill()


def _conns(p):
    try:
        return p.net_connections(kind="inet")
    except (psutil.NoSuchProcess, psutil.AccessDenied):
        return []
