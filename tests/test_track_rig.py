"""The free-wheelset rig starts a displaced or yawed wheelset in vertical equilibrium.

Reference: statics -- at rest the contact's normal forces carry the wheelset's weight with
no roll moment, so the wheel loads neither jump nor ring at the start. With the height of a
centred wheelset and no roll, a 3 mm lateral offset put one S1002 wheel 1 mm into its rail:
291 kN at t = 0 for a 7.4 kN static wheel load.
"""

import numpy as np
import pytest

from railflex.errors import ModelError
from railflex.track import ContactOptions, WheelRailContact, default_contact_table, straight_track
from railflex.track.rig import WheelsetData, free_wheelset_rig, run, seated_pose

WEIGHT = WheelsetData().mass_kg * 9.81


@pytest.fixture(scope="module")
def setup():
    track = straight_track(150.0)
    # the creep forces at MuJoCo's velocity (creep_step 'explicit'): the first step is then the
    # initial state's accelerations alone, which statics sets to zero (the trapezoidal step adds
    # the creep's response to the sideways start within the step, a vertical 3e-6 m/s at 3 mm)
    return track, WheelRailContact("wr", ["wheelset_1"], track, table=default_contact_table(), warn=False,
                                   settings=ContactOptions(creep_step="explicit"))


@pytest.mark.parametrize("lateral_mm, yaw_mrad", [(3.0, 0.0), (3.0, 5.0), (6.0, 0.0), (0.0, 10.0), (-4.0, -5.0)])
def test_displaced_yawed_wheelset_starts_at_rest_in_equilibrium(setup, lateral_mm, yaw_mrad):
    track, contact = setup
    _, radius = contact.static_state(WEIGHT / 2)
    rig = free_wheelset_rig(track, s0=5.0, speed=0.0, radius=radius, lateral0=lateral_mm * 1e-3,
                            yaw0=yaw_mrad * 1e-3, dt=5e-4, contact=contact)
    t, qpos, qvel, out = run(rig, [contact], t_end=0.02, record_every=1)
    q = out["wr.wheels"].reshape(len(t), 2, -1)[:, :, 0]
    assert q[0].sum() == pytest.approx(WEIGHT, rel=1e-6)
    assert np.all(q[0] > 0.3 * WEIGHT)  # both wheels carry load, no wheel deep in its rail
    # equilibrium at t = 0: no vertical or roll acceleration in the first step
    dt = rig.model.opt.timestep
    assert abs(qvel[1, 2]) < 1e-4 * 9.81 * dt
    assert abs(qvel[1, 3]) < 1e-3 * 9.81 * dt
    # no start-up impact: over 20 ms the loads move by at most 6 % on the tread (the
    # wheelset starts to slide sideways under the profiles' gravitational stiffness, against
    # the creep forces of the 1 m/s speed floor, a stiff damper at this step) and by 38 % at
    # 6 mm, near the flange root, where the contact angle and that force are large -- not
    # the 40-fold load of an unseated start
    limit = 0.5 if abs(lateral_mm) > 5 else 0.1
    assert np.max(np.abs(q / q[0] - 1.0)) < limit


def test_rolling_start_has_no_impact(setup):
    track, contact = setup
    _, radius = contact.static_state(WEIGHT / 2)
    rig = free_wheelset_rig(track, s0=5.0, speed=5.0, radius=radius, lateral0=0.003, dt=5e-4, contact=contact)
    t, qpos, qvel, out = run(rig, [contact], t_end=0.05, record_every=1)
    q = out["wr.wheels"].reshape(len(t), 2, -1)[:, :, 0]
    assert q.max() < 0.6 * WEIGHT  # static wheel loads ~0.5 W (old start: 291 kN = 20 W)


def test_rig_takes_height_or_contact(setup):
    track, contact = setup
    with pytest.raises(ModelError, match="either height"):
        free_wheelset_rig(track, s0=5.0, speed=1.0, radius=0.46)
    with pytest.raises(ModelError, match="either height"):
        free_wheelset_rig(track, s0=5.0, speed=1.0, radius=0.46, height=0.46, contact=contact)
    h, roll = seated_pose(contact, s0=5.0, lateral=0.0, load_n=WEIGHT)
    assert roll == pytest.approx(0.0, abs=1e-9)
    assert h == pytest.approx(contact.static_state(WEIGHT / 2)[0], abs=1e-7)
