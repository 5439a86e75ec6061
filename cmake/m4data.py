"""Build-time data of the Cortex-M4 builds (the firmware and tests/target): input sequences,
C arrays from CSV files, and generated headers captured from a host tool.

    m4data.py inputs N_MASSES ROWS          > u.csv    deterministic torques and w0
    m4data.py c-array NAME FILE.csv         > FILE.h   rows of numbers as a C array
    m4data.py capture OUT COMMAND [ARG...]             COMMAND's stdout into OUT

Build rules call these through `capture`, so no rule depends on a shell's redirection.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import subprocess
import sys


def inputs(n_masses: int, rows: int) -> list[list[float]]:
    """Torque steps on mass 1, a sine on the last mass, a slow w0: every input moves."""
    table = []
    state = 12345
    level = 0.0
    for k in range(rows):
        if k % 37 == 0:
            state = (1103515245 * state + 12345) % 2**31
            level = 2.0 * state / 2**31 - 1.0
        tau_last = 0.3 * math.sin(2.0 * math.pi * k / 53.0)
        w0 = 5.0 * math.sin(2.0 * math.pi * k / 211.0)
        row = [0.0] * n_masses
        row[0] = level
        row[-1] += tau_last
        table.append([*row, w0])
    return table


def write_inputs(n_masses: int, rows: int) -> None:
    out = csv.writer(sys.stdout, lineterminator="\n")
    out.writerow([f"tau_{i + 1}" for i in range(n_masses)] + ["w0"])
    for row in inputs(n_masses, rows):
        out.writerow([repr(v) for v in row])


def write_c_array(name: str, path: str) -> None:
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = [r for r in reader if r]
    print(f"/* {path}: {len(rows)} rows of {', '.join(header)} */")
    print(f"#define {name.upper()}_ROWS {len(rows)}")
    print(f"#define {name.upper()}_COLS {len(header)}")
    print(f"static const double {name}[{len(rows)}][{len(header)}] = {{")
    for r in rows:
        # Hexadecimal is exact: the target reads the very doubles the host printed.
        print("    {" + ", ".join(float.hex(float(v)) for v in r) + "},")
    print("};")


def capture(out: str, command: list[str]) -> int:
    """Runs command (another m4data.py subcommand when it names one) into the file out;
    the file is only written when the command succeeds, so a failed rule leaves no output."""
    if command and command[0] in ("inputs", "c-array"):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            status = main([sys.argv[0], *command])
        text = buf.getvalue()
    else:
        done = subprocess.run(command, stdout=subprocess.PIPE, text=True, check=False)
        status, text = done.returncode, done.stdout
    if status != 0:
        print(f"m4data.py: {' '.join(command)}: exit status {status}", file=sys.stderr)
        return 1
    with open(out, "w") as f:
        f.write(text)
    return 0


def main(argv: list[str]) -> int:
    if len(argv) >= 4 and argv[1] == "capture":
        return capture(argv[2], argv[3:])
    if len(argv) == 4 and argv[1] == "inputs":
        write_inputs(int(argv[2]), int(argv[3]))
        return 0
    if len(argv) == 4 and argv[1] == "c-array":
        write_c_array(argv[2], argv[3])
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
