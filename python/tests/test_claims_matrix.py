"""scripts/claims-matrix against verdicts worked out by hand on results files written here."""
import csv
import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "scripts" / "claims-matrix"
FIELDS = ["experiment", "scene", "types", "instances", "hidden", "environment", "norm",
          "learner", "beta", "user", "iteration", "normalized_cost"]
BETA = {"euclidean": 30.0, "rbf:1": 10.0, "rbf:3": 3.0, "velocity": 3.0}


def write(path, sim, study=None):
    """sim[(types, instances, norm)] = cost at iterations 1 and 2 (one environment);
    study[(scene, norm, user)] = cost at iterations 1 and 2."""
    path.mkdir()
    (path / "config.toml").write_text("waypoints = 21\n")
    with open(path / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        w.writeheader()
        for (k, m, norm), costs in sim.items():
            for it, c in enumerate([1.0] + costs):
                w.writerow(dict(experiment="sim", scene="random", types=k, instances=m,
                                hidden=0, environment=0, norm=norm, learner="gradient",
                                beta=BETA[norm], user="largest", iteration=it,
                                normalized_cost=c))
        for (scene, norm, user), costs in (study or {}).items():
            for it, c in enumerate([1.0] + costs):
                w.writerow(dict(experiment="study", scene=scene, types=0, instances=0,
                                hidden=0, environment=0, norm=norm, learner="gradient",
                                beta=BETA[norm], user=user, iteration=it, normalized_cost=c))


def judged(path):
    out = subprocess.run([sys.executable, SCRIPT, f"v={path}"], capture_output=True,
                         text=True, check=True).stdout
    return {line.split()[0]: line.split()[1] for line in out.splitlines()[1:]}


def test_the_papers_pattern_holds(tmp_path):
    # K = 1: the wide norms (velocity, rbf:3) lower; K = 5: the narrow ones (euclidean, rbf:1)
    # lower; velocity below euclidean everywhere but the most cluttered cell (5 x 2).
    sim = {}
    for k, m in [(1, 1), (1, 2), (5, 1), (5, 2)]:
        wide, narrow = (0.1, 0.3) if k == 1 else (0.3, 0.2)
        sim[(k, m, "velocity")] = [wide, wide]
        sim[(k, m, "rbf:3")] = [wide + 0.05, wide]
        sim[(k, m, "euclidean")] = [narrow, narrow]
        sim[(k, m, "rbf:1")] = [narrow + 0.05, narrow]
    sim[(5, 1, "velocity")] = [0.15, 0.15]   # still below euclidean's 0.2 in 5 x 1
    sim[(5, 2, "velocity")] = [0.3, 0.3]     # above it in the most cluttered cell
    study = {(s, n, u): [c, c] for s in ("a", "b")
             for n, u, c in [("velocity", "largest", 0.2), ("euclidean", "largest", 0.4),
                             ("velocity", "anywhere", 0.1), ("euclidean", "anywhere", 0.3)]}
    write(tmp_path / "r", sim, study)
    assert judged(tmp_path / "r") == {"C1": "holds", "C2": "holds", "C3": "holds",
                                      "C4": "holds", "S1": "holds", "S2": "holds"}


def test_the_reverse_pattern_reverses(tmp_path):
    # Narrow lower in both K = 1 cells, by less at K = 5; velocity never lower; the study
    # the other way round in both scenes.
    sim = {}
    for k, m in [(1, 1), (1, 2), (5, 1), (5, 2)]:
        gap = 0.3 if k == 1 else 0.1
        sim[(k, m, "euclidean")] = [0.1, 0.1]
        sim[(k, m, "rbf:1")] = [0.2, 0.2]
        sim[(k, m, "velocity")] = [0.1 + gap, 0.1 + gap]
        sim[(k, m, "rbf:3")] = [0.2 + gap, 0.2 + gap]
    study = {(s, n, u): [c, c] for s in ("a", "b")
             for n, u, c in [("velocity", "largest", 0.4), ("euclidean", "largest", 0.2),
                             ("velocity", "anywhere", 0.5), ("euclidean", "anywhere", 0.3)]}
    write(tmp_path / "r", sim, study)
    v = judged(tmp_path / "r")
    assert v == {"C1": "reverses", "C2": "reverses", "C3": "reverses", "C4": "holds",
                 "S1": "reverses", "S2": "reverses"}, v


def test_without_the_study_or_tuning_it_says_so(tmp_path):
    sim = {(k, 1, n): [0.2, 0.2] for k in (1, 3) for n in ("euclidean", "velocity")}
    write(tmp_path / "r", sim)
    (tmp_path / "r" / "config.toml").write_text('learners = ["passive-aggressive"]\n')
    v = judged(tmp_path / "r")
    assert v["S1"] == v["S2"] == "n/a" and v["C4"] == "n/a", v
    # Equal scores: neither lower anywhere.
    assert v["C1"] == "mixed" and v["C3"] == "mixed", v
