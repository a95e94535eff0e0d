"""Shared fixtures: the tables of every shipped scenario, and the adviser binary for cross-checks."""

import os
import pathlib
import shutil

import pytest

import adviser

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def study():
    return adviser.synthesize("burger-study")


@pytest.fixture(scope="session")
def adviser_bin():
    """The `adviser` command line (ADVISER_BIN, else the workspace's release build)."""
    path = os.environ.get("ADVISER_BIN") or str(ROOT / "target" / "release" / "adviser")
    if not pathlib.Path(path).is_file():
        if os.environ.get("ADVISER_BIN"):
            pytest.fail(f"ADVISER_BIN={path} does not exist")
        found = shutil.which("adviser")
        if not found:
            pytest.skip("no adviser binary: build it with `cargo build --release -p adviser-cli` or set ADVISER_BIN")
        path = found
    return path
