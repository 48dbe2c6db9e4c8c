"""Shared test fixtures.

The body cache (built-in flexible bodies such as the metro car body) goes to ``.cache/railflex``
in the checkout unless RAILFLEX_CACHE is set: shared by the pytest-xdist workers and by later
runs, never the user's home cache.
"""

import os
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"


@pytest.fixture(scope="session", autouse=True)
def _railflex_cache(tmp_path_factory):
    if "RAILFLEX_CACHE" not in os.environ:
        os.environ["RAILFLEX_CACHE"] = str(Path(__file__).resolve().parents[1] / ".cache" / "railflex")
    yield


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The project's shared/ folder beside the checkout; tests using it skip when absent."""
    if not SHARED.is_dir():
        pytest.skip("shared/ folder not present")
    return SHARED


@pytest.fixture(scope="module")
def beam():
    """The controlled beam vehicle of beam-vehicle (observer variant), a 4 s vertical ERRI
    track input and a factory of fresh controllers: (vehicle, track input, make_controller)."""
    from railflex.mjcf.track_excitation import track_input
    from railflex.scenarios.beam_vehicle import build_design, case_vehicle, make_controller
    from railflex.scenarios.runner import resolve_config

    cfg = resolve_config("beam-vehicle")
    setup = build_design(cfg, "nominal")
    v, _ = case_vehicle(cfg, setup, "observer")
    trk, _ = track_input(spectrum=f"erri-b176-{cfg.track.level}", speed=cfg.track.speed, duration=4.0,
                         seed=cfg.seed, channels=("vertical",))
    return v, trk, (lambda: make_controller(cfg, setup, "observer", v))
