"""Shared fixtures: the workspace, and the command line to compare against."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def cli():
    """Runs the command line (`HBCONT_XTASK`, set by `cargo xtask test`, else built here) from
    the workspace root; returns the completed process."""
    exe = os.environ.get("HBCONT_XTASK")
    if not exe:
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "xtask"], cwd=ROOT, check=True)
        exe = str(ROOT / "target" / "release" / "xtask")

    def run(*args: str, check: bool = True) -> subprocess.CompletedProcess:
        return subprocess.run(
            [exe, *args], cwd=ROOT, capture_output=True, text=True, check=check
        )

    return run


@pytest.fixture(autouse=True)
def in_root(monkeypatch):
    """Model paths in the tests are relative to the workspace root, as on the command line."""
    monkeypatch.chdir(ROOT)
