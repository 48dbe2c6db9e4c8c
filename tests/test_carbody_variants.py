"""Plant variants (seed 9.3): frequency shifts against the nominal body; mesh convergence.

Both need extra full builds and are marked slow (``pytest -m slow``).
"""

from dataclasses import replace

import numpy as np
import pytest

from railflex.carbody.calibrate import car_modes
from railflex.carbody.metro_fe import MetroCarParams, build_metro
from railflex.carbody.variants import ALL_BRACE_GROUPS, BRACE_GROUPS, brace_pairs, braced_model
from railflex.errors import InputError
from railflex.flexbody.library import load_body

LABELS = ("vertical bending", "torsion", "diagonal distortion")
# Ref: seed 9.3 (digest 6.3): relative changes of VB, torsion, distortion
SEED = {
    "metro-carbody-stiff1": (0.04, 0.10, 0.30),
    "metro-carbody-stiff2": (0.30, 0.77, 0.38),
    "metro-carbody-lowered": (-0.17, None, -0.07),
}


def test_brace_springs_are_axial_two_node_springs():
    # Ref: an axial spring k between two nodes adds k n n^T to both diagonal 3x3 blocks
    # (trace 2 k per brace) and no stiffness to rigid translations.
    p = MetroCarParams()
    model, _ = build_metro(p)
    pairs = brace_pairs(model, p)
    assert [len(pairs[g]) for g in ALL_BRACE_GROUPS] == [12, 6, 6, 8, 20]
    assert len({pr for g in ALL_BRACE_GROUPS for pr in pairs[g]}) == 52
    ks = (1.0e6, 2.0e6, 3.0e6, 4.0e6, 5.0e6)
    dK = (braced_model(model, p, ks).K - model.K).tocsr()
    assert np.isclose(dK.diagonal().sum(), sum(2.0 * k * len(pairs[g]) for g, k in zip(ALL_BRACE_GROUPS, ks)))
    for j in range(3):
        u = np.zeros(model.K.shape[0])
        u[j::6] = 1.0
        assert np.abs(dK @ u).max() < 1e-6 * max(ks)
    three = braced_model(model, p, ks[:3]).K
    five = braced_model(model, p, ks[:3] + (0.0, 0.0)).K
    assert abs(three - five).max() == 0.0
    assert len(BRACE_GROUPS) == 3
    with pytest.raises(InputError, match="stiffness"):
        braced_model(model, p, ks[:4])


def _first(body, label):
    for f, lab, kind in zip(body.frequencies_hz, body.labels, body.kinds):
        if kind == "eigen" and lab == label:
            return f
    return np.nan


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SEED))
def test_variant_shifts_match_seed(name):
    nominal, variant = load_body("metro-carbody"), load_body(name)
    assert variant.n_modes == 29
    for label, target in zip(LABELS, SEED[name]):
        if target is None:
            continue
        change = _first(variant, label) / _first(nominal, label) - 1.0
        assert abs(change - target) < 0.04, (label, change, target)


@pytest.mark.slow
def test_stiff2_is_stiffer_than_stiff1():
    nominal, v1, v2 = (load_body(n) for n in ("metro-carbody", "metro-carbody-stiff1", "metro-carbody-stiff2"))
    for label in LABELS:
        c1 = _first(v1, label) / _first(nominal, label) - 1.0
        c2 = _first(v2, label) / _first(nominal, label) - 1.0
        assert c2 > c1, (label, c1, c2)


@pytest.mark.slow
def test_mesh_convergence_of_first_three_modes():
    p = MetroCarParams()
    f0, lab0 = car_modes(p, n_modes=6)
    f1, lab1 = car_modes(replace(p, mesh_size=0.7 * p.mesh_size), n_modes=6)
    assert lab0[:3] == lab1[:3]
    assert np.all(np.abs(f1[:3] / f0[:3] - 1.0) < 0.01)
