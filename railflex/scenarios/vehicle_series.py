"""Channels, floor metrics and the 3D scene of a vehicle run (names of
:data:`railflex.scenarios.result.CHANNEL_CONVENTIONS`).

Public names: :func:`vehicle_series`, :func:`floor_metrics`, :func:`vehicle_scene`,
:func:`actuator_limits`, :func:`quat_to_rpy`.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np

from railflex.errors import ModelError
from railflex.linalg import skew
from railflex.scenarios.result import FlexSurface, Scene, SceneBody, Series, variant_metrics
from railflex.scenarios.signals import weighted

__all__ = ["vehicle_series", "floor_series", "METRIC_FIELDS", "floor_metrics", "case_metrics", "above_output_rms",
           "actuator_series", "static_strokes", "vehicle_scene", "actuator_limits", "quat_to_rpy", "hidden_vibration", "hidden_is_suspicious",
           "hidden_vibration_note", "HIDDEN_ACC_LIMIT_M_S2"]

#: m/s^2: floor vibration above the output rate's band (removed by the decimation) beyond this
#: RMS, and beyond the largest RMS kept, is reported as a warning: a car-body floor does not
#: carry g-level vibration above a few hundred Hz, so it means a numerical artefact, hidden from
#: the results (fault 2's stroke-limit limit cycle on metro-curve rang at 500-1200 m/s^2 above
#: 250 Hz while the output's floor RMS stayed at 0.4 m/s^2).
HIDDEN_ACC_LIMIT_M_S2 = 1.0

#: the low-passed run arrays (:data:`railflex.mjcf.chunked.FILTERED_FIELDS`) that
#: :func:`case_metrics` reads, with the floor series of :func:`floor_series`
METRIC_FIELDS = ("floor_acc",)


def quat_to_rpy(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 3) roll, pitch, yaw (rad) of quaternions (N, 4) w, x, y, z; R = Rz Ry Rx."""
    w, x, y, z = (quat_wxyz[:, i] for i in range(4))
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def vehicle_series(vehicle, run: dict, *, points, fs: float, track=None, element_outputs=(),
                   modal_reference=None) -> Series:
    """Channels of one vehicle run (names of :data:`railflex.scenarios.result.CHANNEL_CONVENTIONS`).

    points : floor point names to record (vertical and ISO 2631 Wk weighted acceleration).
    track : the KinematicTrack (wheelset poses for the 3D scene), or None.
    element_outputs : element output names to record as ``suspension/NAME``.
    modal_reference : (n,) modal coordinates subtracted from ``modal/...`` (the static state).
    """
    t = run["time"]
    floor = floor_series(run, points=points, fs=fs)
    ch, units = dict(floor.channels), dict(floor.units)
    q = run["modal_q"]
    if q.size:
        q = q - (0.0 if modal_reference is None else np.asarray(modal_reference)[None, :])
        for k in range(q.shape[1]):
            name = f"modal/q{k + 1:02d}"
            ch[name] = q[:, k]
            units[name] = "m kg^0.5"
    for j, act in enumerate(vehicle.actuators):
        if run["voltage"].size:
            ch[f"actuator/{act.name}/voltage"] = run["voltage"][:, j]
            ch[f"actuator/{act.name}/force"] = run["actuator_force"][:, j]
            ch[f"actuator/{act.name}/stroke"] = run["actuator_stroke"][:, j]
            units.update({f"actuator/{act.name}/voltage": "V", f"actuator/{act.name}/force": "N",
                          f"actuator/{act.name}/stroke": "m"})
    enames = list(run["element_names"])
    for name in element_outputs:
        if name in enames:
            key = f"suspension/{name.replace('.', '/')}"
            ch[key] = run["element_forces"][:, enames.index(name)]
            units[key] = "N"
    # rigid-body poses for the 3D scene (relative to the nominal body positions)
    model = vehicle.model
    for body in ["carbody", "bogie_1", "bogie_2"]:
        try:
            adr = vehicle.qpos_address(body)
        except ModelError:
            continue
        nominal = model.body_pos[model.body(body).id]
        pos = run["qpos"][:, adr:adr + 3] - nominal[None, :]
        rpy = quat_to_rpy(run["qpos"][:, adr + 3:adr + 7])
        for i, axis in enumerate(("x", "y", "z")):
            ch[f"pose/{body}/{axis}"] = pos[:, i]
        for i, axis in enumerate(("roll", "pitch", "yaw")):
            ch[f"pose/{body}/{axis}"] = rpy[:, i]
    if track is not None and getattr(vehicle, "n_prescribed", 0):
        motion = np.asarray(track.wheelset_motion(t, vehicle.wheelset_x))  # (N, 4, 6): y, z, roll, ...
        for k in range(motion.shape[1]):
            ch[f"pose/wheelset_{k + 1}/y"] = motion[:, k, 0]
            ch[f"pose/wheelset_{k + 1}/z"] = motion[:, k, 1]
            ch[f"pose/wheelset_{k + 1}/roll"] = motion[:, k, 2]
        ch["excitation/track_z_leading_wheelset"] = motion[:, 0, 1]
        units["excitation/track_z_leading_wheelset"] = "m"
    return Series(axis=t, channels=ch, units=units)


