"""Documented vehicle parameter sets and the registry of built-in vehicles.

- :func:`metro_params` -- a metro vehicle of the seed's class (ch. 9.3): car body 26158 kg
  (seed 7.4), bogies with rubber/coil primary and air-spring secondary suspension. The
  seed's parameter figures are lost; values are typical of built metro bogies:
  Ref: Iwnicki (ed.), *Handbook of Railway Vehicle Dynamics*, CRC 2006, ch. 4 (suspension
  components, typical stiffness ranges); Bruni et al., "Modelling of suspension components
  in a rail vehicle dynamics context", VSD 49(7), 2011 (air springs ~0.3-0.5 MN/m vertical,
  0.1-0.2 MN/m lateral per spring; vertical dampers 10-40 kN s/m); Manchester benchmark
  vehicle 1 (below) for the bogie masses, scaled to a metro wheel (r0 = 0.42 m).
  Secondary bounce ~1.1 Hz and primary bounce ~6 Hz, as usual for metro cars.
- :func:`manchester_params` -- Manchester benchmark vehicle 1 (Iwnicki, "Manchester
  benchmarks for rail vehicle simulation", VSD 30(3-4), 1998, 295-313): masses, inertias,
  primary/secondary stiffness and damping, 2a = 19 m, 2b = 2.56 m, r0 = 0.46 m, bump stop
  clearance 25 mm and its table. Cross-checked against an independent public transcription
  of the benchmark tables; numbers not in those tables (damper series stiffness, rod
  stiffness) are marked as our choice.
- :func:`beam_params` -- the seed's simplified vehicle (9.2) with the beam car body
  (b 2.5 m, h 0.4 m, t 35 mm, L 19.70 m): metro bogies, air springs seated at the beam's
  underside on rigid arms.

Registry: :data:`VEHICLES` maps a vehicle name to ``(params factory, car-body name)``;
:func:`vehicle_params` returns both.
"""

from __future__ import annotations

from railflex.errors import InputError
from railflex.mjcf.vehicle import PrimaryParams, RigidBodyParams, SecondaryParams, VehicleParams

__all__ = ["metro_params", "manchester_params", "beam_params", "VEHICLES", "vehicle_names", "vehicle_params"]

# Manchester benchmark bump-stop table: force (N) beyond 25 mm clearance (Iwnicki 1998, vehicle 1)
_MB_PEN = (0.0, 0.005, 0.010, 0.015, 0.020, 0.025, 0.030, 0.035, 0.040)
_MB_FORCE = (0.0, 600.0, 1760.0, 3730.0, 6870.0, 11580.0, 17170.0, 29200.0, 230000.0)


def manchester_params() -> VehicleParams:
    """Manchester benchmark vehicle 1 (rigid car body), Iwnicki 1998."""
    return VehicleParams(
        name="manchester-vehicle1",
        carbody=RigidBodyParams(mass=32000.0, inertia=(56800.0, 1970000.0, 1970000.0), com_height=1.8),
        carbody_frame_height=1.8,
        bogie=RigidBodyParams(mass=2615.0, inertia=(1722.0, 1476.0, 3067.0), com_height=0.6),
        wheelset=RigidBodyParams(mass=1813.0, inertia=(1120.0, 112.0, 1120.0), com_height=0.46),
        bogie_semi_spacing=9.5,
        wheelbase_semi=1.28,
        wheel_radius=0.46,
        primary=PrimaryParams(stiffness=(31.391e6, 3.884e6, 1.22e6), damping=(15e3, 2e3, 4e3), lateral_semi_spacing=1.0),
        secondary=SecondaryParams(
            air_spring_stiffness=(160e3, 160e3, 430e3),
            air_spring_damping=(0.0, 0.0, 0.0),
            lateral_semi_spacing=1.0,
            air_spring_height=0.8275,
            vertical_damping=20e3,
            vertical_damper_series_stiffness=20e6,  # our choice: stiff end bushes
            vertical_damper_semi_spacing=1.0,
            lateral_damping=2 * 32e3,  # 32 kN s/m per side, one damper of twice that per bogie
            lateral_damper_series_stiffness=20e6,  # our choice
            bumpstop_clearance=0.025,
            bumpstop_penetration=_MB_PEN,
            bumpstop_force=_MB_FORCE,
            anti_roll_stiffness=940e3,
            anti_roll_lever=1.0,
            anti_roll_semi_spacing=1.0,
            traction_rod_stiffness=5e6,  # our choice: benchmark gives only kx of the secondary
            traction_rod_damping=0.0,
            traction_rod_length=1.0,
            air_spring_rot_stiffness=(10.5e3, 10.5e3, 0.0),  # secondary bending stiffness per side
        ),
        sources=(
            "Iwnicki S. (1998) Manchester benchmarks for rail vehicle simulation, VSD 30(3-4):295-313, vehicle 1",
        ),
    )


