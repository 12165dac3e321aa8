"""amend.run_experiment against the command line: the columns are `amend sim`'s results.csv."""

import csv
import math
import subprocess

import numpy as np
import pytest

import amend
from conftest import REPO

# A tiny study: two environments of one cell, two norms, every learner, two corrections per
# run, a two-point tuning grid, no via-point restarts, no study scenes (a few seconds).
TINY = """
seed = 11
waypoints = 11
iterations = 2
environments = 2
types = [2]
instances = [1]
norms = ["euclidean", "velocity"]
learners = ["gradient", "kalman", "one-feature", "confidence"]

[tuning]
environments = 1
beta_min = 1.0
beta_max = 100.0
beta_count = 2

[planner]
restarts = 0

[study]
enabled = false
"""


@pytest.fixture(scope="module")
def cli_rows(amend_bin, tmp_path_factory):
    """`amend sim` on TINY: the header and rows of its results.csv."""
    out = tmp_path_factory.mktemp("sim")
    config = out / "tiny.toml"
    config.write_text(TINY)
    run = subprocess.run(
        [amend_bin, "sim", "--config", str(config), "--out", str(out / "results"), "--json"],
        capture_output=True, text=True, cwd=REPO,
    )
    assert run.returncode == 0, run.stderr
    with open(out / "results" / "results.csv", newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    return header, rows, config


@pytest.fixture(scope="module")
def columns(cli_rows):
    return amend.run_experiment(cli_rows[2])


def test_columns_are_the_command_lines_results_csv(cli_rows, columns):
    header, rows, _ = cli_rows
    assert list(columns) == header
    assert rows and all(len(c) == len(rows) for c in columns.values())
    for k, name in enumerate(header):
        column = columns[name]
        cells = [row[k] for row in rows]
        if column.dtype == np.float64:
            expected = np.array([float(c) if c else math.nan for c in cells])
            np.testing.assert_allclose(column, expected, rtol=1e-12, atol=0, equal_nan=True, err_msg=name)
        elif column.dtype == np.int64:
            assert column.tolist() == [int(c) for c in cells], name
        elif column.dtype == np.bool_:
            assert column.tolist() == [c == "true" for c in cells], name
        else:
            assert column.dtype == object, name
            assert [c if c is not None else "" for c in column] == cells, name


def test_column_types(columns):
    assert columns["beta"].dtype == np.float64 and columns["iteration"].dtype == np.int64
    assert columns["plan_success"].dtype == np.bool_ and columns["norm"].dtype == object
    # Empty at iteration 0: NaN in number columns (as pandas reads the CSV), None in text ones.
    first = columns["iteration"] == 0
    assert np.isnan(columns["corrected_index"][first]).all()
    assert not np.isnan(columns["corrected_index"][~first]).any()
    kalman = (columns["learner"] == "kalman") & ~first
    assert all(isinstance(s, str) for s in columns["weight_sd"][kalman])
    assert all(s is None for s in columns["weight_sd"][~kalman])
    assert set(columns["learner"]) == {"gradient", "kalman", "one-feature", "confidence"}


def test_config_as_text_dict_and_seed(cli_rows, columns):
    text = TINY.replace("seed = 11", "seed = 5")
    from_text = amend.run_experiment(text, seed=11, threads=1)
    from_path = amend.run_experiment(str(cli_rows[2]))  # a path given as a string
    for name in columns:
        np.testing.assert_array_equal(from_text[name], columns[name], err_msg=name)
        np.testing.assert_array_equal(from_path[name], columns[name], err_msg=name)
    as_dict = {
        "seed": 11, "waypoints": 11, "iterations": 2, "environments": 1, "types": [1],
        "instances": [1], "norms": ["velocity"], "learners": ["gradient"],
        "tuning": {"beta_min": 1.0, "beta_max": 1.0, "beta_count": 1},
        "planner": {"restarts": 0}, "study": {"enabled": False},
    }
    small = amend.run_experiment(as_dict)
    assert len(small["iteration"]) == 3 and set(small["norm"]) == {"velocity"}
    assert (small["beta"] == 1.0).all()


def test_pandas_takes_the_columns(columns):
    pd = pytest.importorskip("pandas")
    frame = pd.DataFrame(columns)
    assert list(frame.columns) == list(columns) and len(frame) == len(columns["iteration"])


@pytest.mark.parametrize(
    "config, message",
    [
        ("papr", r"neither a built-in profile \(paper, quick, learners.*\) nor a file"),
        ("iterations = 0", "the config text: iterations is 0, expected a positive count"),
        ({"norms": ["manhatan"]}, "(?s)the config dict.*unknown norm 'manhatan'"),
        ({"colour": 3}, "unknown field `colour`"),
        ({"seed": object()}, "config seed is a value of type object"),
        (3, "config must be a profile name"),
    ],
)
def test_bad_configs(config, message):
    with pytest.raises(amend.AmendError, match=message):
        amend.run_experiment(config)


def test_bad_threads_and_files(tmp_path):
    with pytest.raises(amend.AmendError, match="threads is 0, expected at least 1"):
        amend.run_experiment("quick", threads=0)
    with pytest.raises(amend.AmendError, match="cannot read the experiment config"):
        amend.run_experiment(tmp_path / "missing.toml")
