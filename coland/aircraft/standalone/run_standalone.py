"""Fly ``paper_ic_tvc_step.xml`` in JSBSim's own program (no coland code in the loop).

Usage, from anywhere::

    python -m coland.aircraft.standalone.run_standalone

It runs ``jsbsim --nohighlight --root=<coland package dir> --script=<SCRIPT>`` and prints
JSBSim's output and a one-line verdict. The exit code is JSBSim's, or 1 if the aircraft is not
airborne at the end. The ``jsbsim`` program is the one installed next to the running Python
(the PyPI ``jsbsim`` package provides it), else the first on ``PATH``.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

JSBSIM_ROOT = Path(__file__).resolve().parents[2]  # the coland/ package folder: holds aircraft/
SCRIPT = "aircraft/standalone/paper_ic_tvc_step.xml"  # relative to JSBSIM_ROOT
END_EVENT = "end of run"

_EVENT = re.compile(r"^(?P<name>.+?) \(Event \d+\) executed at time: (?P<t>\S+)\s*$")
_VALUE = re.compile(r"^\s+(?P<caption>\w+) = (?P<value>\S+)\s*$")


def find_jsbsim() -> Path | None:
    """The ``jsbsim`` program next to ``sys.executable``, else on ``PATH``, else None."""
    beside = Path(sys.executable).parent / "jsbsim"
    if beside.is_file():
        return beside
    found = shutil.which("jsbsim")
    return Path(found) if found else None


def command(jsbsim: Path | str) -> list[str]:
    """The command line that runs the standalone script with the program ``jsbsim``."""
    return [str(jsbsim), "--nohighlight", f"--root={JSBSIM_ROOT}", f"--script={SCRIPT}"]


def parse_events(output: str) -> dict[str, dict[str, float]]:
    """Values printed by the script's ``<notify>`` blocks: event name -> {caption: value}.

    Each event also gets the key ``"time_s"``, the simulation time at which it fired.
    """
    events: dict[str, dict[str, float]] = {}
    current: dict[str, float] | None = None
    for line in output.splitlines():
        if m := _EVENT.match(line):
            current = events.setdefault(m["name"], {"time_s": float(m["t"])})
        elif current is not None and (m := _VALUE.match(line)):
            current[m["caption"]] = float(m["value"])
        else:
            current = None
    return events


def main() -> int:
    """Run the script, print JSBSim's output and whether the aircraft ended airborne."""
    jsbsim = find_jsbsim()
    if jsbsim is None:
        print("no jsbsim program next to this Python or on PATH (pip install jsbsim)")
        return 2
    run = subprocess.run(command(jsbsim), capture_output=True, text=True, timeout=120,
                         check=False)
    print(run.stdout, end="")
    print(run.stderr, end="", file=sys.stderr)
    end = parse_events(run.stdout).get(END_EVENT)
    if run.returncode != 0 or end is None:
        print(f"FAILED: jsbsim exit code {run.returncode}, end-of-run event "
              f"{'seen' if end else 'not seen'}")
        return run.returncode or 1
    airborne = end["h_agl_ft"] > 0.32 / 0.3048 and end["wow"] == 0
    print(f"t = {end['time_s']:.3f} s: h_agl = {end['h_agl_ft'] * 0.3048:.1f} m, "
          f"{'airborne' if airborne else 'NOT airborne'}")
    return 0 if airborne else 1


if __name__ == "__main__":
    sys.exit(main())
