"""Defaults that several parts share, each written once (import them; never repeat the number).

Values with units in their names; where a value comes from the seed, the section is cited.

Public names: :data:`CONTROLLER_RATE_HZ`, :data:`STRUCTURAL_DAMPING_RATIO`,
:data:`SENSOR_LOWPASS_HZ`, :data:`STATE_HIGHPASS_HZ`, :data:`STROKE_GATE_HZ`, :data:`METRO_SPEED_M_S`,
:data:`TRACK_WAVELENGTH_MIN_M`, :data:`TRACK_WAVELENGTH_MAX_M`.
"""

from __future__ import annotations

__all__ = ["CONTROLLER_RATE_HZ", "SENSOR_LOWPASS_HZ", "STATE_HIGHPASS_HZ", "STROKE_GATE_HZ", "STRUCTURAL_DAMPING_RATIO",
           "METRO_SPEED_M_S", "TRACK_WAVELENGTH_MIN_M", "TRACK_WAVELENGTH_MAX_M"]

#: Hz, sampling rate of the runtime controllers (seed 9.3.4: the controller runs at 1 kHz).
CONTROLLER_RATE_HZ = 1000.0

#: Hz, first-order low-pass on the strain-sensor signals of the runtime controller (seed 9.3.4).
SENSOR_LOWPASS_HZ = 190.0

#: Hz, high-pass on the reconstructed modal states of the runtime controller (seed 9.3.4).
STATE_HIGHPASS_HZ = 1.675

#: Hz, corner of the first-order gate through which the stroke limit acts on commands that pass
#: no output low-pass of their own (railflex.control.runtime: dynamic output feedback, FMU
#: controllers, a runtime controller built without one): far below the stacks' own frequency
#: response modes (420-480 Hz on the metro car body), which a cut straight to 0 V excites into a
#: relay limit cycle, and fast enough to stop a stack within a few periods.
STROKE_GATE_HZ = 25.0

#: Modal damping ratio of the car-body structure (seed 2.32: 2 % for every elastic mode).
STRUCTURAL_DAMPING_RATIO = 0.02

#: m/s, the metro vehicle's speed in the seed's studies (80 km/h, seed 10.3; 22.22 as the seed
#: rounds it).
METRO_SPEED_M_S = 22.22

#: m, the band of track-irregularity wavelengths synthesised and analysed (ERRI B176 spectra
#: are quoted over roughly 1-150 m; the shortest wavelength sets the mid-car band balance, see
#: railflex.scenarios.metro_ride).
TRACK_WAVELENGTH_MIN_M = 1.0
TRACK_WAVELENGTH_MAX_M = 150.0
