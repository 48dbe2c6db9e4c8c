"""``railflex list | run | report | replay`` through the real entry point."""

import json

import pytest

from railflex.cli import main


def test_list_names_every_registered_scenario(capsys):
    assert main(["list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    names = [r["name"] for r in rows]
    for name in ("cantilever", "beam-vehicle", "carbody-alone", "metro-straight", "metro-curve",
                 "occupancy", "modal-synthesis", "bounce"):
        assert name in names
    assert next(r for r in rows if r["name"] == "bounce")["available"]


def test_run_json_prints_only_the_metrics(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "bounce", "--set", "duration=3", "--set", "settle=1", "--out", str(out), "--json",
                 "--no-recording", "--no-figures"])
    assert code == 0
    stdout = capsys.readouterr().out
    metrics = json.loads(stdout)  # nothing but the JSON object
    assert metrics == json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "bounce" and set(metrics["cases"]["nominal"]["variants"]) == {"uncontrolled", "full_state"}
    assert not (out / "recording.rrd").exists() and (out / "COMPLETE").exists()


def test_run_text_then_report_and_replay(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    assert main(["run", "bounce", "--set", "duration=3", "--set", "settle=1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "recording:" in text and str(out) in text
    assert main(["report", str(out)]) == 0
    assert (out / "report.md").is_file()
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert main(["replay", str(out)]) == 0
    assert "no display" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, message",
    [
        (["--set", "suspension.mas=1"], "suspension.mas: unknown key"),
        (["--set", "duration=-2"], "duration: expected > 0.0 s"),
        (["--set", "variants=skyhook"], "variants[0]: expected one of"),
        (["--set", "duration"], "expected KEY=VALUE"),
    ],
)
def test_bad_override_fails_before_the_run(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    assert main(["run", "bounce", *args, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_bad_config_file_and_missing_recording(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[suspension]\nmass_kg = 'heavy'\n")
    assert main(["run", "bounce", "--config", str(cfg), "--out", str(tmp_path / "x")]) == 2
    assert "suspension.mass_kg: expected a number" in capsys.readouterr().err
    assert main(["replay", str(tmp_path)]) == 2
    assert main(["run", "no-such"]) == 2
    assert "scenario name: expected one of" in capsys.readouterr().err


def test_run_refuses_a_foreign_out_folder(tmp_path, capsys):
    (tmp_path / "thesis.tex").write_text("keep me")
    assert main(["run", "bounce", "--set", "duration=3", "--out", str(tmp_path), "--no-recording"]) == 2
    assert "not a railflex results folder" in capsys.readouterr().err
    assert (tmp_path / "thesis.tex").read_text() == "keep me"


def _numbers(tree, prefix=""):
    """{path: float} of every number in a metrics tree (without the run identity)."""
    out = {}
    if isinstance(tree, dict):
        for k, v in tree.items():
            if prefix == "" and k == "run":
                continue
            out.update(_numbers(v, f"{prefix}/{k}"))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out.update(_numbers(v, f"{prefix}/{i}"))
    elif isinstance(tree, (int, float)) and not isinstance(tree, bool):
        out[prefix] = float(tree)
    return out


def test_run_engine_native_gives_the_reference_metrics_and_says_so(tmp_path, capsys):
    args = ["run", "carbody-alone", "--set", "duration=1.0", "--set", "settle=0.2", "--set", 'cases=["bending"]',
            "--json", "--no-recording", "--no-figures"]
    runs = {}
    for engine in ("reference", "native"):
        assert main([*args, "--out", str(tmp_path / engine), "--engine", engine]) == 0
        runs[engine] = json.loads(capsys.readouterr().out)
        assert runs[engine]["run"]["engine"] == engine
    ref, nat = _numbers(runs["reference"]), _numbers(runs["native"])
    assert ref.keys() == nat.keys() and len(ref) > 20
    scale = max(abs(v) for v in ref.values())
    for k, v in ref.items():
        assert abs(nat[k] - v) <= 1e-9 * max(abs(v), 1e-6 * scale), k


def test_run_engine_refused_before_any_folder_is_made(tmp_path, capsys):
    assert main(["run", "bounce", "--engine", "native", "--out", str(tmp_path / "b")]) == 2
    assert "reference loop only" in capsys.readouterr().err
    assert main(["run", "bounce", "--engine", "fast", "--out", str(tmp_path / "c")]) == 2
    assert "engine" in capsys.readouterr().err
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()
