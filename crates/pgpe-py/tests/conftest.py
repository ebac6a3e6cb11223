"""Shared fixtures: the repository root and the `pgpe` binary of the workspace."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def pgpe_cli():
    """Runs the `pgpe` binary with arguments: $PGPE_BIN if set (CI points it at the one
    it built), else the workspace's through `cargo run`."""
    binary = os.environ.get("PGPE_BIN")
    if binary:
        prefix = [str(pathlib.Path(binary).resolve())]
    elif shutil.which("cargo") is not None:
        prefix = ["cargo", "run", "-q", "-p", "pgpe-cli", "--"]
    else:
        pytest.skip("neither PGPE_BIN nor cargo: no Rust binary to compare with")

    def run(*args):
        cmd = [*prefix, *map(str, args)]
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=dict(os.environ))
        assert done.returncode == 0, done.stderr
        return done.stdout

    return run
