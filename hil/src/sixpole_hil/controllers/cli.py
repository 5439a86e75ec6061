"""The command line shared by the example controllers: close the loop over CAN against a
running sixpole-emu (started with the same plant file), in lockstep or realtime mode."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from sixpole_hil.client import EmulatorClient, dbc_from_string, load_dbc
from sixpole_hil.controllers.damped import ActiveDampingController
from sixpole_hil.controllers.pi import PiSpeedController
from sixpole_hil.errors import SixpoleError
from sixpole_hil.loop import Controller, Profile, Trace, run_closed_loop
from sixpole_hil.metrics import summarise
from sixpole_hil.plant import can_settings, read_plant


def build_parser(kind: str) -> argparse.ArgumentParser:
    what = {
        "pi": "PI speed control of the motor with anti-windup",
        "damped": "PI speed control plus active damping of the shaft resonance "
        "(feedback of motor speed minus load speed)",
    }[kind]
    p = argparse.ArgumentParser(
        prog=f"python -m sixpole_hil.controllers.{kind}",
        description=f"{what}, closing the loop over CAN against a running sixpole-emu. "
        "Start the emulator first with the same plant file, e.g. "
        "`sixpole-emu run examples/two-mass.yaml --mode lockstep`.",
    )
    p.add_argument("config", type=Path, help="plant file the emulator runs (step, masses, can)")
    p.add_argument(
        "--channel",
        default=None,
        help="SocketCAN interface (default: can.interface of the plant file, else vcan0)",
    )
    p.add_argument("--dbc", type=Path, help="DBC file (default: `sixpole-emu dbc CONFIG`)")
    p.add_argument("--emu", type=Path, help="sixpole-emu executable used for --dbc's default")
    p.add_argument(
        "--mode",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="the emulator's mode (default lockstep)",
    )
    p.add_argument("--duration", type=float, default=1.0, help="seconds of plant time (1.0)")
    p.add_argument("--setpoint", type=float, default=50.0, help="speed step, rad/s (50)")
    p.add_argument("--setpoint-at", type=float, default=0.02, help="time of the speed step, s")
    p.add_argument(
        "--load",
        type=float,
        default=-5.0,
        help="load torque step on the last mass, N m (-5: braking; 0: none)",
    )
    p.add_argument("--load-at", type=float, default=0.5, help="time of the load step, s (0.5)")
    p.add_argument(
        "--bandwidth",
        type=float,
        default=40.0,
        help="speed loop crossover, rad/s (40); sets kp and ki from the inertia",
    )
    p.add_argument("--kp", type=float, help="proportional gain, N m s/rad (overrides)")
    p.add_argument("--ki", type=float, help="integral gain, N m/rad (overrides)")
    p.add_argument("--torque-limit", type=float, default=10.0, help="N m (10)")
    if kind == "damped":
        p.add_argument(
            "--zeta",
            type=float,
            default=0.5,
            help="damping ratio aimed at for the shaft mode (0.5)",
        )
    p.add_argument("--csv", type=Path, help="write the trace as CSV")
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for a reply (2)")
    p.add_argument("-v", "--verbose", action="store_true", help="log the client's debug output")
    return p


def make_controller(kind: str, args: argparse.Namespace, plant_path: Path) -> Controller:
    plant = read_plant(plant_path)
    inertia = sum(m.inertia for m in plant.masses)
    pi = PiSpeedController.tuned(inertia, args.bandwidth, plant.step_s, args.torque_limit)
    if args.kp is not None:
        pi.kp = args.kp
    if args.ki is not None:
        pi.ki = args.ki
    if kind == "damped":
        return ActiveDampingController.for_plant(plant, pi, args.zeta)
    return pi


def run_realtime(client: EmulatorClient, controller: Controller, profile: Profile) -> Trace:
    """Realtime: the emulator steps on its clock; answer each STATUS with a command."""
    from sixpole_hil.loop import _trace

    controller.reset()
    client.drain()
    rows = []
    first = client.read_sample()
    k0 = first.step
    sample = first
    while True:
        k = sample.step - k0
        if k >= profile.n_steps:
            break
        load = profile.load(k)
        if profile.load_nm:
            client.send_torque(profile.load_mass, load)
        torque = controller.update(profile.setpoint(k + 1), sample)
        client.send_torque(1, torque)
        rows.append((profile.setpoint(k), torque, load, sample))
        sample = client.read_sample()
    return _trace(rows, profile.step_s)


def run_cli(kind: str, argv: list[str] | None = None) -> int:
    args = build_parser(kind).parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING, format="%(name)s: %(message)s"
    )
    prog = f"sixpole_hil.controllers.{kind}"
    try:
        plant = read_plant(args.config)
        channel = args.channel or can_settings(args.config).get("interface", "vcan0")
        if args.dbc is not None:
            dbc = dbc_from_string(args.dbc.read_text(), str(args.dbc))
        else:
            dbc = load_dbc(args.config, args.emu)
        controller = make_controller(kind, args, args.config)
        n = plant.n
        profile = Profile(
            duration_s=args.duration,
            step_s=plant.step_s,
            setpoint_rad_s=args.setpoint,
            setpoint_at_s=args.setpoint_at,
            load_nm=args.load,
            load_at_s=args.load_at,
            load_mass=n,
        )
        with EmulatorClient(dbc, channel, timeout_s=args.timeout) as client:
            if args.mode == "lockstep":
                client.reset()
                trace = run_closed_loop(client, controller, profile)
            else:
                trace = run_realtime(client, controller, profile)
    except (SixpoleError, OSError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 1
    if args.csv is not None:
        trace.write_csv(args.csv)
    print(summarise(trace, plant, profile).text())
    return 0
