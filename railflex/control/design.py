"""State feedback and observer design on modal models (seed ch. 6).

All designs work on the *design model* of the chosen modes (``model.select(modes)``):
gains act only on those modal states, observers reconstruct only those states from the
sensors with the reduced C (seed 9.2.4, 9.3.4: "Beobachter reduzierter Ordnung").

- :func:`place_damping` -- pole placement U = -K x (6.3-6.5) that raises the chosen modes
  to a target damping ratio (default 30 %) keeping (or scaling) their natural frequency.
  Because K is zero on all other modal states, the closed-loop matrix of the full modal
  model is block-triangular and every other mode keeps its eigenvalue exactly.
- :func:`lqr_feedback` -- LQR (6.8-6.12) on the design model (default Q = energy weight).
- :func:`luenberger_observer` -- observer (6.15) with poles ``speed`` times faster (real
  part) than the closed-loop poles of the design (recommended 2-6).
- :func:`lq_observer` -- LQ observer, H = P C^T R^-1 with the filter Riccati equation
  A P + P A^T - P C^T R^-1 C P + G Q G^T = 0 (6.17-6.18).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import warnings

import numpy as np
import scipy.linalg as sla
from scipy.signal import place_poles

from railflex.control.analysis import assign_modes, require_controllable, require_observable
from railflex.control.statespace import ModalModel
from railflex.errors import InputError, ModelError

__all__ = [
    "modal_velocity_feedback",
    "place_poles_robust",
    "solve_care",
    "StateFeedback",
    "Observer",
    "target_poles",
    "place_damping",
    "place_feedback",
    "lqr_feedback",
    "luenberger_observer",
    "lq_observer",
    "residual_feedthrough",
]


@dataclass(frozen=True)
class StateFeedback:
    """u = -K x_d on the design states x_d = (q_d, q_d') of body modes ``modes``.

    K : (n_act, 2 r) V per unit modal state. poles : closed-loop eigenvalues of the design
    model (2r,). method : "place" or "lqr". model : the design model.
    """

    K: np.ndarray
    modes: tuple[int, ...]
    poles: np.ndarray
    method: str
    model: ModalModel


@dataclass(frozen=True)
class Observer:
    """x_hat' = A x_hat + B u + L (y - C x_hat - D u) on the design model of ``modes``.

    A, B, C, D : reduced design model (2r, 2r), (2r, a), (s, 2r), (s, a); L : (2r, s);
    poles : eig(A - L C) (2r,); method : "luenberger" or "lq"; P : filter Riccati solution
    for "lq" (else None); process_covariance G Q G^T and sensor_covariance R of the LQ
    design (the runtime uses them for the sampled Kalman gain).

    ``sampled``: the runtime's sampled forms of this observer by controller period and a digest
    of the arrays they are made of (:func:`railflex.control.runtime.sampled_observer`): the
    runtime controllers of one design (every case, plant variant and track seed of a study)
    place the discrete poles once; placing them took 0.35 s per controller on the beam vehicle.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    L: np.ndarray
    modes: tuple[int, ...]
    poles: np.ndarray
    method: str
    P: np.ndarray | None = None
    process_covariance: np.ndarray | None = None  # G Q G^T (2r, 2r), "lq" only
    sensor_covariance: np.ndarray | None = None  # R (s, s), "lq" only
    sampled: dict = field(default_factory=dict, init=False, repr=False, compare=False)


def residual_feedthrough(model: ModalModel, modes: Sequence[int]) -> np.ndarray:
    """Quasi-static sensor response of the residual (not designed) modes to the actuators,
    D_res = C_q,res K_res^-1 B_q,res (s, a): the static correction ("modal truncation
    augmentation") an observer adds to its D so that modes far above the design band --
    FRMs seen by collocated sensors above all -- do not enter as observation spill-over."""
    design = set(int(k) for k in modes)
    res = [k for k in model.modes if k not in design]
    if not res:
        return np.zeros_like(model.D)
    pos = model.positions(res)
    Kr = model.K[np.ix_(pos, pos)]
    return model.Cq[:, pos] @ np.linalg.solve(Kr, model.Bq[pos])


def _design_model(model: ModalModel, modes) -> ModalModel:
    if modes is None:
        return model
    modes = [int(k) for k in modes]
    if not modes:
        raise InputError("modes: expected at least one body mode index")
    return model.select(modes)


def _natural_frequencies(model: ModalModel) -> np.ndarray:
    """Undamped natural frequencies (rad/s) of the design model's modes, (r,)."""
    w2 = sla.eigh(model.K, model.M, eigvals_only=True)
    if np.any(w2 <= 0):
        raise ModelError("design model: rigid or unstable modes (K not positive definite); remove them from modes")
    if np.allclose(model.K, np.diag(np.diag(model.K))) and np.allclose(model.M, np.diag(np.diag(model.M))):
        return np.sqrt(np.diag(model.K) / np.diag(model.M))
    return np.sqrt(np.sort(w2))


def target_poles(omega: np.ndarray, damping) -> np.ndarray:
    """Pole pairs -zeta w +- i w sqrt(1 - zeta^2) (2r,) for natural frequencies ``omega`` (rad/s)."""
    omega = np.asarray(omega, dtype=float)
    z = np.broadcast_to(np.asarray(damping, dtype=float), omega.shape)
    if np.any(z <= 0) or np.any(z >= 1):
        raise InputError(f"damping: expected 0 < zeta < 1 (under-damped target), got {np.asarray(damping).tolist()}")
    wd = omega * np.sqrt(1 - z**2)
    return np.concatenate([-z * omega + 1j * wd, -z * omega - 1j * wd])


def _place(A, B, poles) -> np.ndarray:
    """Place poles with the range of B (K = V_r K_r): handles more inputs than states and
    rank-deficient B (collinear actuators)."""
    U, S, Vt = np.linalg.svd(B, full_matrices=False)
    rank = int(np.sum(S > 1e-12 * S[0])) if S.size and S[0] > 0 else 0
    if rank == 0:
        raise ModelError("pole placement: the input matrix is zero")
    B1 = U[:, :rank] * S[:rank]
    with warnings.catch_warnings():  # YT's robustness iteration may stop early: poles are still placed
        warnings.simplefilter("ignore", UserWarning)
        res = place_poles(A, B1, poles, method="YT", maxiter=50)
    K = Vt[:rank].T @ np.real(res.gain_matrix)
    achieved = np.sort_complex(np.linalg.eigvals(A - B @ K))
    wanted = np.sort_complex(np.asarray(poles, dtype=complex))
    scale = max(float(np.max(np.abs(wanted))), 1e-300)
    if np.any(np.abs(achieved - wanted) > 1e-6 * np.abs(wanted) + 1e-9 * scale):
        raise ModelError(f"pole placement: requested poles not reached (got {achieved}, wanted {wanted})")
    return K


def place_poles_robust(A: np.ndarray, B: np.ndarray, poles) -> np.ndarray:
    """Gain K with eig(A - B K) = poles (Tits-Yang via scipy, rank-reduced B, checked)."""
    return _place(np.asarray(A, dtype=float), np.asarray(B, dtype=float), poles)


def _place_modal(A: np.ndarray, B: np.ndarray, poles_upper: np.ndarray, targets: np.ndarray) -> np.ndarray | None:
    """Eigenstructure assignment (Moore 1976; Andry, Shapiro & Chung 1983): for each
    requested pole lambda_j (Im > 0; its conjugate follows) pick the achievable eigenvector
    v_j = (A - lambda_j I)^-1 B w_j closest (least squares) to the target vector (the
    open-loop eigenvector of "its" mode), then K = Re(W V^-1). Keeps the closed-loop modes
    modal (small gains, interpretable tables). None if the result is ill-conditioned."""
    n = A.shape[0]
    V, Wm = [], []
    for lam, e in zip(poles_upper, targets.T):
        M = np.linalg.solve(A - lam * np.eye(n), B.astype(complex))
        w, *_ = np.linalg.lstsq(M, e, rcond=None)
        v = M @ w
        V += [v, v.conj()]
        Wm += [w, w.conj()]
    V = np.column_stack(V)
    Wm = np.column_stack(Wm)
    if np.linalg.cond(V) > 1e10:
        return None
    # (A - lambda I) v = B w  with  (A - B K) v = lambda v  =>  K v = w
    K = np.real(Wm @ np.linalg.inv(V))
    return K


def place_feedback(model: ModalModel, poles, *, modes: Sequence[int] | None = None) -> StateFeedback:
    """Pole placement with explicit closed-loop poles (2r,) for the design model."""
    dm = _design_model(model, modes)
    require_controllable(dm)
    poles = np.asarray(poles, dtype=complex)
    if poles.shape != (dm.n_states,):
        raise InputError(f"poles: expected {dm.n_states} values for {dm.n_modes} modes, got {poles.shape}")
    K = _place(dm.A, dm.B, poles)
    return StateFeedback(K=K, modes=dm.modes, poles=np.linalg.eigvals(dm.A - dm.B @ K), method="place", model=dm)


def place_damping(
    model: ModalModel,
    modes: Sequence[int] | None = None,
    *,
    damping=0.30,
    frequency_scale=1.0,
) -> StateFeedback:
    """Raise the chosen modes to ``damping`` (scalar or (r,)), natural frequency times
    ``frequency_scale`` (scalar or (r,); 1 keeps it). Other modes are not fed back and
    keep their eigenvalues. Eigenvectors are kept near the open-loop modes (eigenstructure
    assignment, :func:`_place_modal`), falling back to Tits-Yang. ModelError naming
    uncontrollable modes."""
    dm = _design_model(model, modes)
    scale = np.broadcast_to(np.asarray(frequency_scale, dtype=float), (dm.n_modes,))
    if np.any(scale <= 0):
        raise InputError(f"frequency_scale: expected > 0, got {np.asarray(frequency_scale).tolist()}")
    poles = target_poles(_natural_frequencies(dm) * scale, damping)
    require_controllable(dm)
    lam_open, idx = assign_modes(dm.A, dm.n_modes)
    _, V_open = np.linalg.eig(dm.A)
    targets = V_open[:, idx]
    upper = poles[: dm.n_modes]
    K = _place_modal(dm.A, dm.B, upper, targets)
    if K is not None:
        achieved = np.sort_complex(np.linalg.eigvals(dm.A - dm.B @ K))
        wanted = np.sort_complex(poles)
        if np.all(np.abs(achieved - wanted) <= 1e-6 * np.abs(wanted) + 1e-9 * np.max(np.abs(wanted))):
            return StateFeedback(K=K, modes=dm.modes, poles=achieved, method="place", model=dm)
    return place_feedback(dm, poles)  # fall back to Tits-Yang


def lqr_feedback(
    model: ModalModel,
    modes: Sequence[int] | None = None,
    *,
    Q: np.ndarray | None = None,
    R: np.ndarray | float | None = None,
    state_weight: float = 1.0,
    target_damping=None,
) -> StateFeedback:
    """LQR u = -K x minimising int x^T Q x + u^T R u (6.8-6.12) on the design model.

    Defaults: Q = blkdiag(K, M) (twice the mechanical energy of the design modes, J),
    R = diag(1 / U_max^2) (Bryson's rule with the actuators' voltage limits). The weight
    used is ``state_weight * Q``. With ``target_damping`` the weight is searched instead
    (log scan, then bisection): the smallest ``state_weight`` whose closed-loop design
    poles all reach that damping ratio (ModelError if none in 1e-8..1e16 does).
    """
    dm = _design_model(model, modes)
    require_controllable(dm)
    n, a = dm.n_states, dm.B.shape[1]
    if Q is None:
        Q = sla.block_diag(dm.K, dm.M)
    Q = np.asarray(Q, dtype=float)
    if R is None:
        umax = np.array([max(abs(x.voltage_limits[0]), abs(x.voltage_limits[1])) for x in dm.actuators])
        R = np.diag(1.0 / umax**2)
    R = np.atleast_2d(np.asarray(R, dtype=float))
    if R.shape == (1, 1) and a > 1:
        R = R[0, 0] * np.eye(a)
    if Q.shape != (n, n) or R.shape != (a, a):
        raise InputError(f"Q, R: expected shapes ({n}, {n}) and ({a}, {a}), got {Q.shape} and {R.shape}")
    if np.any(np.linalg.eigvalsh(0.5 * (R + R.T)) <= 0):
        raise InputError("R: expected a positive definite matrix")
    if target_damping is not None:
        tz = np.broadcast_to(np.asarray(target_damping, dtype=float), (dm.n_modes,))
        if np.any(tz <= 0) or np.any(tz >= 1):
            raise InputError(f"target_damping: expected 0 < zeta < 1 (scalar or per mode), got {np.asarray(target_damping).tolist()}")
        Q = _tune_mode_weights(dm, Q, R, tz)
        state_weight = 1.0
    Q = state_weight * Q
    P = solve_care(dm.A, dm.B, Q, R)
    K = np.linalg.solve(R, dm.B.T @ P)
    return StateFeedback(K=K, modes=dm.modes, poles=np.linalg.eigvals(dm.A - dm.B @ K), method="lqr", model=dm)


def solve_care(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Stabilising solution P of A^T P + P A - P B R^-1 B^T P + Q = 0.

    scipy's solver (generalised Schur form of the extended pencil) is tried first. Its pencil
    carries R itself, so a sensor noise of 1e-6 (R = 1e-12) can make the reordering fail
    ("too far from generalised Schur form"), depending on the LAPACK build. Then the
    equivalent problem with R = I is solved (B -> B R^-1/2, Cholesky factor; the term
    B R^-1 B^T and so P are unchanged) with Q and P scaled to unit size. Raises ModelError
    when neither converges or the residual of the equation is not small."""
    try:
        P = sla.solve_continuous_are(A, B, Q, R)
    except (ValueError, np.linalg.LinAlgError):
        Lc = np.linalg.cholesky(0.5 * (R + R.T))
        Bn = np.linalg.solve(Lc, B.T).T  # B Lc^-T: Bn Bn^T = B R^-1 B^T
        scale = max(float(np.abs(Q).max()), np.finfo(float).tiny)
        try:
            P = scale * sla.solve_continuous_are(A, Bn * np.sqrt(scale), Q / scale, np.eye(R.shape[0]))
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise ModelError(f"Riccati equation: no stabilising solution found ({exc})") from exc
    P = 0.5 * (P + P.T)
    res = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + Q
    ref = max(float(np.abs(Q).max()), float(np.abs(A.T @ P).max()), np.finfo(float).tiny)
    if not np.abs(res).max() <= 1e-6 * ref:
        raise ModelError(f"Riccati equation: residual {np.abs(res).max() / ref:.1e} relative, solution not trusted")
    return P


def _tune_mode_weights(dm: ModalModel, Q: np.ndarray, R: np.ndarray, target: np.ndarray) -> np.ndarray:
    r = dm.n_modes
    w = np.ones(r)

    def weighted(wv):
        t = np.sqrt(np.concatenate([wv, wv]))
        return Q * np.outer(t, t)

    def dampings(wv):
        P = solve_care(dm.A, dm.B, weighted(wv), R)
        lam, idx = assign_modes(dm.A - dm.B @ np.linalg.solve(R, dm.B.T @ P), r)
        sel = lam[idx]
        return -sel.real / np.abs(sel)

    # global scale first (bisection in log space on the smallest damping), then per mode
    lo, hi = -10.0, 16.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if np.all(dampings(np.full(r, 10.0**mid)) >= target):
            hi = mid
        else:
            lo = mid
    w = np.full(r, 10.0**hi)
    for _ in range(200):
        z = dampings(w)
        if np.all(np.abs(z - target) < 1e-3):
            return weighted(w)
        w = w * np.clip(target / np.maximum(z, 1e-6), 0.2, 5.0) ** 2
    raise ModelError(f"lqr_feedback: could not tune the weights to damping {target.tolist()} on {list(dm.mode_names)} (got {np.round(z, 3).tolist()})")


def luenberger_observer(
    model: ModalModel,
    modes: Sequence[int] | None = None,
    *,
    feedback: StateFeedback | None = None,
    speed: float = 3.0,
    poles=None,
    static_correction: bool = False,
) -> Observer:
    """Luenberger observer (6.15) of the chosen modes from all sensors (reduced C).

    Observer poles: ``poles`` (2r,) if given, else ``speed * Re(p) + i Im(p)`` for the
    closed-loop poles p of ``feedback`` (or the open-loop poles without feedback), i.e.
    the estimation error decays ``speed`` times faster (seed: 2-6x).
    """
    if feedback is not None:
        if modes is not None and tuple(int(k) for k in modes) != feedback.modes:
            raise InputError(f"modes {list(modes)} differ from the feedback's modes {list(feedback.modes)}")
        modes = feedback.modes
    dm = _design_model(model, modes)
    require_observable(dm)
    if poles is None:
        if not speed > 1.0:
            raise InputError(f"speed: expected > 1 (observer faster than the loop; seed 2-6), got {speed}")
        base = feedback.poles if feedback is not None else np.linalg.eigvals(dm.A)
        poles = speed * base.real + 1j * base.imag
    poles = np.asarray(poles, dtype=complex)
    if poles.shape != (dm.n_states,):
        raise InputError(f"poles: expected {dm.n_states} observer poles, got {poles.shape}")
    L = _place(dm.A.T, dm.C.T, poles).T
    D = dm.D + (residual_feedthrough(model, dm.modes) if static_correction else 0.0)
    return Observer(A=dm.A, B=dm.B, C=dm.C, D=D, L=L, modes=dm.modes,
                    poles=np.linalg.eigvals(dm.A - L @ dm.C), method="luenberger")


def lq_observer(
    model: ModalModel,
    modes: Sequence[int] | None = None,
    *,
    process_noise=1.0,
    sensor_noise=None,
    snr: float = 100.0,
    G: np.ndarray | None = None,
    static_correction: bool = False,
) -> Observer:
    """LQ observer (Kalman-Bucy gain) H = P C^T R^-1, filter Riccati (6.17-6.18).

    Parameters
    ----------
    process_noise : std of the generalised modal forces (scalar or (r,) per mode, or a
        (g, g) covariance Q when ``G`` is given). Default 1.
    sensor_noise : std of each sensor (scalar or (s,), in the sensors' units), R = diag(std^2).
        Default: each sensor's stationary RMS response to the process noise divided by
        ``snr`` (signal-to-noise ratio, default 100).
    G : (2r, g) process-noise input; default [0; M^-1] (a force on every design mode).
    static_correction : add :func:`residual_feedthrough` of ``model``'s other modes to the
        observer's D (recommended when the plant has FRMs or stiff residual modes).
    """
    dm = _design_model(model, modes)
    require_observable(dm)
    r, s = dm.n_modes, dm.C.shape[0]
    if G is None:
        G = np.vstack([np.zeros((r, r)), np.linalg.inv(dm.M)])
        qstd = np.broadcast_to(np.asarray(process_noise, dtype=float), (r,))
        Qw = np.diag(qstd**2)
    else:
        G = np.asarray(G, dtype=float)
        Qw = np.atleast_2d(np.asarray(process_noise, dtype=float))
        if Qw.shape == (1, 1):
            Qw = Qw[0, 0] * np.eye(G.shape[1])
        if G.shape[0] != dm.n_states or Qw.shape != (G.shape[1], G.shape[1]):
            raise InputError(f"G, process_noise: expected G ({dm.n_states}, g) and Q (g, g), got {G.shape}, {Qw.shape}")
    if sensor_noise is None:
        # signal-to-noise ratio ``snr`` against the sensor response to the process noise
        X = sla.solve_continuous_lyapunov(dm.A, -G @ Qw @ G.T)
        rms = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", dm.C, X, dm.C), 0.0))
        if np.any(rms <= 0):
            raise ModelError("lq_observer: a sensor sees none of the design modes; give sensor_noise")
        sensor_noise = rms / float(snr)
    vstd = np.broadcast_to(np.asarray(sensor_noise, dtype=float), (s,))
    if np.any(vstd <= 0):
        raise InputError("sensor_noise: expected std > 0 for every sensor")
    R = np.diag(vstd**2)
    P = solve_care(dm.A.T, dm.C.T, G @ Qw @ G.T, R)
    P = 0.5 * (P + P.T)
    L = P @ dm.C.T @ np.linalg.inv(R)
    D = dm.D + (residual_feedthrough(model, dm.modes) if static_correction else 0.0)
    return Observer(A=dm.A, B=dm.B, C=dm.C, D=D, L=L, modes=dm.modes,
                    poles=np.linalg.eigvals(dm.A - L @ dm.C), method="lq", P=P,
                    process_covariance=G @ Qw @ G.T, sensor_covariance=R)


def modal_velocity_feedback(plant: ModalModel, modes: Sequence[int], *, damping=0.3) -> StateFeedback:
    """Pole placement by minimum-norm modal velocity feedback: ``u = -K_v q_d'``.

    ``damping``: target damping ratio, one for all design modes or one per mode (r,).

    For the design modes (mass-normalised or not, diagonal M, K, D assumed) the closed loop
    ``M q'' + (D + B_q K_v) q' + K q = 0`` has exactly the poles
    ``-zeta w +- i w sqrt(1 - zeta^2)`` (seed 6.3-6.5, frequencies kept) when
    ``B_q K_v = diag(2 zeta w m) - D``; ``K_v = pinv(B_q) (...)`` is the solution with the least
    actuator effort. It needs rank B_q = number of design modes (ModelError otherwise).

    Why not :func:`place_damping`: its general pole placement returns a
    gain with large displacement terms for the beam car body (25 kN saturation on a 1 mm
    bogie displacement, measured); velocity feedback reaches the same poles with a
    gain that ignores quasi-static deflection. Returns a :class:`StateFeedback` usable by the
    runtime controller.
    """
    dm = plant.select(list(modes))
    M, K, D = np.diag(dm.M), np.diag(dm.K), np.diag(dm.Dm)
    if not (np.allclose(dm.M, np.diag(M)) and np.allclose(dm.K, np.diag(K)) and np.allclose(dm.Dm, np.diag(D))):
        raise ModelError("modal_velocity_feedback: expected diagonal modal M, K, D on the design modes")
    omega = np.sqrt(K / M)
    rank = np.linalg.matrix_rank(dm.Bq)
    if rank < len(modes):
        raise ModelError(f"actuators: rank {rank} < {len(modes)} design modes; move or add actuators")
    damping = np.broadcast_to(np.asarray(damping, dtype=float), omega.shape)
    target = 2.0 * damping * omega * M - D
    Kv = np.linalg.pinv(dm.Bq) @ np.diag(target)
    gain = np.hstack([np.zeros_like(Kv), Kv])
    poles = target_poles(omega, damping)
    return StateFeedback(K=gain, modes=tuple(int(k) for k in modes), poles=poles,
                         method="place (minimum-norm modal velocity feedback)", model=dm)
