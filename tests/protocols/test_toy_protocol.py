"""Adding a protocol is one module and one registry line.

The toy protocol (tests/protocols/toy_protocol.py) is a module of the test tree; the one
line is `PROTOCOL_MODULES["toy"] = ...` (monkeypatched here, as the registry's own line
would be). With nothing else touched it is offered by the command line (`rig run toy`),
the Python API, the window's run panel and form, the catalogue, and `rig show`, which
draws its own figure; its table is written by the engine from its own event.
"""

from __future__ import annotations

import json
import os

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import pytest

import rig
from rig.cli import main
from rig.protocols.registry import PROTOCOL_MODULES
from rig.runfile.catalogue import catalogue


@pytest.fixture
def toy(monkeypatch):
    monkeypatch.setitem(PROTOCOL_MODULES, "toy", "tests.protocols.toy_protocol")


def test_the_command_line_runs_it_with_its_declared_options(toy, tmp_path, capsys):
    code = main(["run", "toy", "--pressure", "2kPa", "--hold", "0.4s", "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "held 2.0" in out  # its summary
    (path,) = tmp_path.glob("toy-*.h5")
    assert path.with_suffix(".png").stat().st_size > 5_000  # its figure, drawn by the CLI
    with rig.open_run(path) as f:
        assert f.protocol == "toy" and f.status == "complete"
        holds = f.table("holds")  # written by the engine's recorder from HoldFinished
        assert holds["setpoint_kpa"].tolist() == [2.0]
        assert abs(holds["mean_pressure_kpa"][0] - 2.0) < 0.05
        assert f.parameters == {"pressure_kPa": 2.0, "hold_s": 0.4}


def test_a_bad_value_is_refused_with_the_declared_bounds(toy, tmp_path, capsys):
    code = main(["run", "toy", "--pressure", "20kPa", "--out", str(tmp_path)])
    assert code == 2
    assert "--pressure 20 kPa is above the maximum 10 kPa" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_the_api_runs_it_and_the_catalogue_and_show_present_it(toy, tmp_path, capsys):
    outcome = rig.run("toy", pressure="1.5 kPa", hold="0.2 s", out=tmp_path, note="toy run")
    assert outcome.status == "complete"
    assert outcome.result["setpoint_kpa"] == 1.5
    (entry,) = catalogue(tmp_path)
    assert (entry.protocol, entry.status, entry.note) == ("toy", "complete", "toy run")
    assert main(["show", str(outcome.path), "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["protocol"] == "toy" and shown["protocol_shape"] == "trace"
    assert shown["plot"].endswith("-show.png")  # the toy's own figure, found by its name


def test_the_window_offers_it_with_a_form_from_its_declarations(toy, qtbot):
    from rig.gui.run_panel import RunPanel

    panel = RunPanel()
    qtbot.addWidget(panel)
    panel.select("toy")
    assert panel.protocol_name == "toy"
    assert set(panel.form.editors) == {"pressure", "hold"}
    panel.form.editors["pressure"].setText("30 kPa")
    assert "above the maximum 10 kPa" in panel.form.errors()["pressure"]


def test_the_window_shows_its_file_with_the_panels_of_its_shape(toy, tmp_path, qtbot):
    """A trace-shaped run has no table of steps: the window shows its regulation and raw
    signals, not an empty Fig. 7 panel, and not a scan's line and image."""
    from rig.gui.window import RigWindow

    outcome = rig.run("toy", pressure="1 kPa", hold="0.2 s", out=tmp_path)
    w = RigWindow(runs_dir=tmp_path, pace="fast")
    qtbot.addWidget(w)
    w.show()
    w.open_file(outcome.path)
    qtbot.waitUntil(lambda: w.data.shape == "trace", timeout=10_000)
    assert w.trace.widget.isVisibleTo(w) and w.raw.widget.isVisibleTo(w)
    assert not w.displacement.widget.isVisibleTo(w)
    assert not w.line.widget.isVisibleTo(w) and not w.image.widget.isVisibleTo(w)