def metro_params() -> VehicleParams:
    """Metro vehicle of the seed's class (ch. 9.3); see the module docstring for sources."""
    return VehicleParams(
        name="metro-vehicle",
        # inertia about the CoM and CoM height of load_body("metro-carbody") (railflex.carbody)
        carbody=RigidBodyParams(mass=26158.0, inertia=(5.16e4, 9.61e5, 9.67e5), com_height=1.668),
        carbody_frame_height=1.10,  # underframe / floor level above rail (metro: ~1.1 m)
        bogie=RigidBodyParams(mass=2600.0, inertia=(1700.0, 1500.0, 3000.0), com_height=0.55),
        wheelset=RigidBodyParams(mass=1400.0, inertia=(750.0, 80.0, 750.0), com_height=0.42),
        bogie_semi_spacing=6.3,
        wheelbase_semi=1.0,
        wheel_radius=0.42,
        # longitudinal/lateral damping: hysteresis of the rubber-metal primary elements (our choice)
        primary=PrimaryParams(stiffness=(10e6, 5e6, 1.1e6), damping=(5e3, 5e3, 6e3), lateral_semi_spacing=1.0),
        secondary=SecondaryParams(
            air_spring_stiffness=(150e3, 150e3, 350e3),
            air_spring_damping=(0.0, 0.0, 0.0),
            lateral_semi_spacing=1.0,
            air_spring_height=1.10,  # seats on the underframe (the FE body's spring nodes at z = 0)
            vertical_damping=25e3,
            vertical_damper_series_stiffness=10e6,
            vertical_damper_semi_spacing=1.0,
            lateral_damping=30e3,
            lateral_damper_series_stiffness=10e6,
            bumpstop_clearance=0.03,
            bumpstop_penetration=(0.0, 0.01, 0.02, 0.03),
            bumpstop_force=(0.0, 2.0e3, 8.0e3, 40.0e3),
            # solid steel torsion bar, d = 60 mm, 2.0 m between the arms: k_t = G pi d^4 / (32 L)
            # = 79.3e9 * pi * 0.06^4 / 64 = 5.04e4 N m/rad; with 0.5 m arms and links at +-1.25 m
            # the roll stiffness per bogie is k_t (2 * 1.25 / 0.5)^2 = 1.26 MN m/rad (the
            # earlier 1.5e6 N m/rad would be a 140 mm bar, 37.5 MN m/rad of roll stiffness)
            anti_roll_stiffness=5.04e4,
            anti_roll_lever=0.5,
            anti_roll_semi_spacing=1.25,
            traction_rod_stiffness=5e6,
            traction_rod_damping=5e3,
            traction_rod_length=0.8,
        ),
        sources=(
            "car-body mass 26158 kg: seed ch. 7.4",
            "suspension values typical of metro bogies: Iwnicki (ed.) Handbook of Railway Vehicle Dynamics, CRC 2006, ch. 4;"
            " Bruni et al. VSD 49(7) 2011",
            "bogie/wheelset masses of the Manchester benchmark vehicle 1 class, scaled to r0 = 0.42 m",
        ),
    )


def beam_params() -> VehicleParams:
    """The seed's simplified vehicle (9.2): beam car body on metro bogies.

    Geometry of ``load_body("beam-carbody")`` (railflex.flexbody.reference): car-body frame
    = beam axis, here 1.3 m above rail; bogie pivots at x = -+L/3 = -+6.567 m; air springs
    at y = +-1.0 m and anti-roll-bar links at +-1.2 m, both 0.2 m below the axis (beam
    underside, the body's "secondary_springs" / "anti_roll_bars" nodes); traction rods end
    at the body's "traction_rods" nodes (x_b, 0, -0.2 m). Rigid data of the steel box
    (b 2500, h 400, t 35 mm, L 19.70 m, 7850 kg/m^3): 30635 kg, inertia about the CoM.
    """
    m = metro_params()
    from dataclasses import replace

    return replace(
        m,
        name="beam-vehicle",
        carbody=RigidBodyParams(mass=30635.0, inertia=(2.046e4, 9.917e5, 1.0103e6), com_height=1.3),
        carbody_frame_height=1.3,
        bogie_semi_spacing=19.70 / 3,
        secondary=replace(m.secondary, air_spring_height=1.1, traction_rod_height=1.1, lateral_semi_spacing=1.0,
                          vertical_damper_semi_spacing=1.0, anti_roll_semi_spacing=1.2),
        sources=m.sources + ("beam car body: seed 9.2 (b 2500, h 400, t 35 mm, L 19.70 m); layout of "
                             "railflex.flexbody.reference",),
    )


VEHICLES: dict[str, tuple] = {
    "beam-vehicle": (beam_params, "beam-carbody"),
    "metro-vehicle": (metro_params, "metro-carbody"),
    "manchester-vehicle1": (manchester_params, None),
}


def vehicle_names() -> list[str]:
    return sorted(VEHICLES)


def vehicle_params(name: str) -> tuple[VehicleParams, str | None]:
    """``(params, car-body name or None)`` of a built-in vehicle."""
    try:
        factory, body = VEHICLES[name]
    except KeyError:
        raise InputError(f"vehicle name: expected one of {vehicle_names()}, got '{name}'") from None
    return factory(), body