def floor_series(run: dict, *, points, fs: float) -> Series:
    """The floor channels of one vehicle run: ``floor/P/acc_z`` and its ISO 2631 Wk weighting
    ``floor/P/acc_z_weighted`` at ``points`` (what :func:`floor_metrics` reads; part of
    :func:`vehicle_series`)."""
    ch, units = {}, {}
    names = list(run["floor_names"])
    for p in points:
        i = names.index(p)
        a = run["floor_acc"][:, i, 2]
        ch[f"floor/{p}/acc_z"] = a
        ch[f"floor/{p}/acc_z_weighted"] = weighted(a, fs, "Wk")
        units[f"floor/{p}/acc_z"] = units[f"floor/{p}/acc_z_weighted"] = "m/s^2"
    return Series(axis=run["time"], channels=ch, units=units)


def floor_metrics(series: Series, points, start: int) -> tuple[dict, dict]:
    """(weighted RMS, RMS) per point of ``floor/P/acc_z`` from sample ``start`` on (m/s^2)."""
    wrms, rms = {}, {}
    for p in points:
        a = series[f"floor/{p}/acc_z"][start:]
        aw = series[f"floor/{p}/acc_z_weighted"][start:]
        rms[p] = float(np.sqrt(np.mean(a**2)))
        wrms[p] = float(np.sqrt(np.mean(aw**2)))
    return wrms, rms


def static_strokes(vehicle) -> np.ndarray:
    """(n_act,) m, the actuators' strokes at the vehicle's static equilibrium."""
    return vehicle.act_G @ vehicle.qpos0[vehicle.mode_qadr]


def above_output_rms(arrays, settle_index: int) -> float:
    """m/s^2: the largest RMS over the floor points of the vertical floor acceleration that the
    output decimation removed (content above the output rate's Nyquist frequency), from output
    sample ``settle_index`` on: ``sqrt(mean(a_rec^2) - mean(a_out^2))`` of the recorded and the
    decimated series (:func:`railflex.mjcf.chunked.run_chunked`); 0 without decimation."""
    rec = arrays.get("floor_acc_recorded")
    k = int(arrays.get("decimate", 1))
    if rec is None or k <= 1:
        return 0.0
    x = np.asarray(rec)[settle_index * k:, :, 2]
    y = np.asarray(arrays["floor_acc"])[settle_index:, :, 2]
    if x.shape[0] == 0 or y.shape[0] == 0:
        return 0.0
    removed = np.mean(x**2, axis=0) - np.mean(y**2, axis=0)
    return float(np.sqrt(max(float(removed.max()), 0.0)))


def hidden_is_suspicious(hidden: float, kept: float) -> bool:
    """Floor vibration removed by the decimation (``hidden``, m/s^2) beyond
    :data:`HIDDEN_ACC_LIMIT_M_S2` and beyond the largest plain RMS kept (``kept``)."""
    return hidden > HIDDEN_ACC_LIMIT_M_S2 and hidden > kept


