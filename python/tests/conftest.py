"""Fixtures shared by the tests: the repository, the `amend` binary, the study scene."""

import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import amend

REPO = pathlib.Path(__file__).resolve().parents[2]

# The study task of README.md: the cup low, over the table, away from the laptop.
STUDY_WEIGHTS = {"table": 8.0, "over_table": 4.0, "laptop": 20.0}
# A configuration of the JACO2 inside its limits (README.md's `amend fk` example).
Q = [0.5, 2.9, 0.3, 1.3, -2.0, 2.5, 0.7]


@pytest.fixture(scope="session")
def amend_bin(pytestconfig):
    """The command line: $AMEND_BIN (scripts/test passes the binary `cargo test` just built),
    else target/debug/amend, built first if missing."""
    given = os.environ.get("AMEND_BIN")
    if given:
        return given
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    binary = target / "debug" / "amend"
    if not binary.exists():
        # A debug build of the workspace takes minutes on a fresh checkout: say so, rather than
        # seem to hang (set AMEND_BIN to use a binary that exists).
        capture = pytestconfig.pluginmanager.getplugin("capturemanager")
        with capture.global_and_fixture_disabled():
            print(f"\nbuilding {binary} for the tests that run the command line (cargo build: "
                  "minutes on a fresh checkout; AMEND_BIN=path uses a built one) ...",
                  file=sys.stderr, flush=True)
        subprocess.run(["cargo", "build", "-q", "--bin", "amend"], cwd=REPO, check=True)
    return str(binary)


@pytest.fixture(scope="session")
def run_amend(amend_bin):
    """Runs `amend ARGS...` and returns its stdout parsed as JSON."""

    def run(*args, stdin=None):
        out = subprocess.run(
            [amend_bin, *args], input=stdin, capture_output=True, text=True, cwd=REPO
        )
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    return run


@pytest.fixture(scope="session")
def scene():
    return amend.Scene.builtin("study-wide")


@pytest.fixture(scope="session")
def study_plan(scene):
    return amend.plan(scene, STUDY_WEIGHTS)


@pytest.fixture()
def rng():
    return np.random.default_rng(7)
