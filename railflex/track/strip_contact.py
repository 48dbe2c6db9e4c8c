"""The strip method for non-elliptic wheel-rail contact patches (wide or conformal contact).

A patch whose undeformed gap is far from quadratic -- new S1002 on UIC60 near the
central position: 14-19 mm wide, with its load centroid millimetres from the minimum-gap
point -- is treated as strips across the rolling direction on 0.5 mm offsets about the
contact point (the table's ``strips``: the gap, rolling radius and contact angle there;
+-18 mm, within the patch's own zone): each strip k is a line contact of half-length
a_k = kappa sqrt(2 r_k (g_lim - g_k) / cos(gamma)), elliptic pressure of peak proportional to
a_k (the pressure form of Kik and Piotrowski, "A fast, approximate method to calculate normal
load at contact between wheel and rail and creep forces during rolling", 1996/2008), load
c (g_lim - g_k) w_k, with the gap level g_lim such that the strips carry the patch's normal
force N (the Hertz one: the load-penetration law is unchanged). With c = 2 E* and kappa = 1
this is exact for a circular Hertz contact only: for a quadratic gap A x^2 + B y^2 the strips'
a/b is sqrt(B/A), not Hertz's (method ``"strip-uncorrected"``, kept selectable). The default
``"strip"`` corrects it in the way of ANALYN (Sichani, Enblom and Berg, "A novel method to
model wheel-rail normal contact in vehicle dynamics simulation", Vehicle System Dynamics 52,
2014: the interpenetration-based patch corrected so that an elliptic gap gives Hertz's
semi-axes): c = 2 E* c_H(B/A) and kappa = (a/b)_H / sqrt(B/A), both from Hertz's solution
(:func:`creep_coefficients`, columns 4-6), with B the patch's own effective lateral curvature
B = g_lim / b_e^2, b_e = 3 sum_k (g_lim - g_k) w_k / (4 g_lim) -- B itself for a quadratic gap,
so the strips reproduce the Hertz ellipse there --, found by a fixed-point iteration from the
table's curvature at the contact point. The tangential problem is FASTSIM on the strips with
each strip's own rigid slip: longitudinal creepage from its own rolling radius,
xi_x - Omega (r_k - RAD) / V, spin from its own contact angle, and flexibilities of the
equivalent ellipse (longest strip, half the width; Kalker's coefficients for that ratio); the
strips' normal forces act along their own normals. Saturation is FASTSIM's
(``saturation="none"``: linear). Checked against Hertz and Kalker's linear theory on a quadratic
gap (B/A = 1.53: F_x +0.25 %, F_y +0.8 %, half width -0.5 %; uncorrected +5.7 / +5.9 / +9 %)
and against a half-space normal solution (Kalker's NORM principle, Love's influence
coefficients) with FASTSIM on its patch (tests/test_track_strip_contact.py): longitudinal
force at 0 / 0.5 / 1 / 2 / 3 mm lateral displacement of new S1002/UIC60 +14 / +15 / +21 /
+6.2 / -3.2 % of that reference (uncorrected -58 / +13 / +22 / +18 / +15 %; Hertz wrong sign /
+102 / +44 / +7.8 / -2.4 %); widths 20.0 / 19.0 / 13.0 / 6.5 / 6.5 mm against 19.0 / 18.5 /
17.0 / 9.5 / 6.5 (Hertz ellipse 17.7 / 5.5 / 5.6 / 5.8 / 6.1).
Hertz validity index (output ``patch_index``, strip method only, -1
otherwise): max(|b_strip / b_Hertz - 1|, |load centroid offset| / b_Hertz); above 0.3 the
patch is outside the Hertz assumptions (measured: Hertz width 39-70 % off or the force of the
wrong sign there, index 0.34-2.4 at 0-1 mm; 0.06-0.12 at 2-3 mm, where Hertz's F_x is within
8 %). Output ``patch_half_width``: b of the Hertz
ellipse or half the strip patch's width.

Its compiled part (``_strip_lookup``, ``_strip_patch``) is in
:mod:`railflex.track.contact_kernel`; here are the table data and coefficient helpers.
"""

from __future__ import annotations

import numpy as np

from railflex.track.contact_geometry import ContactTable

__all__ = ["strip_data", "creep_coefficients"]

def strip_data(table: ContactTable) -> np.ndarray:
    """The table's strip data for the kernel ((2, nu, nr, 3 n); a (1, 1, 1, 1) placeholder for a
    table without strips: the strip method then falls back to Hertz)."""
    if table.strips is None:
        return np.zeros((1, 1, 1, 1))
    return np.ascontiguousarray(table.strips)


def creep_coefficients(poisson: float) -> np.ndarray:
    """The kernel's strip-method coefficients ((n, 7)): Kalker's c11, c22, c23 against ln(a/b)
    for ``poisson`` (columns 0-3: ln(a/b), c11, c22, c23; the equivalent ellipse) and Hertz's
    solution for a gap A x^2 + B y^2 against ln(B/A) (columns 4-6: ln(B/A), (a/b) / sqrt(B/A),
    3 N / (8 E* B b^3); the corrections of the strips' half-lengths and load stiffness)."""
    from railflex.track.hertz import hertz_ellipse, kalker_coefficients

    lg = np.linspace(np.log(0.1), np.log(10.0), 41)
    c11, c22, c23, _ = kalker_coefficients(np.exp(lg), poisson)
    beta = np.exp(np.linspace(np.log(0.01), np.log(100.0), 41))
    kap, cl = np.empty(beta.size), np.empty(beta.size)
    for i, bta in enumerate(beta):  # unit load and E*: both columns are ratio-only
        a, b, _, _ = hertz_ellipse(1.0, float(bta), 1.0, e_star=1.0)
        kap[i] = a / b / np.sqrt(bta)
        cl[i] = 3.0 / (8.0 * bta * b ** 3)
    return np.ascontiguousarray(np.column_stack([lg, c11, c22, c23, np.log(beta), kap, cl]))
