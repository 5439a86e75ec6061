"""Plots: what is drawn is the data of the file, and a PNG is written."""

from __future__ import annotations

import subprocess
from pathlib import Path

import can
import numpy as np

from sixpole_hil.client import dbc_from_string
from sixpole_hil.offline import OfflinePlant
from sixpole_hil.plant import read_plant
from sixpole_hil.plot import main, plot_candump, plot_freq, plot_sim, plot_transient, read_columns

REPO = Path(__file__).resolve().parents[2]
TWO_MASS = REPO / "examples" / "two-mass.yaml"


def _lines(fig: object) -> list[np.ndarray]:
    return [np.asarray(line.get_ydata()) for ax in fig.axes for line in ax.get_lines()]  # type: ignore[attr-defined]


def _png_ok(path: Path) -> None:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 20_000


def test_sim_plot_draws_the_csv_and_the_cli_writes_a_png(sixpole_sim: Path, tmp_path: Path) -> None:
    csv = tmp_path / "run.csv"
    u = tmp_path / "u.csv"
    u.write_text("tau_1\n" + "2.0\n" * 200)
    csv.write_text(
        subprocess.run(
            [str(sixpole_sim), "run", str(TWO_MASS), "--input", str(u)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )
    cols = read_columns(csv)
    drawn = _lines(plot_sim(csv))
    for name in ("w_1", "w_2", "M_2", "Mc_2"):
        assert any(np.array_equal(d, cols[name]) for d in drawn), name
    assert main(["sim", str(csv), "-o", str(tmp_path / "run.png")]) == 0
    _png_ok(tmp_path / "run.png")


def test_transient_and_freq_grids_hold_all_nine_elements(sixpole_sim: Path, tmp_path: Path) -> None:
    h = tmp_path / "h.csv"
    w = tmp_path / "w.csv"
    h.write_text(
        subprocess.run(
            [str(sixpole_sim), "transient", str(TWO_MASS), "--mass", "2"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )
    w.write_text(
        subprocess.run(
            [str(sixpole_sim), "freq", str(TWO_MASS), "--mass", "2"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )
    hc, wc = read_columns(h), read_columns(w)
    fig = plot_transient(h)
    assert len(fig.axes) == 9
    for r in range(3):
        for c in range(3):
            assert np.array_equal(
                fig.axes[3 * r + c].get_lines()[0].get_ydata(), hc[f"f_{r + 1}{c + 1}"]
            )
    drawn = _lines(plot_freq(w))
    for r in range(3):
        for c in range(3):
            with np.errstate(divide="ignore"):
                db = 20 * np.log10(np.abs(wc[f"mag_{r + 1}{c + 1}"]))
            assert any(np.array_equal(d, db) for d in drawn)
            assert any(np.array_equal(d, wc[f"phase_{r + 1}{c + 1}"]) for d in drawn)
    assert main(["transient", str(h), "-o", str(tmp_path / "h.png")]) == 0
    assert main(["freq", str(w), "-o", str(tmp_path / "w.png")]) == 0
    _png_ok(tmp_path / "h.png")
    _png_ok(tmp_path / "w.png")


def test_candump_log_is_decoded_through_the_emulator_dbc(
    sixpole_build: Path, tmp_path: Path
) -> None:
    dbc_text = subprocess.run(
        [str(sixpole_build / "bin" / "sixpole-emu"), "dbc", str(TWO_MASS)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    db = dbc_from_string(dbc_text)
    plant = read_plant(TWO_MASS)
    model = OfflinePlant(plant)
    speed_msg = db.get_message_by_name("OUT_SPEED_1")
    elastic_msg = db.get_message_by_name("OUT_ELASTIC_1")
    log = tmp_path / "emu.log"
    want_w2, want_mc2 = [], []
    with can.CanutilsLogWriter(str(log), channel="vcan0") as writer:
        for k in range(150):
            s = model.step(1.5)
            want_w2.append(s.speeds[1])
            want_mc2.append(s.elastic[1])
            for msg, values in (
                (speed_msg, {"SPEED_1": s.speeds[0], "SPEED_2": s.speeds[1]}),
                (elastic_msg, {"ELASTIC_1": 0.0, "ELASTIC_2": s.elastic[1]}),
            ):
                writer.on_message_received(
                    can.Message(
                        timestamp=1_700_000_000.0 + k * plant.step_s,
                        arbitration_id=msg.frame_id,
                        is_extended_id=False,
                        data=msg.encode(values),
                    )
                )
    drawn = _lines(plot_candump(log, db))
    assert any(np.allclose(d, want_w2, atol=1e-4) for d in drawn)
    assert any(np.allclose(d, want_mc2, atol=1e-4) for d in drawn)
    out = tmp_path / "log.png"
    assert main(["candump", str(log), "--dbc", str(tmp_path / "x.dbc"), "-o", str(out)]) == 1
    (tmp_path / "x.dbc").write_text(dbc_text)
    assert main(["candump", str(log), "--dbc", str(tmp_path / "x.dbc"), "-o", str(out)]) == 0
    _png_ok(out)
