"""Side-by-side benchmark against Exudyn (optional package ``exudyn``, extra ``bench``).

Problem: the library beam car body (``beam-carbody``: rigid body + 15 free-free modes + 6
FRMs, mass-normalised) on its four air springs fixed to the ground (mjcf mode
``carbody_alone`` of the beam vehicle, traction rods removed, gravity off so the static
state is the reference state), driven by a vertical force ``F0 sin(2 pi f t)`` in phase at
the four spring points (f = first vertical bending frequency); output: vertical
displacement of the floor point over the car-body centre.

Linear reference (independent of both simulators): ``M x'' + D x' + K x = b sin(w t)`` in
the coordinates (CoM translation, small rotation, modal q), ``M = diag(m I, J_com, M_ee)``,
``K = K_ee + sum_i J_i^T K_i J_i`` with the point Jacobians ``J_i = [I, -(r_i - c)~, Phi_i]``
(attachment at the nearest kept node on a rigid arm: ``Phi_i = Phi_n - off~ Psi_n``, (2.5)),
likewise D; solved exactly from rest (particular solution + ``expm`` of the homogeneous part).

railflex: the MuJoCo vehicle (``build_vehicle`` + ``Simulation``) at its time step, stepped on the native
engine (every railflex force inside ``mj_step``, :mod:`railflex.mjcf.native_run`; the same
response as the reference loop to 1e-9, tests/test_tuning_bench.py).
Exudyn: ``ObjectGenericODE2`` with the same M, K, D and the force as a Python
``forceUserFunction``, generalized-alpha with spectral radius 1 (trapezoidal rule), at
several step sizes. ``speed_ratio`` = Exudyn CPU time at railflex's error / railflex CPU
time (> 1: railflex faster), railflex at 1 ms (the shipped step of ``beam-vehicle``), Exudyn's
CPU time at that error interpolated log-log between the two Exudyn steps that bracket it;
``accuracy`` also gives the largest Exudyn step that is at least as accurate and the ratio
there; every railflex run gets its own ratio. Both schemes are second order here (railflex:
semi-implicit Euler with the modal damping split half implicit / half explicit and the
step-matched modal mass and damping, :mod:`railflex.mjcf.build`; Exudyn: trapezoidal rule).
Measured: railflex 0.0010 / 0.0042 / 0.017 / 0.066 % error at 0.25 / 0.5 / 1 / 2 ms (without
the step matching 0.015 / 0.059 / 0.24 / 0.95 %; all-implicit damping 0.255 / 0.48 / 0.84 %),
Exudyn 0.0074 / 0.030 / 0.12 / 0.47 / 1.9 % at 0.125 / 0.25 / 0.5 / 1 / 2 ms: Exudyn needs
about 0.19 ms for railflex's 1 ms error.

:func:`compare` returns ``{"available": False, "message": ...}`` when Exudyn cannot be
imported; the benchmark then reports ``exudyn_speed_ratio = None``.

Public names: :func:`compare`, :func:`exudyn_available`, :func:`linear_problem`,
:func:`reference_response`, :func:`railflex_response`, :func:`exudyn_response`.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import scipy.linalg as sla

from railflex.errors import InputError
from railflex.flexbody.library import load_body
from railflex.linalg import skew
from railflex.mjcf.build import BuildOptions, FloorPoint, build_vehicle
from railflex.mjcf.parameters import beam_params
from railflex.mjcf.native_run import native_run
from railflex.mjcf.simulate import Simulation

__all__ = ["compare", "exudyn_available", "linear_problem", "reference_response", "railflex_response",
           "exudyn_response"]

MISSING = ("Exudyn is not installed: the side-by-side run is skipped "
           "(install the optional extra: pip install 'railflex[bench]', exudyn 1.13.6)")


def exudyn_available() -> tuple[bool, str]:
    """(True, version) when ``import exudyn`` works, else (False, reason)."""
    try:
        import exudyn
    except ImportError as exc:
        return False, f"{MISSING}; import failed: {exc}"
    return True, str(getattr(exudyn, "__version__", "?"))




def _point_jacobian(body, point, com) -> np.ndarray:
    """(3, 6 + n) displacement of a car-body point (frame coordinates) per (u, theta, q)."""
    d = np.linalg.norm(body.coords - np.asarray(point)[None, :], axis=1)
    idx = int(np.argmin(d))
    off = np.asarray(point) - body.coords[idx]
    phi = body.Phi[idx] - skew(off) @ body.Psi[idx]
    return np.hstack([np.eye(3), -skew(np.asarray(point) - com), phi])


def linear_problem(*, amplitude_n: float = 5000.0) -> dict:
    """M, K, D (N, N), force shape b (N,), output row c (N,), frequency, vehicle parts."""
    body = load_body("beam-carbody")
    params = beam_params()
    params = replace(params, secondary=replace(params.secondary, traction_rod_stiffness=0.0))
    s = params.secondary
    zc = params.carbody_frame_height
    com = np.asarray(body.com, float)
    J_com = body.inertia - body.mass * (float(com @ com) * np.eye(3) - np.outer(com, com))
    n = body.n_modes
    N = 6 + n
    M = np.zeros((N, N))
    M[:3, :3] = body.mass * np.eye(3)
    M[3:6, 3:6] = J_com
    M[6:, 6:] = body.M_ee
    K = np.zeros((N, N))
    K[6:, 6:] = body.K_ee
    D = np.zeros((N, N))
    D[6:, 6:] = body.D_ee
    b = np.zeros(N)
    for xb in (-params.bogie_semi_spacing, params.bogie_semi_spacing):
        for y in (s.lateral_semi_spacing, -s.lateral_semi_spacing):
            J = _point_jacobian(body, (xb, y, s.air_spring_height - zc), com)
            K += J.T @ np.diag(s.air_spring_stiffness) @ J
            D += J.T @ np.diag(s.air_spring_damping) @ J
            b += J.T @ np.array([0.0, 0.0, amplitude_n])
    floor = body.coords[body.node_index([body.node_set("floor_points")[1]])[0]]
    c = _point_jacobian(body, floor, com)[2]
    vb = [k for k in np.argsort(body.frequencies_hz) if body.labels[k] == "vertical bending"]
    return {"M": M, "K": K, "D": D, "b": b, "c": c, "frequency_hz": float(body.frequencies_hz[vb[0]]),
            "body": body, "params": params, "floor_point": tuple(float(v) for v in floor),
            "amplitude_n": amplitude_n}


def reference_response(prob: dict, t: np.ndarray) -> np.ndarray:
    """Exact output ``c x(t)`` from rest at the sample times ``t`` (uniform, from 0)."""
    M, K, D, b, c = prob["M"], prob["K"], prob["D"], prob["b"], prob["c"]
    N = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((N, N)), np.eye(N)], [-Minv @ K, -Minv @ D]])
    B = np.concatenate([np.zeros(N), Minv @ b])
    w = 2 * np.pi * prob["frequency_hz"]
    Z = np.linalg.solve(1j * w * np.eye(2 * N) - A, B)  # z_p(t) = Im(Z e^{i w t})
    h = float(t[1] - t[0])
    E = sla.expm(A * h)
    zh = -np.imag(Z)  # homogeneous part starts at -z_p(0)
    out = np.empty(t.size)
    for i, ti in enumerate(t):
        zp = np.imag(Z * np.exp(1j * w * ti))
        out[i] = c @ (zh[:N] + zp[:N])
        zh = E @ zh
    return out


def railflex_response(prob: dict, duration: float, *, timestep: float = 2.5e-4,
                      engine: str = "native", step_matched: bool = True) -> tuple[np.ndarray, np.ndarray, float]:
    """(t, output, CPU s of the run) of the MuJoCo vehicle; ``engine`` "native" (every railflex
    force inside ``mj_step``, :mod:`railflex.mjcf.native_run`) or "reference" (the Python-set-up
    compiled loop of :class:`~railflex.mjcf.simulate.Simulation`); ``step_matched``:
    ``BuildOptions.step_matched_modes``."""
    if engine not in ("native", "reference"):
        raise InputError(f"engine: expected 'native' or 'reference', got {engine!r}")
    vehicle = build_vehicle(prob["params"], prob["body"],
                            options=BuildOptions(timestep=timestep, mode="carbody_alone", gravity=False,
                                                 step_matched_modes=step_matched),
                            floor_points=(FloorPoint("centre", prob["floor_point"]),))
    sim = Simulation(vehicle)
    w, F0 = 2 * np.pi * prob["frequency_hz"], prob["amplitude_n"]

    def forces(tt):
        f = np.zeros((np.size(tt), 4, 3))
        f[:, :, 2] = F0 * np.sin(w * np.asarray(tt))[:, None]
        return f

    every = max(1, int(round(1e-3 / timestep)))
    runner = sim if engine == "reference" else native_run(sim, duration, point_forces=forces)
    runner.run(0.05, point_forces=forces)  # warm-up (compiles or loads the loop)
    c0 = time.process_time()
    res = runner.run(duration, point_forces=forces, record_every=every)
    cpu = time.process_time() - c0
    z = res.floor_pos[:, 0, 2]
    return res.time, z - z[0], cpu


def exudyn_response(prob: dict, duration: float, *, step: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(t, output, CPU s of the solve) of the Exudyn model."""
    import exudyn as exu
    from exudyn.itemInterface import MarkerNodeCoordinates, NodeGenericODE2, ObjectGenericODE2, SensorNode

    M, K, D, b, c = prob["M"], prob["K"], prob["D"], prob["b"], prob["c"]
    N = M.shape[0]
    w = 2 * np.pi * prob["frequency_hz"]
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * N, initialCoordinates=[0.0] * N,
                                       initialCoordinates_t=[0.0] * N, numberOfODE2Coordinates=N))

    def force(mbs_, t, itemNumber, q, q_t):
        return b * np.sin(w * t)

    mbs.AddObject(ObjectGenericODE2(nodeNumbers=[node], massMatrix=M, stiffnessMatrix=K, dampingMatrix=D,
                                    forceUserFunction=force))
    mbs.AddMarker(MarkerNodeCoordinates(nodeNumber=node))
    sensor = mbs.AddSensor(SensorNode(nodeNumber=node, storeInternal=True, writeToFile=False,
                                      outputVariableType=exu.OutputVariableType.Coordinates))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps = int(round(duration / step))
    ss.timeIntegration.endTime = duration
    ss.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    ss.timeIntegration.newton.useModifiedNewton = True
    ss.timeIntegration.verboseMode = 0
    ss.solutionSettings.writeSolutionToFile = False
    ss.solutionSettings.sensorsWritePeriod = max(step, 1e-3)
    ss.displayComputationTime = False
    ss.displayStatistics = False
    c0 = time.process_time()
    mbs.SolveDynamic(ss)
    cpu = time.process_time() - c0
    data = mbs.GetSensorStoredData(sensor)
    return data[:, 0], data[:, 1:] @ c, cpu


