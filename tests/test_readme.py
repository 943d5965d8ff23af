"""Every ``coland`` command the README shows runs as shown.

The commands are extracted from the README's ``sh`` blocks, in order, and run in a fresh folder
(so one can use what an earlier one wrote, as a reader following along would). The quick ones
(no flight: ``scenario``, ``trim``, ``fis``, ``--help``) run in the default suite; the ones that
fly (``run``, ``replay``, ``plot``, ``compare``, ``campaign``, ``export``) in the slow suite.
``optimize`` and ``pareto`` (hours at the sizes shown) are left to ``tests/tuning``, which runs
them small.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
COLAND = Path(sys.executable).with_name("coland")
QUICK = ("scenario", "trim", "fis", "--help")
FLYING = ("run", "replay", "plot", "compare", "campaign", "export")
LEFT_TO_TUNING_TESTS = ("optimize", "pareto")


def readme_commands() -> list[list[str]]:
    """The argument lists of every ``coland ...`` line of the README's sh blocks, in order."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    out = []
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            line = line.strip()
            if not line.startswith("coland "):
                continue
            args = shlex.split(line, comments=True)[1:]
            out.append(args)
    return out


def test_the_readme_shows_every_command_group():
    groups = {a[0] for a in readme_commands()}
    assert groups >= {*QUICK, *FLYING, *LEFT_TO_TUNING_TESTS}, groups
    unknown = groups - {*QUICK, *FLYING, *LEFT_TO_TUNING_TESTS}
    assert not unknown, f"classify these README commands in this test: {unknown}"


def _run_all(tmp_path: Path, kinds: tuple[str, ...]) -> None:
    for args in readme_commands():
        if args[0] not in kinds:
            continue
        res = subprocess.run([str(COLAND), *args], cwd=tmp_path, capture_output=True,
                             text=True, timeout=1800, check=False)
        assert res.returncode == 0, f"coland {shlex.join(args)}: exit {res.returncode}\n" \
                                    f"{res.stderr}"
        assert "Traceback" not in res.stderr


def test_the_quick_readme_commands_run_as_shown(tmp_path):
    _run_all(tmp_path, QUICK)


@pytest.mark.slow
@pytest.mark.timeout(5400)  # 500-run campaigns ~8 min each, 300-run ~5 min, on 2 cores
def test_every_readme_command_that_flies_runs_as_shown(tmp_path):
    _run_all(tmp_path, QUICK + FLYING)
