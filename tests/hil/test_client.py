"""The EmulatorClient against a real sixpole-emu on vcan: a diverged plant's NaN outputs
(raw -2^31 on the bus) read as NaN, as `sixpole-sim run` computes them, while a second,
plain python-can socket sees the raw marker; errors of the package are SixpoleErrors."""

from __future__ import annotations

import math
import subprocess
from collections.abc import Callable
from pathlib import Path

import can
import numpy as np
import pytest

from sixpole_hil.dbc import Layout
from sixpole_hil.emulator import RunningEmulator
from sixpole_hil.errors import ClientStateError, SixpoleError

Start = Callable[..., RunningEmulator]

# One mass so light, with so little friction, that one large torque command drives its
# speed to infinity: w = tau / d exceeds the double range. The next step multiplies that
# infinity by exp(-d T / I) = 0 and the state is NaN from then on; the shaft moment of a
# free mass, b (w_0 - w) with b = 0, is 0 * -inf = NaN already at step 1.
DIVERGING = """\
step: 1.0
masses:
  - {name: feather, inertia: 1.0e-300, friction: 1.0e-290}
can:
  torque_limit: 3.4e38
  send_shaft: true
  watchdog_timeout: 0
"""


def _sim(build: Path, plant: Path, torques: list[float], tmp_path: Path) -> np.ndarray:
    inp = tmp_path / "u.csv"
    inp.write_text("tau_1\n" + "".join(f"{t!r}\n" for t in torques))
    out = subprocess.run(
        [str(build / "bin" / "sixpole-sim"), "run", str(plant), "--input", str(inp)],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    ).stdout
    rows = [[float(v) for v in line.split(",")] for line in out.splitlines()[1:]]
    return np.array(rows)[: len(torques)]


def test_nan_outputs_of_a_diverged_plant_read_as_nan(
    emulator: Start, sixpole_build: Path, vcan_channel: str, tmp_path: Path
) -> None:
    config = tmp_path / "diverging.yaml"
    config.write_text(DIVERGING)
    torques = [3.0e38] * 4
    sim = _sim(sixpole_build, config, torques, tmp_path)  # t, w_1, M_1, Mc_1
    assert math.isinf(sim[1, 1]) and math.isnan(sim[2, 1]), "the plant did not diverge"

    emu = emulator(config)
    layout = Layout.from_dbc(emu.dbc)
    speed_msg = emu.dbc.get_message_by_name("OUT_SPEED_1")
    raw_speed: list[bytes] = []
    with (
        can.Bus(interface="socketcan", channel=vcan_channel) as sniffer,
        emu.client() as client,
    ):
        client.reset()
        samples = [client.step(t) for t in torques]
        while (frame := sniffer.recv(timeout=1.0)) is not None:
            if frame.arbitration_id == speed_msg.frame_id:
                raw_speed.append(bytes(frame.data))
    stats = emu.stop()

    speed = layout.by_name["SPEED_1"]
    saturated = speed.raw_limit * speed.scale
    for k, sample in enumerate(samples):
        want = sim[k, 1]
        got = sample.speeds[0]
        if math.isnan(want):
            assert math.isnan(got), f"step {k}: SPEED_1 read as {got}, the plant's is NaN"
        elif math.isinf(want):
            assert got == pytest.approx(saturated), f"step {k}: +inf saturates, got {got}"
        else:
            assert got == pytest.approx(want, abs=speed.scale)
        assert math.isnan(sample.shaft[0]) == math.isnan(sim[k, 2]), f"step {k}: SHAFT_1"
    assert [s.status.flags["saturated"] for s in samples] == [False, True, True, True]
    # What is on the wire: the invalid marker -2^31, which cantools alone reads as a number.
    assert raw_speed[2][:4] == (-(2**31)).to_bytes(4, "little", signed=True)
    assert speed_msg.decode(raw_speed[2])["SPEED_1"] == pytest.approx(-214748.3648)
    assert stats["saturations"] >= 5


def test_a_client_used_outside_with_raises_a_sixpole_error(
    emulator: Start, two_mass_path: Path
) -> None:
    emu = emulator(two_mass_path)
    client = emu.client()
    with pytest.raises(ClientStateError, match="not open") as info:
        client.step(0.0)
    assert isinstance(info.value, SixpoleError) and not isinstance(info.value, RuntimeError)
    with client:
        client.reset()
        assert client.step(0.0).step == 0
