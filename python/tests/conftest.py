"""Shared fixtures: the repository's data and the command-line binary the results are held to.

The binary is ``$GYROCOMPASS_BIN`` if set, else ``target/release/gyrocompass`` of the repository
(``$CARGO_TARGET_DIR`` respected), built with cargo when missing.
"""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "paper-campaign.csv"
VECTORS = ROOT / "testdata" / "allan-vectors"
LASERGYRO = ROOT / "testdata" / "data" / "psins-lasergyro" / "lasergyro.imu"


def _binary() -> Path:
    given = os.environ.get("GYROCOMPASS_BIN")
    if given:
        return Path(given)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    path = target / "release" / "gyrocompass"
    if not path.exists():
        subprocess.run(
            ["cargo", "build", "--release", "-q", "-p", "gyrocompass"], cwd=ROOT, check=True
        )
    return path


class Cli:
    """Runs ``gyrocompass`` and reads its JSON or its one-line error."""

    def __init__(self, path: Path):
        self.path = path

    def run(self, *args, cwd=ROOT):
        return subprocess.run(
            [str(self.path), *map(str, args)], cwd=cwd, capture_output=True, text=True
        )

    def json(self, *args, cwd=ROOT):
        r = self.run(*args, "--format", "json", cwd=cwd)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout)

    def error(self, *args, cwd=ROOT):
        """(exit code, the message without the ``gyrocompass: `` prefix)."""
        r = self.run(*args, cwd=cwd)
        assert r.returncode != 0, r.stdout
        line = r.stderr.strip()
        assert line.startswith("gyrocompass: "), line
        return r.returncode, line[len("gyrocompass: ") :]


@pytest.fixture(scope="session")
def cli() -> Cli:
    return Cli(_binary())
