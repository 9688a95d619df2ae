"""Shared fixtures: the repository's examples and the `nomsens` command to compare with."""

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
EXAMPLES = REPO / "examples"


def _cli_binary() -> Path:
    """The `nomsens` binary: $NOMSENS_CLI, else the cargo target directory's build."""
    if os.environ.get("NOMSENS_CLI"):
        return Path(os.environ["NOMSENS_CLI"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    for profile in ("debug", "release"):
        candidate = target / profile / "nomsens"
        if candidate.exists():
            return candidate
    pytest.fail(
        "no nomsens binary to compare with: build it (cargo build -p nomsens-cli --bin nomsens) "
        "or set NOMSENS_CLI",
        pytrace=False,
    )


@pytest.fixture(scope="session")
def cli():
    """Runs `nomsens ARGS…`; returns (exit code, stdout, stderr)."""
    binary = _cli_binary()

    def run(*args):
        done = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
        return done.returncode, done.stdout, done.stderr

    return run


@pytest.fixture(scope="session")
def cli_error(cli):
    """The one-line message `nomsens ARGS…` fails with, without its `nomsens: error: ` prefix."""

    def run(*args):
        code, _, stderr = cli(*args)
        assert code == 2, f"nomsens {' '.join(map(str, args))} exited with {code}: {stderr}"
        line = stderr.strip()
        prefix = "nomsens: error: "
        assert line.startswith(prefix), line
        return line[len(prefix):]

    return run


@pytest.fixture(scope="session")
def cli_report(cli, tmp_path_factory):
    """The report.json of `nomsens assess CONFIG`, per config (cached), and its directory."""
    cache = {}

    def run(config):
        config = Path(config)
        if config not in cache:
            out = tmp_path_factory.mktemp(config.stem)
            code, _, stderr = cli("assess", config, "--out", out)
            assert code == 0, stderr
            cache[config] = (json.loads((out / "report.json").read_text()), out)
        return cache[config]

    return run
