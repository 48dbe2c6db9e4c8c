"""Metro car-body FE model: geometry, node sets, mass bookkeeping, grid and mode classifier."""

from dataclasses import replace

import numpy as np
import pytest

from railflex.carbody import grid
from railflex.carbody.classify import classify_box_modes
from railflex.carbody.metro_fe import (
    FLOOR_POINT_NAMES,
    MetroCarParams,
    build_metro,
    door_centres,
    equivalent_panel,
)
from railflex.errors import InputError
from railflex.flexbody.shell import shell_area


@pytest.fixture(scope="module")
def built():
    return build_metro(MetroCarParams())


def test_subdivide_keeps_breaks_and_size():
    g = grid.subdivide([0.0, 1.0, 0.3, 0.3 + 1e-9], 0.25)
    assert 0.3 in g and g[0] == 0.0 and g[-1] == 1.0
    assert np.all(np.diff(g) <= 0.25 + 1e-12) and np.all(np.diff(g) > 0)


def test_ring_is_closed_and_roof_meets_walls():
    Y = grid.subdivide([-1.4, 1.4, 0.0], 0.3)
    Z = grid.subdivide([0.0, 2.05], 0.3)
    ring = grid.ring_section(Y, Z, rise=0.35)
    seg = np.linalg.norm(np.diff(np.vstack([ring.yz, ring.yz[:1]]), axis=0), axis=1)
    assert np.all(seg > 1e-6) and np.all(seg < 0.31)
    assert np.allclose(ring.yz[ring.roof[0]], (-1.4, 2.05)) and np.allclose(ring.yz[ring.roof[-1]], (1.4, 2.05))
    assert ring.yz[ring.roof[Y.size // 2], 1] == pytest.approx(2.40)


def test_equivalent_panel_reproduces_double_skin_stiffness():
    p = MetroCarParams()
    sec = equivalent_panel(0.003, 0.06, p, 0.0)
    # membrane 2 E t_s and bending E t_s d^2 / 2 of two skins at distance d
    assert sec.E * sec.thickness == pytest.approx(2 * p.E * 0.003)
    assert sec.E * sec.thickness**3 / 12 == pytest.approx(p.E * 0.003 * 0.06**2 / 2)


def test_total_mass_and_independent_mass_sum(built):
    model, _ = built
    assert model.total_mass() == pytest.approx(26158.0, rel=1e-9)
    index = {int(n): i for i, n in enumerate(model.node_ids)}
    total = sum(pm.mass for pm in model.point_masses)
    for g in model.elements:
        conn = np.vectorize(index.get)(g.connectivity)
        if g.kind == "quad4r":
            pr = g.properties
            total += shell_area(model.coords, conn).sum() * (pr["rho"] * pr["thickness"] + pr["nsm"])
        elif g.kind == "beam":
            length = np.linalg.norm(model.coords[conn[:, 1]] - model.coords[conn[:, 0]], axis=1).sum()
            total += length * g.properties["A"] * g.properties["rho"]
    assert total == pytest.approx(26158.0, rel=1e-9)


def test_geometry_openings_and_asymmetry(built):
    model, _ = built
    p = MetroCarParams()
    x, y, z = model.coords.T
    assert x.min() == pytest.approx(-p.length / 2) and x.max() == pytest.approx(p.length / 2)
    # no wall node strictly inside a door opening
    for xc in door_centres(p):
        inside = (np.abs(x - xc) < p.door_width / 2 - 1e-6) & (np.abs(np.abs(y) - p.width / 2) < 1e-6) & (z > 1e-6) & (z < p.door_height - 1e-6)
        assert not inside.any()
    # driver's cab at the bogie-1 end (x < 0): cab equipment there, the centre of mass shifts forward
    cab = [pm for pm in model.point_masses if pm.name == "cab_equipment"]
    assert cab and all(model.coords[model.node_index([pm.node_id])[0], 0] < -p.length / 2 + p.cab_length for pm in cab)
    ex = np.zeros(model.n_dofs)
    ex[0::6] = 1.0
    mx = model.M @ ex
    x_com = (mx[0::6] * x).sum() / mx[0::6].sum()
    assert x_com < -0.01


def test_node_sets(built):
    model, layout = built
    p = MetroCarParams()
    sets = model.node_sets
    act = model.coords[model.node_index(sets["actuators"])]
    assert len(sets["actuators"]) == 24 and sets["sensors"] == sets["actuators"]
    pairs = act.reshape(12, 2, 3)
    assert np.allclose(pairs[:, 1, 0] - pairs[:, 0, 0], 2 * p.actuator_half_span)
    assert np.allclose(pairs[:, :, 2], 0.0) and np.allclose(np.abs(pairs[:, :, 1]), p.width / 2)
    c = door_centres(p)
    edges = np.sort(np.r_[c[1:4] - p.door_width / 2, c[1:4] + p.door_width / 2])
    assert np.allclose(np.sort(pairs[:6].mean(axis=1)[:, 0]), edges)
    assert set(sets["actuators"]) <= set(sets["side_sill_left"]) | set(sets["side_sill_right"])
    fp = model.coords[model.node_index(sets["floor_points"])]
    assert len(fp) == 9 and np.allclose(fp[:, 2], 0.0)
    assert np.allclose(fp[[0, 3, 6], 0], [-p.bogie_spacing / 2, 0.0, p.bogie_spacing / 2])
    assert np.all(fp[[0, 3, 6], 1] > 0) and np.all(fp[[2, 5, 8], 1] < 0)
    for k, name in enumerate(FLOOR_POINT_NAMES):
        assert sets[f"floor:{name}"] == (sets["floor_points"][k],)
    assert len(sets["secondary_springs"]) == 4 and len(sets["traction_rods"]) == 2
    assert len(sets["anti_roll_bars"]) == 4 and len(sets["lateral_dampers"]) == 2
    assert len(set(sets["standing_positions"])) == 45
    assert 600 <= len(layout.masters) <= 800
    assert set(layout.six_dof) <= set(layout.masters) and set(sets["actuators"]) <= set(layout.six_dof)


def test_bad_parameters_raise():
    with pytest.raises(InputError, match="wall_skin"):
        MetroCarParams(wall_skin=0.0)
    with pytest.raises(InputError, match="door_pitch"):
        MetroCarParams(door_pitch=1.5)
    with pytest.raises(InputError, match="side_sill"):
        MetroCarParams(side_sill=(0.1, 0.1, 0.06))


def _box_fields(kind):
    x = np.linspace(-9.7, 9.7, 40)
    ring = [(yy, 0.0) for yy in np.linspace(-1.4, 1.4, 8)] + [(1.4, zz) for zz in np.linspace(0.3, 2.1, 6)]
    ring += [(yy, 2.4) for yy in np.linspace(1.4, -1.4, 8)] + [(-1.4, zz) for zz in np.linspace(2.1, 0.3, 6)]
    coords = np.array([(xx, yy, zz) for xx in x for yy, zz in ring])
    X, Y, Z = coords.T
    U = np.zeros((coords.shape[0], 3))
    s = np.cos(2 * np.pi * X / 19.4)
    if kind == "vertical bending":
        U[:, 2] = s
    elif kind == "lateral bending":
        U[:, 1] = s
    elif kind == "torsion":  # rigid section rotation growing along x
        th = np.sin(np.pi * X / 19.4)
        U[:, 1], U[:, 2] = -th * (Z - 1.2), th * Y
    elif kind == "diagonal distortion":  # rhombic section: horizontals and verticals rotate oppositely
        r = np.sin(np.pi * X / 19.4)
        U[:, 1], U[:, 2] = -r * (Z - 1.2), -r * Y
    elif kind == "local":
        U[:, 2] = np.where((np.abs(X) < 0.5) & (Z > 2.3), np.cos(Y * np.pi / 2.8), 0.0)
    return coords, U[:, :, None]


@pytest.mark.parametrize("kind", ["vertical bending", "lateral bending", "torsion", "diagonal distortion", "local"])
def test_box_classifier_on_analytic_fields(kind):
    coords, U = _box_fields(kind)
    assert classify_box_modes(coords, U) == [kind]


def test_end_masses_and_equipment_gap_move_mass_not_total():
    """front_end_mass sits on the front headstock, equipment_bogie_gap keeps the underfloor
    equipment clear of the bogies; the total stays at total_mass (equipment makes up the rest)."""
    p = replace(MetroCarParams(), mesh_size=0.5, front_end_mass=800.0, equipment_bogie_gap=1.6)
    model, _ = build_metro(p)
    assert model.total_mass() == pytest.approx(26158.0, rel=1e-9)
    x = model.coords[:, 0]
    front = [pm for pm in model.point_masses if pm.name == "front_end"]
    assert sum(pm.mass for pm in front) == pytest.approx(800.0)
    assert all(x[model.node_index([pm.node_id])[0]] == pytest.approx(-p.length / 2) for pm in front)
    eq = [x[model.node_index([pm.node_id])[0]] for pm in model.point_masses if pm.name == "underfloor_equipment"]
    assert eq and min(abs(abs(v) - p.bogie_spacing / 2) for v in eq) >= 1.6 - 1e-9
    rear = [pm for pm in build_metro(replace(p, rear_end_mass=300.0))[0].point_masses if pm.name == "rear_end"]
    assert sum(pm.mass for pm in rear) == pytest.approx(300.0)
    with pytest.raises(InputError, match="front_end_mass"):
        MetroCarParams(front_end_mass=-1.0)
    with pytest.raises(InputError, match="equipment_bogie_gap"):
        build_metro(replace(p, equipment_bogie_gap=20.0))
