"""MJCF export with the railflex engine plugin (railflex.mjcf.plugin_export): the exported model,
loaded in a fresh Python process that imports only mujoco and numpy, steps with railflex's
dynamics -- same trajectory and floor accelerations as ``Simulation.run`` (the reference
loop) -- per mjData (a 2-thread ``mujoco.rollout`` batch equals the single run; a reset run
repeats it)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from railflex.errors import ModelError
from railflex.mjcf import plugin_export
from railflex.mjcf.native import native_model, native_simulation
from railflex.mjcf.simulate import Simulation

_CHILD = r'''
import json, sys
import numpy as np
import mujoco
from mujoco import rollout

lib, xml, n, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
mujoco.mj_loadPluginLibrary(lib)
m = mujoco.MjModel.from_xml_path(xml)
d = mujoco.MjData(m)


def run():
    mujoco.mj_resetDataKeyframe(m, d, 0)
    qp = np.zeros((n, m.nq))
    acc = np.zeros((n, m.nsensordata))
    for k in range(n):
        qp[k] = d.qpos
        mujoco.mj_step(m, d)
        acc[k] = d.sensordata
    return qp, acc


qp, acc = run()
qp2, acc2 = run()  # mj_resetData restores the plugin's initial states
full = mujoco.mjtState.mjSTATE_FULLPHYSICS
mujoco.mj_resetDataKeyframe(m, d, 0)
s0 = np.zeros(mujoco.mj_stateSize(m, full))
mujoco.mj_getState(m, d, s0, full)
datas = [mujoco.MjData(m) for _ in range(2)]
with rollout.Rollout(nthread=2) as pool:
    state, sens = pool.rollout([m] * 3, datas, np.tile(s0, (3, 1)), nstep=n)
np.savez(out, qpos=qp, acc=acc, qpos2=qp2, acc2=acc2, batch_state=state, batch_sens=sens)
print(json.dumps({"modules": sorted(k for k in sys.modules if k.split(".")[0] in ("railflex", "numba"))}))
'''


def fresh_process_run(ex, n, tmp_path):
    """Run the export in a new interpreter that imports only mujoco and numpy."""
    out = tmp_path / "child.npz"
    res = subprocess.run([sys.executable, "-c", _CHILD, str(ex.library), str(ex.xml), str(n), str(out)],
                         capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert json.loads(res.stdout.strip().splitlines()[-1])["modules"] == []  # no railflex, no numba
    return dict(np.load(out))


def rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


def check_against_reference(child, ref, nm, *, min_floor_acc=0.05):
    fa = ref.floor_acc.reshape(ref.floor_acc.shape[0], -1)
    assert np.abs(fa).max() > min_floor_acc  # the floor really moves
    assert rel(child["qpos"], ref.qpos) < 1e-12
    assert rel(child["acc"], fa) < 1e-9
    # the same run again after mj_resetDataKeyframe, and per mjData in a threaded batch
    np.testing.assert_array_equal(child["qpos2"], child["qpos"])
    np.testing.assert_array_equal(child["acc2"], child["acc"])
    nq = nm.model.nq
    for b in range(3):
        np.testing.assert_array_equal(child["batch_state"][b, :, 1:1 + nq], np.vstack([child["qpos"][1:],
                                      child["batch_state"][b, -1:, 1:1 + nq]]))
        np.testing.assert_array_equal(child["batch_sens"][b], child["acc"])


def test_exported_beam_vehicle_runs_in_a_fresh_process_like_railflex(beam, tmp_path):
    v, trk, make = beam
    T = 1.0
    sim = Simulation(v)
    ref = sim.run(T, controller=make(), track_input=trk)
    nm = native_model(sim.vehicle, duration=T, track_input=trk, controller=make())
    ex = plugin_export.export_mjcf(nm, tmp_path / "beam")
    assert np.abs(ref.voltage).max() > 10.0  # closed loop
    man = json.loads(ex.manifest.read_text())
    assert man["plugin"] == ex.plugin_name and man["steps_tabulated"] == nm.n_steps
    assert man["sensor"]["floor_points"] == list(ref.floor_names)
    check_against_reference(fresh_process_run(ex, ref.steps, tmp_path), ref, nm)


def test_exported_metro_vehicle_on_the_wheel_rail_contact(tmp_path):
    from railflex.scenarios.metro_common import build_design
    from railflex.scenarios.metro_curve import make_controller, rolling_simulation
    from railflex.scenarios.runner import resolve_config

    cfg = resolve_config("metro-curve")
    design = build_design(cfg.control)
    vehicle, sim, _ = rolling_simulation(cfg, design)
    T = 0.3
    ref = sim.run(T, controller=make_controller(cfg, design, "observer", "regular", vehicle))
    nm = native_simulation(sim, T, controller=make_controller(cfg, design, "observer", "regular", vehicle))
    ex = plugin_export.export_mjcf(nm, tmp_path / "metro")
    check_against_reference(fresh_process_run(ex, ref.steps, tmp_path), ref, nm, min_floor_acc=0.02)


@pytest.mark.parametrize("track", ["rigid", "flexible"])
def test_exported_metro_curve_at_1_ms(tmp_path, track):
    """metro-curve at 1 ms exported through scenario_native as the CLI does: on rigid rails the
    wheel-rail contact sub-stepped inside the step (its wheelset velocities kept in the
    element's state), on the flexible track the rails' displacements as that state. Measured
    (rigid): qpos 1.2e-15, floor accelerations 1.2e-10 relative."""
    from railflex.scenarios.native_case import scenario_native

    nc = scenario_native("metro-curve", overrides=["timestep=0.001", "output_rate_hz=500", f"track={track}"],
                         duration=0.3)
    assert nc.prepared.simulation.force_elements[0].settings.track == track
    prep = nc.prepared
    ex = plugin_export.export_mjcf(nc.native, tmp_path / "mc")
    ref = prep.simulation.run(prep.duration, **dict(prep.inputs))
    check_against_reference(fresh_process_run(ex, ref.steps, tmp_path), ref, nc.native, min_floor_acc=0.01)


def test_export_needs_a_compiler_and_says_so(beam, tmp_path, monkeypatch):
    v, trk, _ = beam
    nm = native_model(v, duration=0.01, track_input=trk)
    monkeypatch.setenv("CC", "")
    monkeypatch.setattr(plugin_export.shutil, "which", lambda name: None)
    with pytest.raises(ModelError, match="C compiler"):
        plugin_export.export_mjcf(nm, tmp_path / "x")


def test_bad_export_arguments_are_refused_before_anything_is_written(beam, tmp_path):
    from railflex.errors import InputError

    v, trk, _ = beam
    nm = native_model(v, duration=0.01, track_input=trk)
    with pytest.raises(InputError, match="cpu: expected 'host' or an LLVM CPU name"):
        plugin_export.export_mjcf(nm, tmp_path / "a", cpu="no-such-cpu")
    with pytest.raises(InputError, match="name: expected a plain file name"):
        plugin_export.export_mjcf(nm, tmp_path / "b", name="../vehicle")
    (tmp_path / "c").write_text("a file")
    with pytest.raises(InputError, match="--out: expected a folder"):
        plugin_export.export_mjcf(nm, tmp_path / "c")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_unrelocatable_address_is_refused():
    arrays = {}
    a = np.zeros(4)
    ints = np.array([3, 1 << 40], np.int64)  # 2**40: looks like an address nobody owns
    for x in (a, ints):
        arrays[x.ctypes.data] = x
    blob = plugin_export._Blob(arrays)
    with pytest.raises(ModelError, match="looks like an address"):
        plugin_export._relocations(blob, {}, {})
    ints[1] = a.ctypes.data + 8  # inside a known array: relocated to its offset
    blob = plugin_export._Blob(arrays)
    plugin_export._relocations(blob, {}, {})
    assert blob.relocs == [(blob.offset[ints.ctypes.data] + 8, 0, blob.offset[a.ctypes.data] + 8)]


def test_cli_export_mjcf_of_a_scenario_matches_its_reference_run(tmp_path, capsys):
    """``railflex export carbody-alone --format mjcf``: the fresh-process run gives the floor
    accelerations of the reference loop ``railflex run`` uses, for the same prepared run."""
    from railflex.cli import main
    from railflex.scenarios.native_case import scenario_native

    out = tmp_path / "cb"
    assert main(["export", "carbody-alone", "--format", "mjcf", "--out", str(out), "--duration", "0.1",
                 "--set", "seed=3"]) == 0
    assert "vehicle.xml" in capsys.readouterr().out
    nc = scenario_native("carbody-alone", overrides=["seed=3"], duration=0.1)
    prep = nc.prepared
    ref = prep.simulation.run(prep.duration, **dict(prep.inputs))
    moved = out.rename(tmp_path / "moved")  # the folder moves as a whole: data found beside the library
    out = moved
    man = json.loads((out / "manifest.json").read_text())
    ex = plugin_export.ExportedModel(directory=out, xml=out / man["model"], library=out / man["plugin_library"],
                                     data=out / man["data"], manifest=out / "manifest.json", plugin_name=man["plugin"],
                                     n_steps=man["steps_tabulated"], dt=man["timestep_s"],
                                     floor_names=tuple(man["sensor"]["floor_points"]))
    check_against_reference(fresh_process_run(ex, ref.steps, tmp_path), ref, nc.native)


def test_cli_view_without_a_display_writes_a_video_or_says_what_to_set(tmp_path):
    """Run as a user does, in its own process (a failed OpenGL context cannot be retried in one
    process): no display -> a note and a GIF from the offscreen renderer (EGL), or, without
    offscreen OpenGL, an error that says what to set."""
    import os

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "egl"
    res = subprocess.run([sys.executable, "-m", "railflex", "view", "beam-vehicle", "--duration", "0.1"],
                         capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600)
    assert "no display" in res.stderr
    if res.returncode == 0:
        assert (tmp_path / "beam-vehicle-nominal-observer.gif").stat().st_size > 0
    else:
        assert "MUJOCO_GL" in res.stderr, res.stderr[-2000:]


def test_cli_names_the_scenarios_it_can_export(capsys, tmp_path):
    from railflex.cli import main

    assert main(["export", "metro-curve-not-a-scenario", "--format", "mjcf", "--out", "x"]) == 2
    assert "carbody-alone" in capsys.readouterr().err
    assert main(["export", "carbody-alone", "--format", "mjcf", "--out", str(tmp_path / "x"), "--case", "nope"]) == 2
    assert "--case: expected one of" in capsys.readouterr().err
    assert main(["view", "beam-vehicle", "--duration", "-1"]) == 2
    assert "--duration: expected > 0" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_exported_model_warns_once_when_run_past_its_tabulated_inputs(beam, tmp_path):
    v, trk, make = beam
    nm = native_model(v, duration=0.02, track_input=trk, controller=make())
    ex = plugin_export.export_mjcf(nm, tmp_path / "short")
    child = (
        "import sys, mujoco\n"
        "mujoco.mj_loadPluginLibrary(sys.argv[1])\n"
        "m = mujoco.MjModel.from_xml_path(sys.argv[2])\n"
        "d = mujoco.MjData(m)\n"
        "mujoco.mj_resetDataKeyframe(m, d, 0)\n"
        "for _ in range(60):\n"
        "    mujoco.mj_step(m, d)\n"
        "print(int(d.userdata[int(sys.argv[3])]))\n"
    )
    flags_at = json.loads(ex.manifest.read_text())["flags"]["where"]
    index = int(flags_at.split("[")[1].rstrip("]"))
    res = subprocess.run([sys.executable, "-c", child, str(ex.library), str(ex.xml), str(index)],
                         capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    flags = int(res.stdout.strip().splitlines()[-1])
    assert flags & 1  # past the 21 tabulated steps: the last track-input row held
    said = res.stdout + res.stderr
    assert said.count("railflex plugin: run flags") == 1, said[-2000:]


def test_exported_model_refuses_another_time_step(beam, tmp_path):
    # the export belongs to its step (tabulated inputs, step-matched modes, folded damping): a
    # MuJoCo user who edits <option timestep> gets an error when making the data, not quietly
    # wrong dynamics
    v, trk, make = beam
    nm = native_model(v, duration=0.02, track_input=trk, controller=make())
    ex = plugin_export.export_mjcf(nm, tmp_path / "step")
    child = (
        "import sys, mujoco\n"
        "mujoco.mj_loadPluginLibrary(sys.argv[1])\n"
        "spec = mujoco.MjSpec.from_file(sys.argv[2])\n"
        "spec.option.timestep = float(sys.argv[3])\n"
        "m = spec.compile()\n"
        "try:\n"
        "    mujoco.MjData(m)\n"
        "    print('made')\n"
        "except Exception as exc:\n"
        "    print('refused', type(exc).__name__)\n"
    )
    said = {}
    for dt in (v.options.timestep, 2 * v.options.timestep):
        res = subprocess.run([sys.executable, "-c", child, str(ex.library), str(ex.xml), repr(dt)],
                             capture_output=True, text=True, cwd=tmp_path, timeout=300)
        said[dt] = res.stdout + res.stderr
    assert "made" in said[v.options.timestep], said[v.options.timestep][-2000:]
    wrong = said[2 * v.options.timestep]
    assert "made" not in wrong and "is not the exported" in wrong, wrong[-2000:]
