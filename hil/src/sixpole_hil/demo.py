"""The demo: a speed controller closes the loop over CAN around the emulated two-mass drive
for a speed step and then a load step, beside its offline prediction. The PI controller by
default; `--controller damped` adds feedback of the twist rate that damps the shaft mode.
`--profile odrive` closes the PI loop through the emulator's virtual ODrive instead, with
the third-party client odrive-can (CANSimple has no load torque: the speed step only).
`--profile cia402` closes the same loop through CANopen: the emulator impersonates a CiA 402
servo drive and the PyPI `canopen` package is the master (cyclic synchronous torque on
SYNC, with the EDS that `sixpole-emu eds` exports).

    python -m sixpole_hil.demo --build build --config examples/two-mass.yaml --out out/demo.png

It needs a vcan interface (run it under scripts/vcan-run; scripts/demo does all of it).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from sixpole_hil.controllers import PiSpeedController
from sixpole_hil.controllers.damped import ActiveDampingController
from sixpole_hil.emulator import start_emulator
from sixpole_hil.errors import SixpoleError
from sixpole_hil.loop import Profile, run_closed_loop
from sixpole_hil.metrics import summarise
from sixpole_hil.odrive import OdriveStepper, odrive_config
from sixpole_hil.offline import OfflinePlant
from sixpole_hil.plant import read_plant
from sixpole_hil.plot import plot_trace, save

CIA402_NODE = 1


def cia402_config(plant_path: Path, tmp: Path, channel: str, rated_nm: float) -> Path:
    """The plant of `plant_path` as a CiA 402 drive at node 1 whose rated torque is the
    torque limit (so 1000 per mille is the largest command)."""
    plant = plant_path.read_text().split("\ncan:\n", 1)[0].rstrip("\n")
    path = tmp / "cia402.yaml"
    path.write_text(
        f"{plant}\ncan:\n  interface: {channel}\n  profile: cia402\n"
        f"  node_id: {CIA402_NODE}\n  rated_torque: {rated_nm!r}\n  heartbeat_ms: 0\n"
    )
    return path


def export_eds(build: Path, config: Path) -> str:
    proc = subprocess.run(
        [str(build / "bin" / "sixpole-emu"), "eds", str(config)],
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        raise SixpoleError(f"sixpole-emu eds {config}: {proc.stderr.strip()}")
    return proc.stdout


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m sixpole_hil.demo",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--build", type=Path, default=Path("build"), help="CMake build directory")
    p.add_argument("--config", type=Path, default=Path("examples/two-mass.yaml"))
    p.add_argument("--channel", default="vcan0")
    p.add_argument("--out", type=Path, default=Path("out/demo.png"), help="PNG to write")
    p.add_argument("--setpoint", type=float, default=50.0, help="speed step, rad/s")
    p.add_argument("--load", type=float, default=-5.0, help="load torque step, N m")
    p.add_argument("--torque-limit", type=float, default=10.0, help="N m")
    p.add_argument("--bandwidth", type=float, default=40.0, help="speed loop crossover, rad/s")
    p.add_argument(
        "--controller",
        choices=("pi", "damped"),
        default="pi",
        help="pi (default), or damped: PI plus twist-rate feedback for the shaft mode",
    )
    p.add_argument(
        "--zeta", type=float, default=0.5, help="shaft-mode damping ratio for --controller damped"
    )
    p.add_argument(
        "--profile",
        choices=("native", "odrive", "cia402"),
        default="native",
        help="native (default): sixpole's own protocol; odrive: the PI loop through odrive-can "
        "and the ODrive profile; cia402: a CANopen CiA 402 drive driven by the canopen package",
    )
    args = p.parse_args(argv)
    odrive = args.profile == "odrive"
    if odrive and args.controller != "pi":
        p.error("--profile odrive runs the PI controller (the damped one needs the twist rate)")

    try:
        plant = read_plant(args.config)
        profile = Profile(
            duration_s=1.0,
            step_s=plant.step_s,
            setpoint_rad_s=args.setpoint,
            setpoint_at_s=0.02,
            load_nm=0.0 if odrive else args.load,
            load_at_s=0.5,
            load_mass=plant.n,
        )
        inertia = sum(m.inertia for m in plant.masses)

        def controller() -> PiSpeedController | ActiveDampingController:
            pi = PiSpeedController.tuned(inertia, args.bandwidth, plant.step_s, args.torque_limit)
            if args.controller == "damped":
                return ActiveDampingController.for_plant(plant, pi, args.zeta)
            return pi

        with tempfile.TemporaryDirectory(prefix="sixpole-demo-") as tmp:
            config = args.config
            if odrive:
                config = odrive_config(
                    args.config,
                    Path(tmp) / "odrive.yaml",
                    torque_limit_nm=args.torque_limit,
                    channel=args.channel,
                )
            elif args.profile == "cia402":
                config = cia402_config(args.config, Path(tmp), args.channel, args.torque_limit)
            emu = start_emulator(
                args.build / "bin" / "sixpole-emu",
                config,
                mode="lockstep",
                channel=args.channel,
                stats_path=Path(tmp) / "stats.json",
            )
            try:
                if odrive:
                    with OdriveStepper(args.channel, 0, n_masses=plant.n) as axis:
                        trace = run_closed_loop(axis, controller(), profile)
                elif args.profile == "cia402":
                    # canopen is an extra (hil[test]); only this profile needs it.
                    from sixpole_hil.canopen_drive import Cia402Drive

                    eds = Path(tmp) / "drive.eds"
                    eds.write_text(export_eds(args.build, config))
                    with Cia402Drive(
                        eds,
                        node_id=CIA402_NODE,
                        channel=args.channel,
                        rated_torque_nm=args.torque_limit,
                        n_masses=plant.n,
                    ) as drive:
                        trace = run_closed_loop(drive, controller(), profile)
                else:
                    with emu.client() as client:
                        client.reset()
                        trace = run_closed_loop(client, controller(), profile)
            finally:
                stats = emu.stop()
        # The drive profiles have no native outputs (ODrive's DBC is ODrive's, a CiA 402
        # drive has an EDS instead): predict with the plant alone.
        native = args.profile == "native"
        offline_plant = OfflinePlant(plant, emu.dbc) if native else OfflinePlant(plant)
        offline = run_closed_loop(offline_plant, controller(), profile)
    except SixpoleError as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 1

    name = "PI speed control" if args.controller == "pi" else "PI with active damping"
    if odrive:
        name += " through odrive-can (ODrive profile)"
    summary = summarise(trace, plant, profile)
    dev = float(np.nanmax(np.abs(trace.speeds[:, 0] - offline.speeds[:, 0])))
    over = "CANopen CiA 402 (canopen master)" if args.profile == "cia402" else "CAN"
    print(
        f"sixpole demo: {plant.path}, {name} over {over} ({args.channel}, lockstep), "
        f"{profile.n_steps} steps of {1e3 * plant.step_s:g} ms"
    )
    load_text = (
        "no load step (CANSimple carries none)"
        if odrive
        else f"load step {args.load:g} N m at {profile.load_at_s:g} s"
    )
    print(
        f"speed step 0 -> {args.setpoint:g} rad/s at {profile.setpoint_at_s:g} s, "
        f"{load_text}, torque limit {args.torque_limit:g} N m"
    )
    print(summary.text())
    print(f"offline prediction:  largest speed difference {dev:.2e} rad/s")
    print(
        f"emulator:          {stats.get('steps')} steps, {stats.get('frames_in')} frames in, "
        f"{stats.get('frames_out')} out, rejected {sum(stats.get('rejected', {}).values())}"
    )
    hz = summary.resonance.frequency_hz if summary.resonance else None
    title = (
        f"{plant.path.name if plant.path else 'plant'}: {name} over CAN, "
        f"speed step then load step (shaft resonance {summary.model_rad_s / (2 * math.pi):.1f} Hz)"
    )
    print(f"plot:              {save(plot_trace(trace, title, offline, hz), args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
