"""Shared fixtures of the Python suite: the data root, the CLI, scratch files."""

import os
import subprocess
import sys

import pytest

SOURCE_DIR = os.environ.get("ROTORBENCH_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))


def data_root():
    """$ROTORBENCH_DATA_DIR if set and not empty, else the build's setting (as tests/test_data.hpp)."""
    return os.environ.get("ROTORBENCH_DATA_DIR") or os.environ.get(
        "ROTORBENCH_DEFAULT_DATA_DIR", os.path.join(SOURCE_DIR, "..", "shared", "data"))


def data_path(rel, what):
    """Path of `rel` under the data root; the calling test skips with one line when it is absent."""
    p = os.path.join(data_root(), rel)
    if not os.path.exists(p):
        pytest.skip(f"data set absent: {p} ({what}; set ROTORBENCH_DATA_DIR)")
    return p


def cli():
    exe = os.environ.get("ROTORBENCH_CLI", os.path.join(SOURCE_DIR, "build", "app", "rotorbench"))
    if not os.path.exists(exe):
        pytest.skip(f"rotorbench CLI not built: {exe}")
    return exe


def run_cli(*args):
    """The CLI's exit code, stdout and its last stderr line."""
    p = subprocess.run([cli(), *map(str, args)], capture_output=True, text=True, timeout=120)
    err = p.stderr.strip().splitlines()
    return p.returncode, p.stdout, err[-1] if err else ""


def cli_error(*args):
    """The message the CLI prints after "error: " for these arguments (it must fail)."""
    code, _, line = run_cli(*args)
    assert code != 0, f"rotorbench {' '.join(map(str, args))} succeeded"
    assert line.startswith("error: "), line
    return line[len("error: "):]


@pytest.fixture
def python():
    return sys.executable
