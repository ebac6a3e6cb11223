"""Shared fixtures: the repository root and the `pgpe` binary of the workspace."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def pgpe_cli():
    """Runs the workspace's `pgpe` binary (built by cargo on first use) with arguments."""
    if shutil.which("cargo") is None:
        pytest.skip("cargo is not installed: no Rust binary to compare with")

    def run(*args):
        cmd = ["cargo", "run", "-q", "-p", "pgpe-cli", "--", *map(str, args)]
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=dict(os.environ))
        assert done.returncode == 0, done.stderr
        return done.stdout

    return run