def hidden_vibration_note(metrics: Mapping) -> str:
    """A line for a run's notes naming the case/variant runs whose
    ``floor_acc_above_output_rms_m_s2`` is suspicious (:func:`hidden_is_suspicious`), or ""."""
    bad = []
    for case, c in (metrics.get("cases") or {}).items():
        for variant, m in (c.get("variants") or {}).items():
            hidden = m.get("floor_acc_above_output_rms_m_s2") if isinstance(m, dict) else None
            kept = max((m.get("rms") or {}).values(), default=0.0) if isinstance(m, dict) else 0.0
            if hidden is not None and hidden_is_suspicious(hidden, kept):
                bad.append(f"{case}/{variant} {hidden:.3g} m/s^2 (kept at most {kept:.3g})")
    if not bad:
        return ""
    return ("Warning: floor vibration above the output band, removed by the decimation "
            "(``floor_acc_above_output_rms_m_s2``; a numerical artefact hidden from these results, check the "
            "time step): " + ", ".join(bad) + ".")


def hidden_vibration(arrays, settle_index: int, rms: dict) -> dict:
    """``{"floor_acc_above_output_rms_m_s2": ...}`` (:func:`above_output_rms`) for a run's metrics,
    with a RuntimeWarning when it exceeds :data:`HIDDEN_ACC_LIMIT_M_S2` and the largest plain
    RMS kept (``rms``: point -> m/s^2)."""
    hidden = above_output_rms(arrays, settle_index)
    kept = max(rms.values(), default=0.0)
    if hidden_is_suspicious(hidden, kept):
        warnings.warn(f"floor acceleration above the output band: RMS {hidden:.3g} m/s^2 removed by the "
                      f"decimation, against at most {kept:.3g} m/s^2 kept -- a numerical artefact hidden "
                      f"from the results (check the time step)", RuntimeWarning, stacklevel=3)
    return {"floor_acc_above_output_rms_m_s2": hidden}


def case_metrics(vehicle, arrays, series: Series, *, points, settle_index: int, active: bool) -> dict:
    """The metrics of one run: ISO 2631 Wk weighted and plain RMS of a_z at ``points`` from
    sample ``settle_index`` on, the RMS the output decimation removed (:func:`hidden_vibration`),
    and for an active run the peak and RMS actuator force and dynamic stroke (relative to the
    static equilibrium), over all actuators."""
    wrms, rms = floor_metrics(series, points, settle_index)
    force = stroke = None
    extra = hidden_vibration(arrays, settle_index, rms)
    if active:
        f = arrays["actuator_force"][settle_index:]
        s = arrays["actuator_stroke"][settle_index:] - static_strokes(vehicle)[None, :]
        force, stroke = float(np.abs(f).max()), float(np.abs(s).max())
        extra.update({"actuator_force_rms_n": float(np.sqrt(np.mean(f**2))),
                      "actuator_stroke_rms_m": float(np.sqrt(np.mean(s**2)))})
    return variant_metrics(weighted_rms=wrms, rms=rms, actuator_force_max_n=force, actuator_stroke_max_m=stroke,
                           extra=extra)


def actuator_series(series: Series, vehicle, *, active: bool) -> Series:
    """``series`` with the actuator strokes relative to the static equilibrium (active run),
    or without the actuator channels (idle actuators: no zero traces in the results)."""
    if not active:
        ch = {k: v for k, v in series.channels.items() if not k.startswith("actuator/")}
        return Series(axis=series.axis, channels=ch, units=series.units)
    static = static_strokes(vehicle)
    ch = dict(series.channels)
    for j, act in enumerate(vehicle.actuators):
        key = f"actuator/{act.name}/stroke"
        if key in ch:
            ch[key] = ch[key] - static[j]
    return Series(axis=series.axis, channels=ch, units=series.units)


def actuator_limits(vehicle) -> dict[str, tuple[float, float]]:
    """Limits of the ``actuator/NAME/voltage`` (V) and ``actuator/NAME/force`` (N, the blocked
    force at the voltage limit) channels of :func:`vehicle_series`, for the figures."""
    out: dict[str, tuple[float, float]] = {}
    for act in getattr(vehicle, "actuators", ()):
        lo, hi = act.voltage_limits
        out[f"actuator/{act.name}/voltage"] = (float(lo), float(hi))
        out[f"actuator/{act.name}/force"] = (float(lo * act.gain), float(hi * act.gain))
    return out


