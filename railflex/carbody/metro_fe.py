"""Parametric FE model of a metro END car body (open stand-in for the seed's proprietary model, 9.3).

Structure (all dimensions and properties in :class:`MetroCarParams`, SI units):

- shells (pyfe3d Quad4R) of a prismatic box: floor, two side walls, circular roof; flat end
  walls: the driver's-cab front (windscreen opening) at the bogie-1 end, a cab partition
  (door opening) behind it, and the gangway end wall (gangway opening) at the bogie-2 end;
- five door openings per side wall and a window in every wall bay;
- beams (pyfe3d BeamC, Timoshenko): lower side sills, cant rails, floor cross members,
  bolsters over the bogies, headstocks, corner posts, door posts and headers, roof carlines
  (the cross members, posts and carlines at one x form ring frames);
- non-structural mass: floor, wall and roof linings (kg/m^2), two roof HVAC units, cab
  equipment, and underfloor equipment hung on the cross members, the latter sized so the
  total is ``total_mass`` (26158 kg fully equipped, seed 7.4).

Panels are aluminium double-skin extrusions, modelled as equivalent single shells: two skins of
thickness ``t_s`` at distance ``d`` give membrane stiffness ``2 E t_s`` and bending stiffness
``E t_s d^2 / 2``; the equivalent shell has ``t = sqrt(3) d``, ``E_eq = 2 E t_s / t``
and a density that carries the skins plus ``web_mass_fraction`` for the webs.

Coordinate frame (railflex convention, ``flexbody/model.py``): x along the car from the
bogie-1 end to the bogie-2 end, y to the left, z up; origin on the centre line at floor level
in the middle of the car. **Bogie 1 is at the driver's-cab end** (x < 0, the front of the end
car); the gangway end wall is at x = +length / 2 over bogie 2. Bogie centres at
``x = -+bogie_spacing / 2``; 12.6 m is a typical spacing for 18-20 m metro cars (the seed's
drawing is only a figure, so this is our choice).

Calibration (``railflex.carbody.calibrate``, least squares on the first three mode
frequencies at the default 0.25 m mesh, 63 FE evaluations): ``wall_skin`` 2.528 mm,
``ring_frame_scale`` 0.7637, ``cab_end_skin`` 1.319 mm give vertical bending 8.63 Hz, diagonal
distortion 9.34 Hz, torsion 9.91 Hz (targets 8.5-8.7, 9.3-9.45, 9.8-10.0 Hz), 26158 kg, with
actuator spans of 0.4 m. The spans are now 1.2 m (``actuator_half_span`` 0.6 m: the stroke at a
given force and the modal lever grow with the span; measured in metro-straight, 12 s: 0.4 m ->
1.2 m raised the peak dynamic stroke from 25 to 67-72 um (the seed: < 100 um), mid_centre
-40 -> -47 % under ZRoB, bogie-2 sides -9 -> -18 %; 2 m overshot the stroke, 134 um, and lost
gain under ZRmB); the mesh lines at the span ends moved, giving 8.62 / 9.32 / 9.93 Hz, still
inside the targets, so the calibration was not re-run.
End-car mass layouts (measured, not adopted): the seed (Bild 10.27) sees practically no
car-body elasticity over bogie 1 on the centre line. Here the first bending's floor amplitude over
bogie 1 / bogie 2 / mid-car is -0.23 / -0.20 / 1. ``cab_mass`` 2500 kg with ``front_end_mass``
1500 kg moves the front node onto the bogie-1 pivot (+0.05 / -0.24 / 1), but recalibrating it
drove ``cab_end_skin`` to 0.33 mm (the torsion stays 15-30 % above the bending for any wall,
roof, floor, sill or frame stiffness), the lowered variant fell to -21.6 / -12.3 % (seed -17 /
-7), and in metro-straight the state feedback (saturated at 25.4 kN) raised the side floor
points by 41-68 % while the bogie-2 centre gained only 2 %. ``equipment_bogie_gap`` 1.6 m (no
equipment over the bogies) raises both bogie amplitudes (-0.35 / -0.56) and the torsion by 7 %.
Mesh convergence (measured): 0.25 -> 0.175 m (30k -> 54k DOF) lowers the first three by 0.4,
1.0, 0.8 %; 0.25 -> 0.125 m (94k DOF) by 1.0, 2.3, 2.3 % (Quad4 instead of Quad4R: 0.9, 1.7,
1.8 %): the door and window corners converge slowly. The model is defined, and calibrated, at
its 0.25 m mesh.

Public names: :class:`MetroCarParams`, :func:`build_metro_fe`, :data:`DOOR_COUNT`,
:func:`door_centres`, :func:`equivalent_panel`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from railflex.errors import InputError
from railflex.flexbody.beam import FrameBuilder, Material, Section, hollow_rectangle
from railflex.flexbody.model import FEModel, PointMass
from railflex.flexbody.shell import ShellPart, ShellSection, shell_model
from railflex.carbody import grid as _grid

__all__ = ["MetroCarParams", "MetroLayout", "build_metro", "build_metro_fe", "DOOR_COUNT", "door_centres", "equivalent_panel", "FLOOR_POINT_NAMES"]

DOOR_COUNT = 5
#: order of the nine floor points (node set "floor_points"; also sets "floor:<name>")
FLOOR_POINT_NAMES = (
    "bogie1_left", "bogie1_centre", "bogie1_right",
    "mid_left", "mid_centre", "mid_right",
    "bogie2_left", "bogie2_centre", "bogie2_right",
)


@dataclass(frozen=True)
class MetroCarParams:
    """All parameters of the metro end car (SI: m, kg, Pa). Defaults are the calibrated values.

    Geometry: ``length`` over the end walls, ``width`` over the side walls, ``z_cant`` height
    of the cant rails above the floor, ``roof_rise`` of the roof arc above them,
    ``bogie_spacing`` between bogie centres, ``door_*`` five doors per side (centres at
    ``door_pitch`` spacing about ``door_offset``), ``window_*`` window band, ``pillar`` solid
    wall width next to each door/window edge, ``cab_length`` from the front to the cab
    partition, openings in the end walls (``windscreen_*``, ``cab_door_*``, ``gangway_*``).
    Panels: ``*_skin`` and ``*_depth`` of the double-skin extrusions (floor, wall, roof, end
    walls; ``end_skin`` is the rear gangway wall, ``cab_end_skin`` the cab front and partition).
    Beams: hollow rectangles ``(b, h, t)`` with ``b`` the width along the element y axis and
    ``h`` along element z. Longitudinal members: ``b`` lateral width, ``h`` vertical depth.
    Ring members (cross members, door posts, carlines) are built with orientation global x, so
    their ``b`` lies along the car (for a door post: its depth for bending in the wall plane,
    the Vierendeel action at the doors, :mod:`railflex.carbody.door_shapes`) and ``h`` in the
    ring plane, across the wall or floor (their bending in the ring plane).
    ``ring_frame_scale`` multiplies ``b`` of the cross members, door posts and carlines: the
    in-plane bending stiffness of the door posts (~ b^3), the posts' and carlines'
    out-of-wall/ring-plane bending stiffness linearly (~ b); a calibration knob that acts on the
    diagonal distortion and, through the door posts, on the bending.
    Masses: lining ``nsm_*`` kg/m^2, ``hvac_mass`` per unit (2 units on the roof over the
    bogies), ``cab_mass`` (spread over the cab floor), ``front_end_mass`` / ``rear_end_mass``
    (coupler, crash module, gangway: spread over the headstock nodes within 0.5 m of the centre
    line; 0 in the calibrated model), ``total_mass`` (underfloor equipment makes up the rest, on
    the cross members behind the cab at ``|y| >= equipment_y``, none within
    ``equipment_bogie_gap`` of a bogie centre; 0: everywhere behind the cab).
    Mesh: ``mesh_size`` maximum element edge.
    """

    # geometry
    length: float = 19.40
    width: float = 2.80
    z_cant: float = 2.05
    roof_rise: float = 0.35
    bogie_spacing: float = 12.60
    door_width: float = 1.30
    door_height: float = 1.90
    door_pitch: float = 3.50
    door_offset: float = 0.0
    window_bottom: float = 0.90
    window_top: float = 1.75
    pillar: float = 0.30
    cab_length: float = 1.60
    windscreen_half_width: float = 1.05
    windscreen_bottom: float = 1.00
    windscreen_top: float = 1.90
    cab_door_half_width: float = 0.35
    gangway_half_width: float = 0.55
    gangway_height: float = 1.95
    actuator_half_span: float = 0.60
    # material (aluminium alloy EN AW-6005A)
    E: float = 70.0e9
    nu: float = 0.33
    rho: float = 2700.0
    web_mass_fraction: float = 0.30
    # panels: skin thickness and skin distance of the double-skin extrusions
    floor_skin: float = 0.0030
    floor_depth: float = 0.070
    wall_skin: float = 0.002528
    wall_depth: float = 0.030
    roof_skin: float = 0.002368
    roof_depth: float = 0.035
    end_skin: float = 0.002945
    cab_end_skin: float = 0.001319
    end_depth: float = 0.050
    # beams (b, h, t)
    side_sill: tuple[float, float, float] = (0.12, 0.22, 0.008)
    cant_rail: tuple[float, float, float] = (0.14, 0.14, 0.008)
    cross_member: tuple[float, float, float] = (0.25, 0.10, 0.008)
    cross_member_pitch: float = 0.70
    bolster: tuple[float, float, float] = (0.30, 0.30, 0.012)
    headstock: tuple[float, float, float] = (0.25, 0.25, 0.012)
    corner_post: tuple[float, float, float] = (0.12, 0.12, 0.008)
    door_post: tuple[float, float, float] = (0.16, 0.10, 0.008)
    door_header: tuple[float, float, float] = (0.08, 0.12, 0.006)
    carline: tuple[float, float, float] = (0.18, 0.08, 0.006)
    ring_frame_scale: float = 0.7637
    # non-structural masses
    nsm_floor: float = 80.0
    nsm_wall: float = 30.0
    nsm_roof: float = 20.0
    nsm_end: float = 15.0
    hvac_mass: float = 900.0
    cab_mass: float = 1200.0
    front_end_mass: float = 0.0
    rear_end_mass: float = 0.0
    equipment_y: float = 1.0
    equipment_bogie_gap: float = 0.0
    total_mass: float = 26158.0
    # mesh
    mesh_size: float = 0.25

    def __post_init__(self) -> None:
        positive = ("length", "width", "z_cant", "roof_rise", "bogie_spacing", "door_width", "door_height",
                    "door_pitch", "pillar", "cab_length", "E", "rho", "floor_skin", "floor_depth", "wall_skin",
                    "wall_depth", "roof_skin", "roof_depth", "end_skin", "cab_end_skin", "end_depth", "mesh_size", "total_mass",
                    "cross_member_pitch", "actuator_half_span", "ring_frame_scale")
        for name in positive:
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"MetroCarParams.{name}: expected > 0, got {v}")
        for name in ("side_sill", "cant_rail", "cross_member", "bolster", "headstock", "corner_post", "door_post", "door_header", "carline"):
            b, h, t = getattr(self, name)
            if not (0 < 2 * t < min(b, h)):
                raise InputError(f"MetroCarParams.{name}: expected (b, h, t) with 0 < 2 t < min(b, h), got {(b, h, t)}")
        if not (0 < self.window_bottom < self.window_top < self.door_height < self.z_cant):
            raise InputError("MetroCarParams: expected 0 < window_bottom < window_top < door_height < z_cant")
        c = door_centres(self)
        gaps = np.diff(c) - self.door_width
        if np.any(gaps < 2 * self.pillar + 0.2):
            raise InputError(f"MetroCarParams.door_pitch: doors {self.door_width} m wide at pitch {self.door_pitch} m leave no wall between them")
        front = -0.5 * self.length + self.cab_length
        if c[0] - 0.5 * self.door_width < front + self.pillar or c[-1] + 0.5 * self.door_width > 0.5 * self.length - self.pillar:
            raise InputError("MetroCarParams: the doors do not fit between the cab partition and the rear end wall")
        for name in ("nsm_floor", "nsm_wall", "nsm_roof", "nsm_end", "hvac_mass", "cab_mass", "front_end_mass",
                     "rear_end_mass", "equipment_bogie_gap"):
            if getattr(self, name) < 0:
                raise InputError(f"MetroCarParams.{name}: expected >= 0, got {getattr(self, name)}")

    def as_dict(self) -> dict:
        return asdict(self)


def door_centres(p: MetroCarParams) -> np.ndarray:
    """x of the five door centres (m), ascending (door 1 next to the cab)."""
    return p.door_offset + p.door_pitch * (np.arange(DOOR_COUNT) - (DOOR_COUNT - 1) / 2)


def equivalent_panel(skin: float, depth: float, p: MetroCarParams, nsm: float) -> ShellSection:
    """Equivalent single shell of a double-skin extrusion (see module docstring)."""
    t = np.sqrt(3.0) * depth  # E_eq t = 2 E t_s and E_eq t^3 / 12 = E t_s d^2 / 2
    E_eq = p.E * 2.0 * skin / t
    rho_eq = p.rho * 2.0 * skin * (1.0 + p.web_mass_fraction) / t
    return ShellSection(thickness=t, E=E_eq, nu=p.nu, rho=rho_eq, nsm=nsm)


def _windows(p: MetroCarParams) -> list[tuple[float, float]]:
    """x-extents of the windows: one per wall bay between openings (and in the end bays)."""
    c = door_centres(p)
    hw = 0.5 * p.door_width
    bays = [(-0.5 * p.length + p.cab_length, c[0] - hw)]
    bays += [(c[i] + hw, c[i + 1] - hw) for i in range(DOOR_COUNT - 1)]
    bays.append((c[-1] + hw, 0.5 * p.length))
    out = []
    for a, b in bays:
        a, b = a + p.pillar, b - p.pillar
        if b - a >= 0.5:
            out.append((a, b))
    return out


def _in_any(x: np.ndarray, z: np.ndarray, boxes) -> np.ndarray:
    m = np.zeros(x.shape, dtype=bool)
    for x0, x1, z0, z1 in boxes:
        m |= (x > x0) & (x < x1) & (z > z0) & (z < z1)
    return m


def _section(bht) -> Section:
    b, h, t = bht
    return hollow_rectangle(b, h, t)


def _ring_section(bht, scale: float) -> Section:
    """Ring-frame member with its in-ring depth ``b`` scaled (calibration knob)."""
    b, h, t = bht
    return hollow_rectangle(b * scale, h, t)


@dataclass(frozen=True)
class MetroLayout:
    """Grid facts of a built car body that the reduction needs.

    Attributes
    ----------
    masters : node ids of the default Guyan master nodes (ring-subset nodes at the cross-member
        and bogie stations, end-wall nodes, and every node of the named sets).
    six_dof : node ids among ``masters`` that keep rotations (actuators, sensors, suspension
        attachment points, floor points).
    surface : (t, 3) node ids of a triangulation over master nodes (visualisation).
    stations : x of the master stations, m.
    """

    masters: tuple[int, ...]
    six_dof: tuple[int, ...]
    surface: np.ndarray
    stations: np.ndarray


def build_metro_fe(p: MetroCarParams | None = None, *, name: str = "metro-carbody") -> FEModel:
    """The metro end car as an FEModel (see :func:`build_metro`)."""
    return build_metro(p, name=name)[0]


def _pick(values: np.ndarray, targets) -> list[int]:
    """Indices of the grid values nearest to each target (unique, sorted)."""
    return sorted({int(np.argmin(np.abs(values - t))) for t in targets})


def build_metro(p: MetroCarParams | None = None, *, name: str = "metro-carbody") -> tuple[FEModel, MetroLayout]:
    """The metro end car as an FEModel (shells + beams + masses) with named node sets.

    Node sets (node ids): "actuators" (24 ids = 12 consecutive pairs (m, n) along x on the
    lower side sills, centred on the edges of the inner three doors; order: left side (y > 0)
    then right, x ascending), "sensors" (the same 24, collocated), "floor_points" (9, in
    :data:`FLOOR_POINT_NAMES` order) and "floor:<name>" (1 each), "secondary_springs" (4:
    bogie1 left, bogie1 right, bogie2 left, bogie2 right), "traction_rods" (2: bogie 1, 2),
    "anti_roll_bars" (4: as the springs), "lateral_dampers" (2: bogie 1, 2),
    "standing_positions" (45 floor nodes), "six_dof" (every node of the sets above that
    needs rotations in a reduction), "side_sill_left/right", "floor", "roof".
    """
    p = MetroCarParams() if p is None else p
    L, half = p.length, 0.5 * p.width
    xb = 0.5 * p.bogie_spacing
    c = door_centres(p)
    hw = 0.5 * p.door_width
    x_front, x_rear = -0.5 * L, 0.5 * L
    x_cab = x_front + p.cab_length
    windows = _windows(p)
    inner_edges = sorted([c[i] - hw for i in (1, 2, 3)] + [c[i] + hw for i in (1, 2, 3)])
    a = p.actuator_half_span
    stand_x = np.linspace(x_cab + 0.6, x_rear - 0.6, 15)
    # --- grid lines
    xbreaks = [x_front, x_rear, x_cab, -xb, xb, 0.0, -xb + 0.4, xb + 0.4]
    for xc in c:
        xbreaks += [xc - hw, xc + hw]
    for w0, w1 in windows:
        xbreaks += [w0, w1]
    for e in inner_edges:
        xbreaks += [e - a, e + a]
    X = _grid.subdivide(xbreaks, p.mesh_size)
    ybreaks = [-half, half, 0.0, -1.0, 1.0, -1.25, 1.25, -0.7, 0.7,
               -p.windscreen_half_width, p.windscreen_half_width, -p.cab_door_half_width, p.cab_door_half_width,
               -p.gangway_half_width, p.gangway_half_width]
    Y = _grid.subdivide(ybreaks, p.mesh_size)
    Z = _grid.subdivide([0.0, p.window_bottom, p.window_top, p.door_height, p.z_cant], p.mesh_size)
    ring = _grid.ring_section(Y, Z, rise=p.roof_rise)
    ns, nx = ring.n, X.size
    coords = np.zeros((nx * ns, 3))
    grid_xyz = coords
    coords[:, 0] = np.repeat(X, ns)
    coords[:, 1] = np.tile(ring.yz[:, 0], nx)
    coords[:, 2] = np.tile(ring.yz[:, 1], nx)
    quads, region = _grid.prism_quads(nx, ring)
    # --- openings in the side walls
    cen = coords[quads].mean(axis=1)
    wall = (region == 1) | (region == 3)
    boxes = [(xc - hw, xc + hw, 0.0, p.door_height) for xc in c]
    boxes += [(w0, w1, p.window_bottom, p.window_top) for w0, w1 in windows]
    keep = ~(wall & _in_any(cen[:, 0], cen[:, 2], boxes))
    quads, region = quads[keep], region[keep]
    # --- end walls and the cab partition
    station = {float(x): i for i, x in enumerate(X)}
    all_coords = [coords]
    end_parts = []
    end_grids = []
    next_index = coords.shape[0]
    for x_w, kind in ((x_front, "front"), (x_cab, "cab_partition"), (x_rear, "rear")):
        i = int(np.argmin(np.abs(X - x_w)))
        new, wq, wall_grid = _grid.end_wall(ring, float(X[i]), i, next_index, rise=p.roof_rise)
        end_grids.append(wall_grid)
        next_index += new.shape[0]
        all_coords.append(new)
        xyz = np.concatenate(all_coords)
        wc = xyz[wq].mean(axis=1)
        if kind == "front":
            hole = (np.abs(wc[:, 1]) < p.windscreen_half_width) & (wc[:, 2] > p.windscreen_bottom) & (wc[:, 2] < p.windscreen_top)
        elif kind == "cab_partition":
            hole = (np.abs(wc[:, 1]) < p.cab_door_half_width) & (wc[:, 2] < p.door_height)
        else:
            hole = (np.abs(wc[:, 1]) < p.gangway_half_width) & (wc[:, 2] < p.gangway_height)
        end_parts.append((kind, wq[~hole]))
    coords = np.concatenate(all_coords)
    # --- shell parts
    sec_floor = equivalent_panel(p.floor_skin, p.floor_depth, p, p.nsm_floor)
    sec_wall = equivalent_panel(p.wall_skin, p.wall_depth, p, p.nsm_wall)
    sec_roof = equivalent_panel(p.roof_skin, p.roof_depth, p, p.nsm_roof)
    sec_end = equivalent_panel(p.end_skin, p.end_depth, p, p.nsm_end)
    parts = [
        ShellPart("quad4r", quads[region == 0], sec_floor, name="floor"),
        ShellPart("quad4r", quads[(region == 1) | (region == 3)], sec_wall, name="side_walls"),
        ShellPart("quad4r", quads[region == 2], sec_roof, name="roof"),
    ]
    sec_cab = equivalent_panel(p.cab_end_skin, p.end_depth, p, p.nsm_end)
    parts += [ShellPart("quad4r", q, sec_end if kind == "rear" else sec_cab, name=f"end_wall_{kind}") for kind, q in end_parts]
    # --- beams
    mat = Material(E=p.E, rho=p.rho, nu=p.nu, name="aluminium")
    beam_list: list[tuple[int, int, Section, tuple[float, float, float], str]] = []

    def nid(i_x: int, s: int) -> int:
        return int(i_x * ns + s + 1)

    def line_x(s: int, section: Section, group: str, lo: float = -np.inf, hi: float = np.inf) -> None:
        for i in range(nx - 1):
            if X[i] >= lo - 1e-9 and X[i + 1] <= hi + 1e-9:
                beam_list.append((nid(i, s), nid(i + 1, s), section, (0.0, 1.0, 0.0), group))

    def ring_line(i_x: int, ring_idx, section: Section, group: str) -> None:
        for s0, s1 in zip(ring_idx[:-1], ring_idx[1:]):
            beam_list.append((nid(i_x, int(s0)), nid(i_x, int(s1)), section, (1.0, 0.0, 0.0), group))

    sill, cant = _section(p.side_sill), _section(p.cant_rail)
    for s in (ring.floor[0], ring.floor[-1]):
        line_x(int(s), sill, "side_sill")
    for s in (ring.left[-1], ring.right[-1]):
        line_x(int(s), cant, "cant_rail")
    # cross members (greedy at >= pitch), bolsters, headstocks: along the floor ring
    cm_x, last = [], -np.inf
    for i, x in enumerate(X):
        if x - last >= p.cross_member_pitch - 1e-9 or i in (0, nx - 1):
            cm_x.append(i)
            last = x
    i_b1, i_b2 = int(np.argmin(np.abs(X + xb))), int(np.argmin(np.abs(X - xb)))
    cross, bolster, head = _ring_section(p.cross_member, p.ring_frame_scale), _section(p.bolster), _section(p.headstock)
    for i in sorted(set(cm_x) | {i_b1, i_b2}):
        sec, grp = (bolster, "bolster") if i in (i_b1, i_b2) else ((head, "headstock") if i in (0, nx - 1) else (cross, "cross_member"))
        ring_line(i, ring.floor, sec, grp)
    # posts: corner posts at the ends, door posts at the door edges; door headers
    corner, header = _section(p.corner_post), _section(p.door_header)
    post, carline = _ring_section(p.door_post, p.ring_frame_scale), _ring_section(p.carline, p.ring_frame_scale)
    k_door = int(np.argmin(np.abs(ring.Z - p.door_height)))
    for i in (0, nx - 1):
        ring_line(i, ring.left, corner, "corner_post")
        ring_line(i, ring.right, corner, "corner_post")
    door_lines = []
    for xc in c:
        for xe in (xc - hw, xc + hw):
            i = int(np.argmin(np.abs(X - xe)))
            door_lines.append(i)
            ring_line(i, ring.left[: k_door + 1], post, "door_post")
            ring_line(i, ring.right[: k_door + 1], post, "door_post")
        for s in (ring.left[k_door], ring.right[k_door]):
            line_x(int(s), header, "door_header", xc - hw, xc + hw)
    # roof carlines at the cross-member stations and door posts (ring frames)
    for i in sorted(set(cm_x) | set(door_lines)):
        ring_line(i, ring.roof, carline, "carline")
    # --- drop nodes that no element uses (inside openings); ids stay grid index + 1
    used = np.zeros(coords.shape[0], dtype=bool)
    for part in parts:
        used[part.connectivity.ravel()] = True
    for n1, n2, *_ in beam_list:
        used[[n1 - 1, n2 - 1]] = True
    ids = np.flatnonzero(used) + 1
    remap = np.full(coords.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(ids.size)
    parts = [ShellPart(q.kind, remap[q.connectivity], q.section, name=q.name) for q in parts]
    coords = coords[used]
    fb = FrameBuilder(theory="timoshenko", rotary_inertia=True, name=name)
    for n, xyz in zip(ids, coords):
        fb.add_node(int(n), xyz)
    for n1, n2, sec, orient, grp in beam_list:
        fb.add_beam(n1, n2, sec, mat, orientation=orient, group=grp)
    beams = fb.build()
    # --- node sets
    def at(x, y, z) -> int:
        i = int(np.argmin(np.abs(X - x)))
        pts = grid_xyz
        cand = np.arange(i * ns, (i + 1) * ns)
        cand = cand[used[cand]]
        d = np.hypot(pts[cand, 1] - y, pts[cand, 2] - z)
        return int(cand[np.argmin(d)] + 1)

    sets: dict[str, tuple[int, ...]] = {}
    act = []
    for y in (half, -half):
        for e in inner_edges:
            act += [at(e - a, y, 0.0), at(e + a, y, 0.0)]
    sets["actuators"] = tuple(act)
    sets["sensors"] = tuple(act)
    fp = []
    for xs in (-xb, 0.0, xb):
        for y in (1.0, 0.0, -1.0):
            fp.append(at(xs, y, 0.0))
    sets["floor_points"] = tuple(fp)
    for nm, n in zip(FLOOR_POINT_NAMES, fp):
        sets[f"floor:{nm}"] = (n,)
    sets["secondary_springs"] = tuple(at(xs, y, 0.0) for xs in (-xb, xb) for y in (1.0, -1.0))
    sets["traction_rods"] = tuple(at(xs, 0.0, 0.0) for xs in (-xb, xb))
    sets["anti_roll_bars"] = tuple(at(xs, y, 0.0) for xs in (-xb, xb) for y in (1.25, -1.25))
    sets["lateral_dampers"] = tuple(at(xs + 0.4, 0.0, 0.0) for xs in (-xb, xb))
    sets["standing_positions"] = tuple(at(xs, y, 0.0) for xs in stand_x for y in (0.7, 0.0, -0.7))
    six = set()
    for k in ("actuators", "floor_points", "secondary_springs", "traction_rods", "anti_roll_bars", "lateral_dampers"):
        six.update(sets[k])
    sets["six_dof"] = tuple(sorted(six))
    sets["side_sill_left"] = tuple(nid(i, int(ring.floor[-1])) for i in range(nx))
    sets["side_sill_right"] = tuple(nid(i, int(ring.floor[0])) for i in range(nx))
    # --- masses: HVAC on the roof over the bogies, cab equipment, underfloor equipment
    masses: list[PointMass] = []

    def spread(total: float, nodes: list[int], label: str) -> None:
        if total > 0 and nodes:
            masses.extend(PointMass(int(n), total / len(nodes), name=label) for n in nodes)

    roof_mid = [int(s) for s in ring.roof if abs(ring.yz[s, 0]) <= 0.8]
    for xs in (-xb, xb):
        st = [i for i in range(nx) if abs(X[i] - xs) <= 1.0]
        spread(p.hvac_mass, [nid(i, s) for i in st for s in roof_mid], "hvac")
    floor_in = [int(s) for s in ring.floor]
    cab_st = [i for i in range(nx) if X[i] < x_cab - 1e-9]
    spread(p.cab_mass, [nid(i, s) for i in cab_st for s in floor_in], "cab_equipment")
    head_mid = [int(s) for s in ring.floor if abs(ring.yz[s, 0]) <= 0.5 + 1e-9]
    spread(p.front_end_mass, [nid(0, s) for s in head_mid], "front_end")
    spread(p.rear_end_mass, [nid(nx - 1, s) for s in head_mid], "rear_end")
    model = shell_model(coords, parts, node_ids=ids, node_sets=sets, extra_K=beams.K, extra_M=beams.M,
                        extra_elements=beams.elements, point_masses=tuple(masses), name=name,
                        source=f"railflex.carbody.metro_fe.build_metro_fe({p!r})")
    under = p.total_mass - model.total_mass()
    if under < 0:
        raise InputError(f"MetroCarParams: structure and fitted masses ({model.total_mass():.0f} kg) exceed total_mass {p.total_mass} kg")
    # equipment boxes hang on brackets near the sills (|y| >= equipment_y), at the cross members
    near_sill = [int(s) for s in ring.floor if abs(ring.yz[s, 0]) >= p.equipment_y - 1e-9]
    cm_nodes = [nid(i, s) for i in cm_x if X[i] > x_cab + 1e-9 and abs(abs(X[i]) - xb) >= p.equipment_bogie_gap - 1e-9
                for s in near_sill]
    if not cm_nodes:
        raise InputError(f"MetroCarParams.equipment_bogie_gap: {p.equipment_bogie_gap} m leaves no cross member behind the cab "
                         "for the underfloor equipment; expected a smaller gap")
    eq = tuple(PointMass(int(n), under / len(cm_nodes), name="underfloor_equipment") for n in cm_nodes)
    model = model.with_point_masses(eq)
    sets_extra = {"floor": tuple(nid(i, int(s)) for i in range(nx) for s in ring.floor),
                  "roof": tuple(nid(i, int(s)) for i in range(nx) for s in ring.roof)}
    model = model.with_node_sets(**sets_extra)
    # --- default Guyan masters and a surface over them
    kept = set(int(i) for i in ids)
    st = sorted(set(cm_x) | {i_b1, i_b2})
    j_sub = _pick(ring.Y, np.linspace(-half, half, 7))
    k_sub = _pick(ring.Z, [0.0, 0.45, p.window_bottom, 1.35, p.window_top, p.z_cant])
    ring_sub = sorted({int(ring.floor[j]) for j in j_sub} | {int(ring.roof[j]) for j in j_sub}
                      | {int(ring.left[k]) for k in k_sub} | {int(ring.right[k]) for k in k_sub})
    masters = {nid(i, s) for i in st for s in ring_sub} & kept
    wall_sub = [s for s in ring_sub if abs(abs(ring.yz[s, 0]) - half) < 1e-9]
    masters |= {nid(i, s) for i in door_lines for s in wall_sub} & kept  # door posts (S-shapes)
    for wall_grid in end_grids:
        for j in j_sub[1:-1]:
            for k in k_sub[1:-1]:
                n = int(wall_grid[j, k]) + 1
                if n in kept:
                    masters.add(n)
    named = ("actuators", "floor_points", "secondary_springs", "traction_rods", "anti_roll_bars",
             "lateral_dampers", "standing_positions")
    for k in named:
        masters.update(sets[k])
    tris = []
    for a_i, b_i in zip(st[:-1], st[1:]):
        for r0, r1 in zip(ring_sub, ring_sub[1:] + ring_sub[:1]):
            q = [nid(a_i, r0), nid(b_i, r0), nid(b_i, r1), nid(a_i, r1)]
            if not all(n in masters for n in q):
                continue
            cq = grid_xyz[np.array(q) - 1].mean(axis=0)
            if (abs(abs(cq[1]) - half) < 1e-6) and _in_any(cq[:1], cq[2:], boxes)[0]:
                continue
            tris += [q[:3], [q[0], q[2], q[3]]]
    layout = MetroLayout(masters=tuple(sorted(masters)), six_dof=sets["six_dof"],
                         surface=np.array(tris, dtype=np.int64).reshape(-1, 3), stations=X[st])
    return model, layout
