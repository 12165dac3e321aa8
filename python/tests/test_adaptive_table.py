"""scripts/adaptive-table against issue 12's goal computed by hand on a results file written
here: adaptive's score per cell against the best fixed norm under every learner."""
import csv
import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "adaptive-table"
FIELDS = ["experiment", "types", "instances", "hidden", "environment", "norm", "learner",
          "iteration", "normalized_cost"]


def write_sweep(path, costs):
    """costs[(types, instances, learner, norm)] = per-environment costs at iterations 0, 1, 2."""
    path.mkdir()
    with open(path / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        w.writeheader()
        for (k, m, learner, norm), environments in costs.items():
            for e, series in enumerate(environments):
                for it, c in enumerate(series):
                    w.writerow(dict(experiment="sim", types=k, instances=m, hidden=0,
                                    environment=e, norm=norm, learner=learner, iteration=it,
                                    normalized_cost=c))
        # Rows the table must ignore: hidden types, the study analogue, iteration 0 (above).
        for experiment, hidden in (("sim", 1), ("study", 0)):
            w.writerow(dict(experiment=experiment, types=1, instances=1, hidden=hidden,
                            environment=0, norm="adaptive", learner="passive-aggressive",
                            iteration=1, normalized_cost=99.0))


def run(path, *args):
    return subprocess.run([sys.executable, SCRIPT, path, *args], capture_output=True,
                          text=True, check=True).stdout


def flat(v):
    """Three environments whose median is v at iterations 1 and 2."""
    return [[9, v, v], [9, v + 1, v + 1], [9, v - 1, v - 1]]


def test_goal_by_hand(tmp_path):
    g, pa = "gradient", "passive-aggressive"
    write_sweep(tmp_path / "r", {
        # Cell 1 x 1: the best fixed is velocity under the gradient (0.10), adaptive with
        # passive-aggressive 0.11: 1.10 x best, within 1.05 x 0.10 + 0.005 = 0.11 (met).
        (1, 1, g, "velocity"): flat(0.10),
        (1, 1, pa, "velocity"): flat(0.20),
        (1, 1, g, "adaptive"): flat(0.50),
        (1, 1, pa, "adaptive"): flat(0.11),
        # Cell 3 x 2: the best fixed is velocity under passive-aggressive (0.20); adaptive with
        # it 0.22 > 1.05 x 0.20 + 0.005 = 0.215 (not met); with the gradient 0.30.
        (3, 2, g, "velocity"): flat(0.40),
        (3, 2, pa, "velocity"): flat(0.20),
        (3, 2, g, "adaptive"): flat(0.30),
        (3, 2, pa, "adaptive"): flat(0.22),
    })
    out = run(tmp_path / "r", "--markdown")
    assert "| 1 x 1 | 0.1100 | 0.2000 | velocity (gradient) | 0.1000 | 1.10 | yes |" in out, out
    assert "| 3 x 2 | 0.2200 | 0.2000 | velocity (passive-aggressive) | 0.2000 | 1.10 | no |" \
        in out, out
    # Means over the cells: adaptive (pa) 0.165; velocity 0.25 (gradient), 0.20 (pa).
    assert "| mean | 0.1650 | 0.2000 |" in out, out
    assert "per-cell goal met in every cell: no" in out, out
    assert "lower on average than every fixed norm: yes" in out, out
    assert "(the best fixed on average: velocity (passive-aggressive), 0.2000)" in out, out

    # The gradient's adaptive against the gradient's fixed norms alone: 5.00 and 0.75 x best.
    same = run(tmp_path / "r", "--learner", "gradient", "--same-learner", "--markdown")
    assert "| 1 x 1 | 0.5000 | 0.1000 | velocity | 0.1000 | 5.00 | no |" in same, same
    assert "| 3 x 2 | 0.3000 | 0.4000 | velocity | 0.4000 | 0.75 | yes |" in same, same
    # Means: adaptive 0.40, velocity 0.25.
    assert "lower on average than every fixed norm: no" in same, same


def test_a_learner_the_results_lack_is_named(tmp_path):
    write_sweep(tmp_path / "r", {(1, 1, "gradient", "velocity"): flat(0.1)})
    done = subprocess.run([sys.executable, SCRIPT, tmp_path / "r", "--learner", "kalman"],
                          capture_output=True, text=True)
    assert done.returncode == 1
    assert "no rows of learner kalman" in done.stderr and "it has gradient" in done.stderr