def _beam_tube(body, half_width: float, half_height: float):
    """A box tube around the beam axis nodes (those with rotations, sorted by x)."""
    base = np.flatnonzero(np.asarray(body.has_rotation) & (np.abs(body.coords[:, 1]) < 1e-9)
                          & (np.abs(body.coords[:, 2]) < 1e-9))
    if base.size < 2:
        return None
    base = base[np.argsort(body.coords[base, 0])]
    ring = [(half_width, half_height), (-half_width, half_height), (-half_width, -half_height), (half_width, -half_height)]
    coords, phis = [], []
    for i in base:
        for y, z in ring:
            r = np.array([0.0, y, z])
            coords.append(body.coords[i] + r)
            phis.append(body.Phi[i] - skew(r) @ body.Psi[i])
    tris = []
    for k in range(base.size - 1):
        for j in range(4):
            a, b = 4 * k + j, 4 * k + (j + 1) % 4
            tris += [[a, b, b + 4], [a, b + 4, a + 4]]
    last = 4 * (base.size - 1)
    tris += [[0, 1, 2], [0, 2, 3], [last, last + 2, last + 1], [last, last + 3, last + 2]]
    return np.array(coords), np.array(tris, dtype=np.int64), np.array(phis)


def vehicle_scene(vehicle, *, exaggeration: float = 50.0, beam_section=(1.25, 0.2), track_half_length: float = 20.0,
                  points=None) -> Scene:
    """Bogies, wheelsets and the car body (its FE surface if the body has one, else a box
    tube around a beam's axis, else a box) of a built vehicle, for the recording."""
    p = vehicle.params
    bodies = []
    names = vehicle.body_names
    for ib, x in enumerate(vehicle.bogie_x if hasattr(vehicle, "bogie_x") else ()):
        if f"bogie_{ib + 1}" in names:
            bodies.append(SceneBody(f"bogie_{ib + 1}", (1.4, 1.1, 0.15), centre=(float(x), 0.0, p.bogie.com_height)))
    for iw, x in enumerate(vehicle.wheelset_x if "wheelset_1" in names else ()):
        bodies.append(SceneBody(f"wheelset_{iw + 1}", (p.wheel_radius, 0.75, p.wheel_radius),
                                centre=(float(x), 0.0, p.wheelset.com_height), kind="wheelset"))
    zc = p.carbody_frame_height
    body = vehicle.body
    surface = None
    n = vehicle.n_modes
    modal = tuple(f"modal/q{k + 1:02d}" for k in range(n))
    freqs = tuple(float(f) for f in body.frequencies_hz[:n]) if body is not None and n else None
    if body is not None and n and body.surface is not None and len(body.surface):
        surface = FlexSurface(coords=body.coords, triangles=body.surface, Phi=body.Phi, modal_channels=modal,
                              frame_body="carbody", exaggeration=exaggeration, mode_frequencies_hz=freqs)
    elif body is not None and n:
        tube = _beam_tube(body, *beam_section)
        if tube is not None:
            surface = FlexSurface(coords=tube[0], triangles=tube[1], Phi=tube[2], modal_channels=modal,
                                  frame_body="carbody", exaggeration=exaggeration, mode_frequencies_hz=freqs)
    if surface is None:
        half_len = p.bogie_semi_spacing + 2.5
        bodies.insert(0, SceneBody("carbody", (half_len, 1.4, 0.3), centre=(0.0, 0.0, zc)))
    else:
        # the car-body frame: its pose channels move the surface
        bodies.insert(0, SceneBody("carbody", (0.05, 0.05, 0.05), centre=(0.0, 0.0, zc)))
    g = 0.7175
    L = track_half_length
    track = (np.array([[-L, g, 0.0], [L, g, 0.0]]), np.array([[-L, -g, 0.0], [L, -g, 0.0]]))
    pts = {}
    for fp in vehicle.floor_points:
        if points is None or fp.name in points:
            pts[fp.name] = tuple(float(v) for v in fp.point)
    return Scene(bodies=tuple(bodies), surface=surface, track=track, points=pts, limits=actuator_limits(vehicle))
