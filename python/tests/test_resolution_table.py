"""scripts/resolution-table against scores computed by hand on a results file written here."""
import csv
import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "resolution-table"
FIELDS = ["experiment", "types", "instances", "hidden", "environment", "norm", "beta",
          "iteration", "normalized_cost"]


def write_sweep(path, costs):
    """costs[(types, instances, norm)] = per-environment lists of costs at iterations 0, 1, 2."""
    path.mkdir()
    (path / "config.toml").write_text("waypoints = 31\niterations = 2\n")
    with open(path / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        w.writeheader()
        for (k, m, norm), environments in costs.items():
            for e, series in enumerate(environments):
                for it, c in enumerate(series):
                    w.writerow(dict(experiment="sim", types=k, instances=m, hidden=0,
                                    environment=e, norm=norm, beta=3.0 if norm == "a" else 10.0,
                                    iteration=it, normalized_cost=c))
        # Rows the table must ignore: hidden types, the study analogue.
        w.writerow(dict(experiment="sim", types=1, instances=1, hidden=1, environment=0,
                        norm="a", beta=3.0, iteration=1, normalized_cost=99.0))
        w.writerow(dict(experiment="study", types=1, instances=1, hidden=0, environment=0,
                        norm="a", beta=3.0, iteration=1, normalized_cost=99.0))


def test_scores_wins_and_ties_by_hand(tmp_path):
    # Three environments per cell: the medians at iterations 1 and 2 are the middle values.
    write_sweep(tmp_path / "r", {
        (1, 1, "a"): [[1, 0.2, 0.1], [1, 0.4, 0.3], [1, 0.9, 0.0]],   # medians 0.4, 0.1
        (1, 1, "b"): [[1, 0.5, 0.2], [1, 0.6, 0.2], [1, 0.1, 0.2]],   # medians 0.5, 0.2
        (3, 2, "a"): [[1, 0.3, 0.3], [1, 0.3, 0.3], [1, 0.3, 0.3]],   # medians 0.3, 0.3
        (3, 2, "b"): [[1, 0.2, 0.4], [1, 0.2, 0.4], [1, 0.2, 0.4]],   # medians 0.2, 0.4: a tie
    })
    out = subprocess.run([sys.executable, SCRIPT, tmp_path / "r"], capture_output=True,
                         text=True, check=True).stdout
    # a: cell scores 0.25 and 0.3, mean 0.275; finals 0.1 and 0.3, mean 0.2; lowest in both.
    # b: cell scores 0.35 and 0.3, mean 0.325; finals 0.2 and 0.4, mean 0.3; lowest in one.
    assert "n = 31" in out
    assert "a          beta        3  score 0.2750  final 0.2000  lowest in 2 cells" in out, out
    assert "b          beta       10  score 0.3250  final 0.3000  lowest in 1 cells" in out, out
    cells = subprocess.run([sys.executable, SCRIPT, tmp_path / "r", "--cells"],
                           capture_output=True, text=True, check=True).stdout
    assert "| 3 x 2 | a, b 0.3000 |" in cells, cells
