"""Wheel-rail contact forces per time step: the kernel over all wheelsets (compiled code in
:mod:`railflex.track.contact_kernel`), its settings, track sampling and the creep-force helpers.

For each wheelset (a rigid body with full freedom) and each wheel (left sigma = +1, right
sigma = -1) the kernel

1. finds the wheelset's arc length s on the track (Newton projection from the previous s),
   then each wheel's own arc length s_w: the projection of the wheel's axle point
   A = x + sigma b e_axle (b = datum half distance), which under a yaw psi lies
   -+ b sin(psi) ahead of or behind the wheelset centre; the track frame at s_w (tangent t,
   lateral l to the left, normal n; cant included) and the rail irregularities at s_w are
   that wheel's;
2. places the wheel's tread datum point D = A - r0 w (w the unit vector perpendicular to the
   axle in the plane of the axle and the track normal, pointing up: -w points from the axle
   to the track);
3. expresses it in the rail profile frame: p = sigma (D.l - y_irr) - rail_offset, height
   h = D.n - z_irr, roll psi = sigma asin(e_axle . n) (rail irregularities y_irr, z_irr of that
   rail at s_w);
4. interpolates the contact table (:mod:`railflex.track.contact_geometry`) at (p, psi) for the
   tread and flange patches (both can carry load at once: two-point contact); penetration
   delta_v = -(G0 + h) + d_lead, delta_n = delta_v cos(gamma);
5. contact point on the wheel (``ContactOptions.lead``): the wheel's material point at the
   contact's axial coordinate u = sigma (b + y_w) and rolling radius RAD, at the angle theta
   about the axle where the wheel surface normal is perpendicular to the rail (contact
   locus of a yawed body of revolution on a prismatic rail): -cos(theta) w.t +
   sin(theta) g.t = (dr/du) e_axle.t with g = e_axle x w (forward) and dr/du =
   -sigma tan(gamma - psi) the wheel profile's slope at the contact. Without yaw theta = 0
   (straight below the axle); on a yawed flange (gamma ~ 70 deg) the point leads or trails
   by about RAD tan(gamma) tan(yaw) ("flange lead", Wickens, Fundamentals of Rail Vehicle
   Dynamics, 2003) and lies below the axle-plane section at the same lateral position by
   d_lead ~ RAD tan^2(gamma) yaw^2 / 2 (linear profile about the contact), which is added to
   the penetration. Stated limits: the Hertz curvatures, the contact angle and the rail
   contact position are the table's (unyawed) ones; the contact locus uses the local
   profile slope (not a search over the whole yawed surface);
6. normal force N = CH delta_n^1.5 - d_n v_n (Hertz plus a small contact damping d_n on the
   normal approach velocity of the wheel's material point, never negative; a wheelset that
   rolls without approaching the rail has v_n = 0 whatever its yaw). The damping grows
   linearly from zero at first contact to d_n at the approach ``damping_onset_m`` (10 um by
   default; a tread patch at 50 kN is about 60 um deep), so the force is continuous in the
   wheel's position: the plain Kelvin-Voigt law jumps by d_n v_n at first contact (Hunt and
   Crossley, J. Appl. Mech. 42, 1975, on that law's discontinuity at impact). Measured on
   metro-curve (track seed 2, 1 ms, flexible track): a flange-root patch came in with 8.9 kN at
   9 nm approach (v_n 0.09 m/s), the rail balance had no root there and 35 wheel samples in
   14 s went unconverged (flag 16), each after 31-63 passes of the patches;
7. creepages at that material point P (velocity of the wheel material, rail at rest):
   xi_x = v_P.e_x / V, xi_y = v_P.e_y / V, spin phi = omega.(e_x x e_y) / V (= sigma omega.e_n:
   the frame (e_x = t, e_y to the field side, e_n) is right-handed on the left wheel only) with
   V = max(|v.t|, v_min) (rolling speed, floored to avoid the singular creepage at standstill;
   these are Kalker's kinematic creepages, tested against their closed form for a yawed,
   displaced, rolling and yawing conical wheelset in tests/test_track_creepage_kinematics.py);
8. Kalker's linear forces F_x = -G a b c11 xi_x, F_y = -G a b (c22 xi_y + sqrt(ab) c23 phi)
   (a = A1 sqrt(delta_n), b = B1 sqrt(delta_n)), saturated by Polach's function (Polach 1999,
   Proc. IMechE F 213 / VSD 33 suppl.): with eps = pi |F_lin| / (4 mu N),
   |F| = 2 mu N / pi (k_a eps / (1 + (k_a eps)^2) + arctan(k_s eps)) along F_lin. With
   k_a = k_s = 1 this is the 1999 form; spin enters through the linear force (the separate
   spin term of Polach's method is not modelled: stated simplification). Option: Kalker's
   FASTSIM (:func:`fastsim_forces`) instead of Polach (``ContactOptions.saturation``);
9. adds the resultant (N e_n + F_x e_x + F_y e_y at P) to the wheelset's generalised forces.

Non-elliptic patches (``ContactOptions.method = "strip"``; the Hertz ellipse stays the fast
default): the strip method of :mod:`railflex.track.strip_contact` for wide or conformal
patches, with a Hertz validity index (output ``patch_index``; -1 with the Hertz method) and
``patch_half_width``.

Outside the table (lateral |p - p_nominal| beyond the table, roll beyond +-psi_max) the
state is clamped to the table edge, the force is computed there and a flag bit is set
(1: lateral, 2: roll, 4: penetration above ``max_penetration_m``, 8: track end; 16: the
flexible track's rail balance unconverged, below); forces are
never NaN. :class:`~railflex.track.force_element.WheelRailContact` warns on flags.

Time step: by default (``ContactOptions(normal="explicit")``) the creep and Hertz forces are
evaluated once per step. Measured with
the rigs of :mod:`railflex.track.rig` (semi-implicit Euler): a free wheelset is stable at
dt = 1 ms from 2 m/s up, a bogie at 22 m/s in R = 250 m at 1 ms; results at 0.2 ms and 1 ms
agree. On the metro vehicle (railflex.scenarios.metro_curve: flexible car body, four free
wheelsets, R 250 m at 22.22 m/s, ERRI B176 "high", irregularities faded in ahead of the
vehicle with ``WheelRailContact(fade_in_m=...)``), with each wheel's contact point at its own
axle cross-section and the flange lead, the mid-car weighted RMS over 2-14 s is 0.1456 /
0.1458 / 0.1461 m/s^2 and the 2 m sliding-mean Y/Q of wheelset 1 right 0.593 / 0.598 / 0.602,
of wheelset 3 right 0.441 / 0.439 / 0.437 at 0.125 / 0.25 / 0.5 ms. The numbers that follow
were measured before that change (contact point in the cross-section through the wheelset
centre): 0.1452 / 0.1459 / 0.1455 m/s^2 (wavelengths 1-150 m; with the earlier
37.5 MN m/rad anti-roll bars and 3-150 m: 0.0668 / 0.0676 / 0.0666, 0.0762 at 1 ms, and the
largest Y/Q 0.784 / 0.784 / 0.782 / 0.775); on perfect rails (6 s) 0.125-0.5 ms agree to 0.03 %. Not
resolved by the explicit step: impacts. A run started on irregular rails as given (the
static equilibrium is on perfect rails) puts each wheel up to 5 mm into or off its rail at
t = 0 -- Q of MN in the first step, table flags, and a car-body response that depends on the
step (see :class:`~railflex.track.force_element.WheelRailContact`, ``fade_in_m``). And the
flange chatter of the leading wheelset of bogie 2 at the end of the arc (t = 7.1-7.4 s on
metro-curve: contact lost and regained every few ms at the flange root, u = 6-7 mm, where
the contact angle rises from 0.5 to 1.23 rad within one 0.1 mm table cell): its Q peaks scatter
with the step (263 / 431 / 228 / 1159 kN at 0.125 / 0.25 / 0.5 / 1 ms, penetration flag 4 at
0.25 and 1 ms), the 2 m sliding-mean Y/Q of that wheel with them (0.540 / 0.622 / 0.542 / 0.579),
and at 1 ms also the car body's 7-15 Hz band (2x). With the softer anti-roll bars of
``metro_params`` (1.26 MN m/rad per bogie) and 1-150 m irregularities both leading outer wheels
chatter near s = 181-183 m (raw Y/Q 2-3.2 for a few ms): the 2 m sliding-mean Y/Q of wheelset 1
right was 0.669 / 0.616 / 0.652 and of wheelset 3 right 0.614 / 0.495 / 0.516 at 0.125 / 0.25 /
0.5 ms (Y/Q differences below about 10 % were not resolved; with the corrected contact the
spread is 1.5 %, see above). Irregularities beyond their sampled range hold their end values.

Trapezoidal creep step (``ContactOptions(creep_step="trapezoidal")``, the default): MuJoCo's
semi-implicit Euler keeps its velocities at the half steps, so forces taken at its velocity u
lag the step's time t_n by h/2 -- a first-order error, large for the creep forces, whose
damping is stiff (a wheelset's spin: h c / I = 2.1 at 1 ms, at the edge of the explicit
step's stability). The kernel takes the velocity-dependent forces (creep, normal damping) at
the step's mean velocity u + dv / 2 instead, linearised with their Jacobian J = dF/du (6 x 6
per wheelset; Polach's saturation by its tangent, including the normal force's share through
the normal damping; FASTSIM and the strip method by their secant): it solves
(M - h J / 2) dv = h (F_other + F) for the wheelset alone and adds J dv / 2 (M: the free
wheelset's block of MuJoCo's mass matrix; F_other: railflex's other forces, gravity and the
gyroscopic term, as the sub-stepped contact; in each sub-step with ``normal="substep"``). The
outputs stay the forces at u. Measured: the Jacobian equals central differences of the
kernel's forces within 4e-4 of its largest entry with Polach on the Hertz patches (the
secants of FASTSIM and the strip method are 23-39 % off, their linear limits not being
Kalker's coefficients: a rougher correction); a free wheelset's motion at 1 ms is two to four
times as close to a 25 us run with each law (tests/test_track_creep_step.py); on metro-curve (flexible track,
4 seeds, 14 s, uncontrolled and observer) the largest Y/Q difference at 1 ms against 0.125 ms
fell from 0.75 % to 0.33 %, and 0.125 ms itself moved by at most 0.06 %. Together with the
suspension dampers' velocity at the step's time (:func:`railflex.mjcf.kernel.mid_velocity`)
the floor Wk at 1 ms is within 0.34 % of 0.125 ms (1.03 % before).

Sub-stepped contact (``ContactOptions(normal="substep")``): most of the dynamic wheel load is
the wheelset's normal mode on the Hertz springs (180-210 Hz on the metro, excited by the
0.1 m grid of the irregularities, 222 Hz at 22 m/s, and by the flange; on perfect rails in
the curve too), which an explicit step resolves only while omega dt is small (0.15 at 0.125
ms, 1.2 at 1 ms: the mode is mistuned and Y/Q and the car body's response move by 2-4 %).
Within each MuJoCo step of length h the kernel then integrates each wheelset alone under
its full contact forces (re-evaluated at every sub-step: the pose moved by the sub-steps'
displacement, the rails' irregularities at the new arc length, the velocity for the
creepages and the damping) plus its other generalised forces held over the step (railflex's
forces already in ``qfrc_applied`` -- the element must come after them --, gravity and the
gyroscopic term omega x I omega of MuJoCo's free-joint bias), by symplectic Euler with
n = ceil(omega_max h / ``substep_omega_h``) sub-steps (omega_max: the stiffest patch's
normal frequency over the wheelset's apparent mass there; at most 64). It applies the force
that makes MuJoCo's semi-implicit step (new velocity = chord, position + h chord) land on
the sub-stepped pose, M (dx / h - u) / h - F_other, and keeps the sub-steps' end velocity as
the wheelset's velocity for the next step (MuJoCo's velocity is the chord; the state is
dropped on :meth:`~railflex.track.force_element.WheelRailContact.reset` or when MuJoCo's
velocity is not the chord it was given). Exact for MuJoCo's mass-matrix block of a free
wheelset (no children, centre of mass at its origin, no joint damping: checked at bind);
static evaluations (:meth:`~railflex.track.force_element.WheelRailContact.static_context`)
stay explicit; the outputs are the step start's. Holding the normal force alone (creep
forces explicit) was measured to destabilise the wheelsets at 1 ms, and sub-steps on a
linearised patch (geometry held) to miss the flange root (Y/Q +10-25 %). Measured on
metro-curve (regular, 14 s, uncontrolled / observer) against the explicit contact at 0.125
ms (0.0625 ms: Y/Q of wheelset 1 right -0.92 % / +0.02 %, everything else within 0.1 %):

============================  ===============  =============  ================
largest difference            explicit 0.5 ms  explicit 1 ms  sub-stepped 1 ms
============================  ===============  =============  ================
Y/Q (2 m mean), 4 wheels      0.76 %           3.62 %         0.75 %
Wk floor, 9 points            0.42 %           1.78 %         0.89 %
Wd floor (lateral), 9 points  0.12 %           0.46 %         0.23 %
============================  ===============  =============  ================

That is the shipped track seed (1). On other seeds the Y/Q of single wheels moves more with
the step (14 s, regular, uncontrolled / observer, against 0.125 ms; 0.0625 ms within 0.17 % on
seed 3), largest over seeds 2-4: explicit 0.25 ms Y/Q 0.92 % (Wk 0.16 %), explicit 0.5 ms
2.25 % (0.62 %), sub-stepped 1 ms 4.60 % (1.04 %). The leading wheelsets' wheels lift for
moments on this track even at 0.125 ms (Q < 1 kN in 34-128 of the 8 x 6000 wheel samples at
500 Hz); Y/Q is undefined there and counts as 0 in the sliding mean
(``railflex.track.safety``), so the maximum moves when a lift sample enters or leaves its
window (seed 2, explicit 0.5 ms: a single lift sample at 0.125 ms gives 0.316 against 0.323).
A 20 Hz low-pass of Y and Q before the ratio did not remove the spread (seed 3 sub-stepped
1 ms: 10.8 %), nor did a 0.025 m irregularity grid, nor averaging over the loaded samples
only. Fewer sub-steps (``substep_omega_h`` 0.5 or 0.7) kept seed 1 within 0.93 %, 0.6 and 1.0
did not (5.5 %, 11 %).

Cost: the sub-steps are full contact evaluations (4-5 per wheelset at 1 ms; the kernel ~54 us
per call for the four wheelsets against ~14 us explicit). The controlled metro vehicle on
the contact (``railflex bench``, then ``details["metro_vehicle_1ms"]``, two runs on a shared
2-core machine): 19.1-19.2x real time at 1 ms sub-stepped (52 us per step) against
13.0-17.5x at the explicit 0.5 ms (29-38 us per step).

Flexible track (``ContactOptions(track="flexible")``): under each wheel the rail head is a
massless co-running point on the track's lateral and vertical support (``rail_lateral_*``,
``rail_vertical_*``: stiffness and damping of one rail under one wheel), in series with the
Hertz contact -- the track model of the multibody rail codes' "co-running track" without
its mass (the moving-mass variant puts a rail and sleeper mass there, whose modes on the
Hertz springs lie near 500 Hz and would need the short step again). The rail's displacement
q (along the wheel's track lateral and normal; outputs ``rail_y``, ``rail_z``) shifts the
rail profile like an irregularity (p and h above), the contact's normal damping and the
creepages take the velocity relative to the moving rail, and in each step the kernel solves
the rail's force balance -F_wheel(q) - K q - C q' = 0 with q' by BDF2 from the last two
steps' q (L-stable: the rail's own relaxation, ~0.3 ms, needs no short step), by Newton
steps from the extrapolation of the last two steps, until the next step would change q' by
less than 1 um/s. The steps take the last step's Jacobian of the wheel's forces (chord
steps, one evaluation of the wheel's patches each) while they contract tenfold, the next
step predicted from the measured contraction of the last two (r |dq| / (1 - r), r = |dq| /
|dq_before|); else a Jacobian by differences at the current q (two more evaluations), kept
while its Newton steps shrink tenfold, the next step predicted from Newton's quadratic rate;
a step that raises the residual is halved (a carried Jacobian then taken afresh). Measured on
metro-curve, track seeds 1-4, 14 s: 3.7 evaluations of a wheel's patches per step at 1 ms
(a fresh Jacobian in 5 % of the steps), against 5.4 with a Jacobian by differences in every
step and one on rigid rails; 3.0 at 0.125 ms. A Jacobian simply kept from step to step
without the contraction check had lost the balance at 0.125 ms; with it no step of these
runs is unconverged, and the metrics moved by at most 2e-6 (Y/Q, floor weighted RMS;
differences of air-spring forces 2e-5). A step whose balance did not converge sets flag 16. Its cause was the
normal damping's jump at first contact (item 6 above): a patch that came in with d_n v_n had no
balance, and Newton's steps halved towards the jump for 31-63 passes. With the damping's onset,
metro-curve at 1 ms, 14 s, track seeds 1-4: 31 / 35 / 12 / 17 unconverged wheel samples of
112,000 -> 1 / 1 / 0 / 1 (a flange-only contact at 36 deg), and 0 / 0 / 0 / 0 with the carried
Jacobian. Continuous-time
evaluations (static equilibrium, linearisation) and direct kernel calls deflect the rails
quasi-statically (C = 0, the rail at rest under d_n); so does the first step of a run.
The defaults -- vertical 100 MN/m and 150 kN s/m, lateral 40 MN/m and 100 kN s/m per rail
and wheel -- stand for ballasted track: the static point stiffness of a UIC60 rail
(EI = 6.4 MN m^2 vertical, 1.1 MN m^2 lateral) on a continuous elastic (Winkler) foundation of
modulus k_f, k = 2 k_f / beta = 8 beta^3 EI with beta = (k_f / 4 EI)^(1/4) (Hetenyi, Beams on
Elastic Foundation, 1946), is 97 MN/m for k_f = 60 MN/m^2 vertically and 37 MN/m for
30 MN/m^2 laterally; the dampings put the wheelset's mode on the track (the "P2" resonance)
at about 20-30 % of critical. Set them for the track at hand. Measured (tests/test_track_flexible.py):
the static deflection is the springs-in-series one, and a wheelset's bounce follows the
linearised series model (54 Hz, 23 % damping) within 0.04 % at 20 us, 1.3 % at 0.5 ms and
4.0 % at 1 ms.

Why it matters on metro-curve: on rigid rails the leading wheelsets at flange contact are
in a self-excited oscillation at 177 Hz on the Hertz springs, driven by the flange's
friction (std of Q 14 / 18 kN on perfect track, the wheels lifting for moments on
irregular track; it does not converge away with the step: 0.0625 ms gives the same). On the
flexible track it is gone (perfect track, 0.125 ms: std 0.4 / 0.6 kN, no lift).

Per-wheel outputs (rows 2 i + 0 left, 2 i + 1 right -- left and right of the track, looking
towards increasing s, whatever the direction of the wheelset's body y axis --, columns
:data:`WHEEL_OUTPUTS`):
Q (N, along the track normal, on the wheel), Y (N, lateral force on the wheel towards the
track centre: positive when the rail pushes the wheel inwards, i.e. at flange contact), N of
the tread and flange patches, their contact angles (rad), creepages of the dominant patch,
p - p_nominal (m: the wheel's datum displacement at rail level, towards its field side), h (m),
flags, s (m: the wheel's own arc length s_w), the creep forces of the dominant patch on the
wheel along e_x and e_y (N; e_y in the contact plane towards the field side) and x_contact
(m: the dominant patch's contact point ahead of the axle point at its axial coordinate, along
t; the lead), patch_index (the dominant patch's Hertz validity index, strip method; -1 with
Hertz), patch_half_width (m) and rail_y, rail_z (m: the flexible track's rail displacement
under the wheel along the track's lateral axis, to the left, and its normal, up; 0 on rigid
rails).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railflex.errors import InputError
from railflex.track.contact_geometry import ContactTable
from railflex.track.contact_kernel import (SETT_CREEP_THETA, SETT_DAMP_ONSET, SETT_RAIL_MOVING, _contact_kernel,
                                           _fastsim)
from railflex.track.strip_contact import creep_coefficients, strip_data

__all__ = ["WHEEL_OUTPUTS", "ContactOptions", "TrackArrays", "track_arrays", "wheelset_contact",
           "fastsim_forces", "polach_forces", "table_parameters"]

WHEEL_OUTPUTS = ("Q", "Y", "N_tread", "N_flange", "gamma_tread", "gamma_flange", "xi_x", "xi_y",
                 "spin", "u", "h", "flags", "s", "F_long", "F_lat", "x_contact", "patch_index",
                 "patch_half_width", "rail_y", "rail_z")


@dataclass(frozen=True)
class ContactOptions:
    """Force-law settings.

    friction : wheel-rail friction coefficient mu (dry rail ~0.3-0.4)
    v_min_m_s : floor of the rolling speed in the creepage denominators (m/s)
    normal_damping : d_n (N s/m) on the normal approach velocity
    damping_onset_m : normal approach (m) over which the damping grows from 0 to d_n (0: the
        plain Kelvin-Voigt law, discontinuous at first contact)
    polach_ka, polach_ks : Polach reduction factors (1, 1: the 1999 form)
    saturation : "polach", "fastsim" (Kalker's simplified theory on a 12 x 12 grid; spin
        included properly; a few times slower) or "none" (pure Kalker linear, for tests)
    max_penetration_m : penetration above which the flag 4 is set (m)
    lead : True (default): the contact point of a yawed wheelset is searched on the yawed wheel
        surface (contact locus: ahead of or behind the axle, "flange lead"), with its smaller
        vertical gap; False: the point straight below the axle at the contact's axial
        coordinate (the axle-plane approximation, exact without yaw)
    method : "hertz" (default, fast): one Hertz ellipse per patch at its minimum-gap point;
        "strip": the non-elliptic patch of the interpenetration region (strip method, see
        :mod:`railflex.track.strip_contact`), for wide or conformal patches, corrected to give
        the Hertz ellipse on a quadratic gap; "strip-uncorrected": the strips without that
        correction (a/b = sqrt(B/A) on a quadratic gap)
    normal : "explicit" (default): the forces evaluated once at the step's start; "substep":
        within each time step the contact forces of a wheelset are sub-stepped with the
        wheelset's own motion (see the module docstring, "Time step"; needs the step and the
        wheelsets' inertia, which :class:`~railflex.track.force_element.WheelRailContact`
        takes from the model; a direct kernel call without them is explicit)
    substep_omega_h : the sub-steps resolve the fastest patch's normal frequency omega
        (sqrt of its Hertz stiffness over the wheelset's apparent mass) to omega h_sub <= this
    track : "rigid" (default): the rails do not move; "flexible": under each wheel the rail
        head moves laterally and vertically on the track's stiffness and damping (a massless
        co-running rail per wheel, in series with the Hertz contact; see the module docstring,
        "Flexible track"); not with ``normal="substep"``
    rail_lateral_stiffness, rail_lateral_damping : the flexible track's lateral support of one
        rail under a wheel (N/m, N s/m)
    rail_vertical_stiffness, rail_vertical_damping : its vertical support (N/m, N s/m)
    creep_step : how a time step (or each sub-step) takes the velocity-dependent forces (creep,
        normal damping): "trapezoidal" (default) at its mean velocity, by a linearised implicit
        step of each wheelset (see the module docstring, "Time step"; needs the step and the
        wheelsets' inertia, as the sub-stepped contact); "explicit" at the velocity of its start
        (MuJoCo's, half a step old)
    """

    friction: float = 0.36
    v_min_m_s: float = 1.0
    normal_damping: float = 1.0e5
    damping_onset_m: float = 1.0e-5
    polach_ka: float = 1.0
    polach_ks: float = 1.0
    saturation: str = "polach"
    max_penetration_m: float = 0.5e-3
    lead: bool = True
    method: str = "hertz"
    normal: str = "explicit"
    substep_omega_h: float = 0.3
    track: str = "rigid"
    rail_lateral_stiffness: float = 4.0e7
    rail_lateral_damping: float = 1.0e5
    rail_vertical_stiffness: float = 1.0e8
    rail_vertical_damping: float = 1.5e5
    creep_step: str = "trapezoidal"

    def __post_init__(self):
        if not (0 <= self.friction < 2):
            raise InputError(f"ContactOptions.friction: expected 0 <= mu < 2, got {self.friction}")
        if not self.v_min_m_s > 0:
            raise InputError(f"ContactOptions.v_min_m_s: expected > 0 m/s, got {self.v_min_m_s}")
        if self.saturation not in ("polach", "fastsim", "none"):
            raise InputError(f"ContactOptions.saturation: expected 'polach', 'fastsim' or 'none', got {self.saturation!r}")
        if self.method not in ("hertz", "strip", "strip-uncorrected"):
            raise InputError(f"ContactOptions.method: expected 'hertz', 'strip' or 'strip-uncorrected', got "
                             f"{self.method!r}")
        if self.normal not in ("substep", "explicit"):
            raise InputError(f"ContactOptions.normal: expected 'substep' or 'explicit', got {self.normal!r}")
        if not (0.0 < self.substep_omega_h <= 2.0):
            raise InputError(f"ContactOptions.substep_omega_h: expected 0 < omega h <= 2, got {self.substep_omega_h}")
        if self.track not in ("rigid", "flexible"):
            raise InputError(f"ContactOptions.track: expected 'rigid' or 'flexible', got {self.track!r}")
        for name in ("rail_lateral_stiffness", "rail_vertical_stiffness"):
            if not getattr(self, name) > 0:
                raise InputError(f"ContactOptions.{name}: expected > 0 N/m, got {getattr(self, name)}")
        for name in ("rail_lateral_damping", "rail_vertical_damping"):
            if not getattr(self, name) >= 0:
                raise InputError(f"ContactOptions.{name}: expected >= 0 N s/m, got {getattr(self, name)}")
        if not self.damping_onset_m >= 0:
            raise InputError(f"ContactOptions.damping_onset_m: expected >= 0 m, got {self.damping_onset_m}")
        if self.creep_step not in ("trapezoidal", "explicit"):
            raise InputError(f"ContactOptions.creep_step: expected 'trapezoidal' or 'explicit', got "
                             f"{self.creep_step!r}")
        if self.track == "flexible" and self.normal == "substep":
            raise InputError("ContactOptions.track: 'flexible' is not available with normal='substep' (the "
                             "flexible track's rail moves once per step); use normal='explicit'")

    def vector(self, *, timestep: float = 0.0, gravity=(0.0, 0.0, 0.0)) -> np.ndarray:
        """The kernel's settings; ``timestep`` (s) and ``gravity`` (m/s^2) for the sub-stepped
        normal force (timestep 0: explicit whatever ``normal`` says)."""
        theta = self.substep_omega_h if self.normal == "substep" else 0.0
        v = np.array([self.friction, self.v_min_m_s, self.normal_damping, self.polach_ka,
                         self.polach_ks, {"none": 0.0, "polach": 1.0, "fastsim": 2.0}[self.saturation],
                         self.max_penetration_m, 1.0 if self.lead else 0.0,
                         {"hertz": 0.0, "strip": 1.0, "strip-uncorrected": 2.0}[self.method], theta, float(timestep),
                         float(gravity[0]), float(gravity[1]), float(gravity[2]),
                         1.0 if self.track == "flexible" else 0.0, self.rail_lateral_stiffness,
                         self.rail_lateral_damping, self.rail_vertical_stiffness, self.rail_vertical_damping, 1.0,
                         0.5 if self.implicit_creep else 0.0, self.damping_onset_m])
        # the kernel's indices
        assert v.size == SETT_DAMP_ONSET + 1 and (SETT_CREEP_THETA, SETT_RAIL_MOVING) == (20, 19)
        return v

    @property
    def implicit_creep(self) -> bool:
        """True when the kernel takes the velocity-dependent forces at the step's (or sub-step's)
        mean velocity (``creep_step="trapezoidal"``)."""
        return self.creep_step == "trapezoidal"


@dataclass(frozen=True)
class TrackArrays:
    """Track and irregularities sampled for the kernel (uniform grids).

    track : (n, 12) columns x, y, z, heading, pitch, roll over s = k ds (n >= 2: a track geometry
        samples both ends of its positive length), then
        the cosines and sines of the three angles (cos h, sin h, cos p, sin p, cos r, sin r)
    irr : (m, 4) columns z_left, z_right, y_left, y_right over s = irr_s0 + k irr_ds
    """

    track: np.ndarray
    ds: float
    length: float
    irr: np.ndarray
    irr_s0: float
    irr_ds: float


def track_arrays(geometry, irregularities=None, *, origin_s_m: float = 0.0,
                 travel_direction: str = "+x") -> TrackArrays:
    """Sample a :class:`~railflex.track.geometry.TrackGeometry` and optional
    :class:`~railflex.track.irregularities.Irregularities` for the kernel.

    ``origin_s_m`` places the track in the world: the track point at arc length origin_s_m
    lies at the world origin with its tangent along +x (the vehicle builder puts the vehicle
    centre at the origin heading +x; choose origin_s_m inside a straight, e.g. 30 m on
    :func:`~railflex.track.geometry.seed_curve`, so the rear wheelsets are on the track).
    ``travel_direction`` "-x" turns the track by 180 deg about z so that s increases towards
    world -x (the railflex vehicle frame: the vehicle travels towards -x)."""
    if travel_direction not in ("+x", "-x"):
        raise InputError(f"travel_direction: expected '+x' or '-x', got {travel_direction!r}")
    g = geometry.grid()
    s = g["s"]
    ds = float(s[1] - s[0])
    roll = -np.sign(g["kappa"]) * np.arcsin(np.clip(g["cant"] / geometry.cant_base_m, -1, 1))
    x, y, z, heading = g["x"], g["y"], g["z"], g["heading"]
    if origin_s_m != 0.0 or travel_direction == "-x":
        if not (0.0 <= origin_s_m <= s[-1]):
            raise InputError(f"origin_s_m: expected an arc length in [0, {s[-1]:.1f}] m, got {origin_s_m}")
        x0, y0, z0, h0 = (np.interp(origin_s_m, s, v) for v in (x, y, z, heading))
        if travel_direction == "-x":
            h0 -= np.pi
        c, sn = np.cos(h0), np.sin(h0)
        x, y = c * (x - x0) + sn * (y - y0), -sn * (x - x0) + c * (y - y0)
        z, heading = z - z0, heading - h0
    pitch = np.arctan(g["grade"])
    track = np.column_stack([x, y, z, heading, pitch, roll, np.cos(heading), np.sin(heading), np.cos(pitch),
                             np.sin(pitch), np.cos(roll), np.sin(roll)])
    if irregularities is None:
        irr = np.zeros((2, 4))
        s0, dsi = 0.0, max(geometry.length_m, 1.0)
    else:
        r = irregularities.rails()
        irr = np.column_stack([r["z_left"], r["z_right"], r["y_left"], r["y_right"]])
        s0 = float(irregularities.s[0])
        dsi = float(irregularities.s[1] - irregularities.s[0])
        if not np.allclose(np.diff(irregularities.s), dsi, rtol=1e-6, atol=1e-9):
            raise InputError("irregularities.s: expected a uniform grid for the contact kernel")
    return TrackArrays(np.ascontiguousarray(track), ds, float(s[-1]), np.ascontiguousarray(irr), s0, dsi)


def table_parameters(table: ContactTable) -> np.ndarray:
    """The kernel's table scalars (p0, dp, psi0, dpsi, p_nominal, rail_offset, b, r0, G, strip step, E*)."""
    from railflex.track.contact_geometry import STRIP_STEP_M

    dpsi = float(table.psi[1] - table.psi[0]) if table.psi.size > 1 else 1.0
    return np.array([table.p[0], table.p[1] - table.p[0], table.psi[0], dpsi, table.p_nominal,
                     table.rail_offset_m, table.dims.datum_half_distance_m, table.dims.nominal_radius_m,
                     table.shear_modulus, STRIP_STEP_M, table.e_star])


def wheelset_contact(table: ContactTable, track: TrackArrays, settings: ContactOptions,
                     xpos, xmat, qvel, body_ids, dof_adr, s_state, qfrc, out) -> None:
    """Add contact forces of the wheelsets ``body_ids`` to ``qfrc`` (see module docstring).

    Arrays (MuJoCo layout): xpos (nbody, 3), xmat (nbody, 9), qvel (nv,), qfrc (nv,);
    body_ids, dof_adr (nw,) int64; s_state (nw,) float arc lengths (in/out: the projection's
    start values); out (2 nw, len(WHEEL_OUTPUTS)) per-wheel outputs.
    """
    _contact_kernel(np.ascontiguousarray(table.data), strip_data(table), creep_coefficients(table.poisson),
                    table_parameters(table), track.track, track.ds,
                    track.irr, track.irr_s0, track.irr_ds, settings.vector(), xpos, xmat, qvel,
                    body_ids, dof_adr, s_state, qfrc, out, np.zeros((0, 19)), np.zeros((0, 13)), 0.0)


def fastsim_forces(a_m: float, b_m: float, xi_x: float, xi_y: float, spin_1_per_m: float, *,
                   normal_force_n: float, friction: float, shear_modulus_pa: float = 80.8e9,
                   poisson: float = 0.3, n_grid: int = 20) -> tuple[float, float]:
    """Tangential forces (F_x, F_y) in N on the wheel by FASTSIM for an ellipse a x b (m),
    creepages xi_x, xi_y (-) and spin (1/m); Kalker's coefficients for a/b and nu."""
    from railflex.track.hertz import kalker_coefficients

    if not (a_m > 0 and b_m > 0 and normal_force_n > 0):
        raise InputError("fastsim_forces: expected positive semi-axes (m) and normal force (N)")
    c11, c22, c23, _ = kalker_coefficients(a_m / b_m, poisson)
    return _fastsim(a_m, b_m, xi_x, xi_y, spin_1_per_m, normal_force_n, friction, shear_modulus_pa,
                    c11, c22, c23, int(n_grid), int(n_grid))


def polach_forces(a_m: float, b_m: float, xi_x: float, xi_y: float, spin_1_per_m: float, *,
                  normal_force_n: float, friction: float, shear_modulus_pa: float = 80.8e9,
                  poisson: float = 0.3, ka: float = 1.0, ks: float = 1.0) -> tuple[float, float]:
    """Tangential forces (F_x, F_y) in N as in the kernel: Kalker linear saturated by Polach."""
    from railflex.track.hertz import kalker_coefficients

    c11, c22, c23, _ = kalker_coefficients(a_m / b_m, poisson)
    gab = shear_modulus_pa * a_m * b_m
    fx = -gab * c11 * xi_x
    fy = -gab * (c22 * xi_y + np.sqrt(a_m * b_m) * c23 * spin_1_per_m)
    flin = float(np.hypot(fx, fy))
    if flin == 0.0:
        return 0.0, 0.0
    eps = np.pi * flin / (4.0 * friction * normal_force_n)
    f = 2.0 * friction * normal_force_n / np.pi * (ka * eps / (1 + (ka * eps) ** 2) + np.arctan(ks * eps))
    return float(fx * f / flin), float(fy * f / flin)