def _rel_error(prob, t, y) -> float:
    ref = reference_response(prob, t - t[0])
    return float(np.sqrt(np.mean((y - ref) ** 2)) / np.sqrt(np.mean(ref**2)))


def _cpu_at_error(runs: list[dict], err: float) -> float | None:
    """CPU time at relative error ``err`` from runs at several steps: log-log interpolation
    between the two runs that bracket it (error ~ step^p, CPU ~ 1/step), None outside."""
    pts = sorted((r["rel_rms_error"], r["cpu_s"]) for r in runs)
    for (e0, c0), (e1, c1) in zip(pts, pts[1:]):
        if e0 <= err <= e1 and e0 > 0 and e1 > e0:
            w = (np.log(err) - np.log(e0)) / (np.log(e1) - np.log(e0))
            return float(np.exp(np.log(c0) + w * (np.log(c1) - np.log(c0))))
    return None


def compare(duration: float = 2.0, *, steps=(1.25e-4, 2.5e-4, 5e-4, 1e-3, 2e-3), rf_steps=(2.5e-4, 5e-4, 1e-3),
            rf_step: float = 1e-3) -> dict:
    """The Exudyn comparison (module docstring), or the reason it is skipped. ``rf_step``:
    railflex's step for the headline ratio (1 ms, the shipped step of ``beam-vehicle``)."""
    ok, info = exudyn_available()
    if not ok:
        return {"available": False, "message": info, "speed_ratio": None, "accuracy": {}}
    if rf_step not in rf_steps:
        raise ValueError(f"rf_step: expected one of rf_steps {rf_steps}, got {rf_step}")
    prob = linear_problem()
    rf_runs = []
    for h in rf_steps:
        t_h, y_h, cpu_h = railflex_response(prob, duration, timestep=h)
        rf_runs.append({"step_s": h, "cpu_s": cpu_h, "rel_rms_error": _rel_error(prob, t_h, y_h)})
    runs = []
    for h in steps:
        t_ex, y_ex, cpu_ex = exudyn_response(prob, duration, step=h)
        runs.append({"step_s": h, "cpu_s": cpu_ex, "rel_rms_error": _rel_error(prob, t_ex, y_ex)})
    for r in rf_runs:  # Exudyn's CPU time at this railflex run's error
        cpu_ex = _cpu_at_error(runs, r["rel_rms_error"])
        r["exudyn_cpu_s_at_equal_error"] = cpu_ex
        r["speed_ratio"] = None if cpu_ex is None else cpu_ex / r["cpu_s"]
    head = next(r for r in rf_runs if r["step_s"] == rf_step)
    equal = [r for r in runs if r["rel_rms_error"] <= head["rel_rms_error"]]
    pick = max(equal, key=lambda r: r["step_s"]) if equal else min(runs, key=lambda r: r["rel_rms_error"])
    ratio = head["speed_ratio"] if head["speed_ratio"] is not None else pick["cpu_s"] / head["cpu_s"]
    return {
        "available": True, "version": info,
        "problem": (f"beam-carbody on 4 ground-fixed air springs, {prob['M'].shape[0]} DOF, vertical force "
                    f"{prob['amplitude_n']:g} N sin(2 pi {prob['frequency_hz']:.3f} Hz t) at the springs, {duration:g} s; "
                    "output: floor centre vertical displacement"),
        "speed_ratio": ratio,
        "accuracy": {"railflex_rel_rms_error": head["rel_rms_error"], "railflex_step_s": rf_step,
                     "exudyn_rel_rms_error": pick["rel_rms_error"], "exudyn_step_s": pick["step_s"],
                     "speed_ratio_at_that_step": pick["cpu_s"] / head["cpu_s"],
                     "equal_accuracy": bool(equal), "interpolated": head["speed_ratio"] is not None},
        "railflex_cpu_s": head["cpu_s"], "exudyn_runs": runs, "railflex_runs": rf_runs,
        "message": "" if equal else "no Exudyn step reached railflex's error; ratio at its most accurate step",
    }
