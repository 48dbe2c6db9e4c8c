"""Calibration optimiser: reaches a reachable target; CLI argument parsing."""

import argparse
from dataclasses import replace

import pytest

from railflex.carbody.calibrate import calibrate, car_modes
from railflex.carbody.cli import _parse_shift, _parse_target
from railflex.carbody.metro_fe import MetroCarParams
from railflex.errors import InputError


def test_target_parsing_and_bad_knob():
    assert _parse_target("vertical_bending=8.6") == ("vertical bending", 8.6)
    assert _parse_target("3=11.1") == (3, 11.1)
    with pytest.raises(argparse.ArgumentTypeError):
        _parse_target("8.6")
    with pytest.raises(argparse.ArgumentTypeError, match="not a number"):
        _parse_target("torsion=fast")
    assert _parse_shift("vertical_bending=-0.17") == ("vertical bending", -0.17)
    for bad in ("3=-0.1", "torsion=-2", "torsion=x"):
        with pytest.raises(argparse.ArgumentTypeError):
            _parse_shift(bad)
    with pytest.raises(InputError, match="knobs"):
        calibrate(knobs=("no_such_field",))
    with pytest.raises(InputError, match="knobs"):
        calibrate(knobs=("name",))
    with pytest.raises(InputError, match="targets: label -1"):
        calibrate(targets=((-1, 10.0),))
    with pytest.raises(InputError, match="frequency of 'torsion'"):
        calibrate(targets=(("torsion", 0.0),))


@pytest.mark.slow
def test_calibration_reaches_a_shifted_target():
    p = replace(MetroCarParams(), mesh_size=0.4)
    f0, labels = car_modes(p, n_modes=4)
    assert labels[0] == "vertical bending"
    goal = 1.03 * f0[0]
    res = calibrate(p, knobs=("wall_skin",), targets=(("vertical bending", goal),), n_modes=4, max_evaluations=12)
    assert abs(res.target_frequencies_hz[0] / goal - 1.0) < 2e-3
    assert res.values["wall_skin"] > p.wall_skin  # stiffer walls raise the bending frequency


@pytest.mark.slow
def test_index_target_and_section_knob():
    """A target named by mode index, reached through a beam-section scale factor."""
    p = replace(MetroCarParams(), mesh_size=0.4)
    f0, _ = car_modes(p, n_modes=5)
    goal = 0.97 * f0[3]
    res = calibrate(p, knobs=("side_sill",), targets=((3, goal),), n_modes=5, max_evaluations=12)
    assert abs(res.target_frequencies_hz[0] / goal - 1.0) < 3e-3
    assert res.values["side_sill"] < 1.0  # a lighter, softer sill lowers the fourth mode
    assert res.params.side_sill == pytest.approx(tuple(c * res.values["side_sill"] for c in p.side_sill))


@pytest.mark.slow
def test_mass_modification_target():
    """The lowered variant's bending shift as a target; the reported shift recomputed from a fresh build."""
    from railflex.carbody.calibrate import _first_of, _full_modes
    from railflex.carbody.metro_fe import build_metro_fe
    from railflex.carbody.variants import LOWERED_MASSES, lowered_model

    p = replace(MetroCarParams(), mesh_size=0.4)

    def change(params):
        model = build_metro_fe(params)
        f0, l0, _ = _full_modes(model, 6)
        f1, l1, _ = _full_modes(lowered_model(model), 6)
        return _first_of(f1, l1, "vertical bending")[0] / _first_of(f0, l0, "vertical bending")[0] - 1.0

    c0 = change(p)
    goal = c0 + 0.015  # less lowering: a stiffer floor moves less under the mid-car masses
    res = calibrate(p, knobs=("floor_skin",), targets=(("vertical bending", 8.6),), weights=(1e-3,),
                    mass_targets=((LOWERED_MASSES, "vertical bending", goal),), n_modes=6, max_evaluations=10, workers=2)
    assert abs(res.mass_changes[0] - goal) < 2e-3
    assert res.mass_changes[0] == pytest.approx(change(res.params), abs=1e-9)
    assert res.values["floor_skin"] > p.floor_skin
    with pytest.raises(InputError, match="mass_targets\\[0\\]"):
        calibrate(p, mass_targets=(((0.0, 0.0, -1.0),), "vertical bending", -0.1),)
    with pytest.raises(InputError, match="workers"):
        calibrate(p, workers=0)
