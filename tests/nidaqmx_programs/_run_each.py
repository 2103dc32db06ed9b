"""Run each nidaqmx program given, one process after another, and keep what each said.

    python _run_each.py OUT_DIR PROGRAM.py[:ARG] ...

`rig sim-daq run` starts this; the programs inherit its environment, so each is a separate
client of the one simulated device, as a lab's scripts run one after another in CI. For
each program OUT_DIR/<name>.json holds its exit status, stdout and stderr.
"""

import json
import subprocess
import sys
from pathlib import Path

out_dir = Path(sys.argv[1])
for spec in sys.argv[2:]:
    program, _, argument = spec.partition(":")
    done = subprocess.run(
        [sys.executable, program, *([argument] if argument else [])],
        capture_output=True,
        text=True,
        timeout=60,
    )
    name = Path(program).stem + (f"-{argument}" if argument else "")
    record = {"returncode": done.returncode, "stdout": done.stdout, "stderr": done.stderr}
    (out_dir / f"{name}.json").write_text(json.dumps(record))
