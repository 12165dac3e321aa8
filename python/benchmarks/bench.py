"""amend from Python, timed against baselines measured in the same run.

    python python/benchmarks/bench.py [--amend-bin target/release/amend] [--runs 5] [--rust]

Use a release build of the package and of the command line (docs/PERFORMANCE.md, "Python",
says how). Prints a Markdown table with the machine it ran on:

- amend.extrapolate at n = 41, D = 7, one correction, velocity norm (a pre-built Norm, and
  the name), against NumPy's dense closed form xibar = xi + G[:, S] G[S, S]^-1 (c_S - xi_S)
  (with G = A^-1 formed once, outside the timing), and with the KKT system solved per call;
- with --rust, the Rust call's own time from `amend bench extrapolate --json` (velocity,
  n = 41), and so the Python overhead per call above it;
- the per-call overhead of crossing into the extension (a 3 x 1 Euclidean extrapolation, the
  smallest real call, and an attribute read);
- amend.plan on the study task (each planner method): the median wall-clock time of single
  calls, against the median solve time the command line reports for the same plan (`amend plan
  --scene study-wide ... --json`), and the command's wall-clock time.

Rows compared in a ratio are measured in turns (a sample of each, then the next round), so
that a change of the machine's load meets both sides alike. With --runs N the whole
measurement is repeated N times (one after the other, in this process): each row shows the
best time over the runs and the spread (the slowest), and each ratio its best and its range
over the runs, each run's ratio from that run's own times.
"""

import argparse
import json
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

import amend

REPO = pathlib.Path(__file__).resolve().parents[2]
WEIGHTS = {"table": 8.0, "over_table": 4.0, "laptop": 20.0}
METHODS = ["penalty-gauss-newton", "trust-region-qp"]


def calls_for(f, seconds):
    """How many calls of f take at least `seconds` (a power of two)."""
    f()
    calls = 1
    while True:
        start = time.perf_counter()
        for _ in range(calls):
            f()
        if time.perf_counter() - start > seconds:
            return calls
        calls *= 2


def mean_time(f, calls):
    start = time.perf_counter()
    for _ in range(calls):
        f()
    return (time.perf_counter() - start) / calls


def per_call(f, min_time=0.2, repeats=7):
    """The median over `repeats` of the mean time per call, in seconds."""
    calls = calls_for(f, min_time / repeats)
    return statistics.median(mean_time(f, calls) for _ in range(repeats))


def interleaved(functions, min_time=0.2, repeats=7):
    """per_call of each of `functions`, their samples taken in turn (one of each, then the
    next round), so that a change of the machine's load meets all of them alike."""
    calls = [calls_for(f, min_time / repeats) for f in functions]
    samples = [[] for _ in functions]
    for _ in range(repeats):
        for f, n, s in zip(functions, calls, samples):
            s.append(mean_time(f, n))
    return [statistics.median(s) for s in samples]


def velocity(n):
    return 2.0 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)


def machine():
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        load = "unknown"
    return (
        f"{cpu}, {os.cpu_count()} logical cores, {platform.system()} {platform.release()}, "
        f"Python {platform.python_version()}, NumPy {np.__version__}; load average {load} (1 / 5 / 15 min)"
    )


def rust_extrapolate(amend_bin):
    """The Rust call's time (s) for velocity at n = 41, D = 7, from `amend bench extrapolate`."""
    out = subprocess.run(
        [amend_bin, "bench", "extrapolate", "--json", "--budget", "0.05"],
        capture_output=True, text=True, check=True,
    )
    for row in json.loads(out.stdout)["rows"]:
        if row["norm"] == "velocity" and row["n"] == 41 and row["dof"] == 7:
            return row["ours"]["median_ns"] * 1e-9
    raise RuntimeError("no velocity n = 41 row in `amend bench extrapolate --json`")


def measure(args):
    """One run: (rows of (what, seconds)), (ratios of (what, value))."""
    rows, ratios = [], []

    # Extrapolation at the paper's size.
    n, dof, t = 41, 7, 20
    rng = np.random.default_rng(1)
    xi = rng.normal(size=(n, dof))
    q = rng.normal(size=dof)
    a = velocity(n)
    g = np.linalg.inv(a)
    pinned = [0, t, n - 1]

    def closed_form():
        c = xi[pinned].copy()
        c[1] = q
        return xi + g[:, pinned] @ np.linalg.solve(g[np.ix_(pinned, pinned)], c - xi[pinned])

    e = np.zeros((3, n))
    e[[0, 1, 2], pinned] = 1.0
    kkt = np.block([[a, e.T], [e, np.zeros((3, 3))]])

    def kkt_solve():
        c = xi[pinned].copy()
        c[1] = q
        return np.linalg.solve(kkt, np.vstack([a @ xi, c]))[:n]

    corrections = {t: q}
    norm = amend.Norm.velocity()
    np.testing.assert_allclose(amend.extrapolate(xi, corrections, norm), closed_form(), atol=1e-12)
    ours, by_name, dense, full = interleaved(
        [
            lambda: amend.extrapolate(xi, corrections, norm),
            lambda: amend.extrapolate(xi, corrections, "velocity"),
            closed_form,
            kkt_solve,
        ]
    )
    rows += [
        ("amend.extrapolate, n = 41, D = 7, velocity (a pre-built Norm)", ours),
        ("amend.extrapolate, same, norm given as \"velocity\"", by_name),
        ("NumPy closed form, G = A^-1 formed beforehand", dense),
        ("NumPy KKT solve per call", full),
    ]
    ratios += [
        ("NumPy closed form / amend.extrapolate (goal >= 10)", dense / ours),
        ("NumPy KKT solve / amend.extrapolate", full / ours),
    ]
    if args.rust:
        rust = rust_extrapolate(args.amend_bin)
        rows.append(("the Rust call alone (`amend bench extrapolate`, velocity, n = 41, t = 13)", rust))
        rows.append(("Python overhead per call: amend.extrapolate - the Rust call (goal <= 3 µs)", ours - rust))

    # The cost of a call.
    tiny = np.zeros((3, 1))
    robot = amend.Robot.jaco2()
    euclid = amend.Norm.euclidean()
    rows += [
        ("amend.extrapolate, 3 x 1, euclidean: a call's overhead", per_call(lambda: amend.extrapolate(tiny, {1: [1.0]}, euclid))),
        ("Robot.dof (an attribute read)", per_call(lambda: robot.dof)),
        ("Robot.fk, JACO2", per_call(lambda: robot.fk([0.5, 2.9, 0.3, 1.3, -2.0, 2.5, 0.7]))),
    ]

    # Planning the study task, by each method.
    scene = amend.Scene.builtin("study-wide")
    have_cli = pathlib.Path(args.amend_bin).exists()
    if not have_cli:
        print(f"(no {args.amend_bin}: the command line's plan time is not measured)", file=sys.stderr)
    weights = ",".join(f"{k}={v}" for k, v in WEIGHTS.items())
    for method in METHODS:
        plans = [amend.plan(scene, WEIGHTS, method=method)]
        cmd = [args.amend_bin, "plan", "--scene", "study-wide", "--weights", weights, "--method", method, "--json"]
        # 15 rounds of: 20 Python calls, each timed alone, then one command. Both sides are
        # medians of single solves, so a call the scheduler interrupts counts on neither.
        walls, reported, processes = [], [], []
        for _ in range(15):
            for _ in range(20):
                start = time.perf_counter()
                plans.append(amend.plan(scene, WEIGHTS, method=method))
                walls.append(time.perf_counter() - start)
            if have_cli:
                start = time.perf_counter()
                out = subprocess.run(cmd, capture_output=True, text=True, check=True)
                processes.append(time.perf_counter() - start)
                reported.append(json.loads(out.stdout)["time"])
        assert plans[-1].status == "converged", plans[-1].status
        wall = statistics.median(walls)
        rows.append((f"amend.plan, study task, {method} (wall clock of the call)", wall))
        rows.append((f"amend.plan, {method}, its reported solve time (Plan.time)", statistics.median(p.time for p in plans)))
        if have_cli:
            cli = statistics.median(reported)
            rows.append((f"`amend plan --method {method} --json`, its reported time", cli))
            rows.append((f"`amend plan --method {method} --json`, the process's wall clock", statistics.median(processes)))
            goal = " (goal <= 1.2)" if method == METHODS[0] else ""
            ratios.append((f"amend.plan ({method}) call / the command line's solve{goal}", wall / cli))

    # What the scene's task cache saves: a new Scene per call builds the planning task (the
    # collision model and the features) every time, as every call did before the cache.
    fresh = []
    for _ in range(100):
        start = time.perf_counter()
        amend.plan(amend.Scene.builtin("study-wide"), WEIGHTS)
        fresh.append(time.perf_counter() - start)
    rows.append(("amend.plan, study task, a new Scene per call (the task built each time)", statistics.median(fresh)))
    return rows, ratios


def unit(seconds):
    return f"{seconds * 1e6:.2f} µs" if abs(seconds) < 1e-3 else f"{seconds * 1e3:.3f} ms"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--amend-bin", default=str(REPO / "target" / "release" / "amend"))
    parser.add_argument("--runs", type=int, default=1, help="repeat the measurement N times")
    parser.add_argument("--rust", action="store_true", help="also time the Rust call (amend bench extrapolate)")
    args = parser.parse_args()
    if args.runs < 1:
        parser.error(f"--runs is {args.runs}, expected at least 1")
    runs = [measure(args) for _ in range(args.runs)]

    print(f"Machine: {machine()}\n")
    print(f"{args.runs} run(s); times are each run's median of 7 repeats of the mean per call.\n")
    print("| what | best | slowest run |")
    print("|---|---:|---:|")
    for k, (what, _) in enumerate(runs[0][0]):
        values = [r[0][k][1] for r in runs]
        print(f"| {what} | {unit(min(values))} | {unit(max(values))} |")
    print("\n| ratio | best | range over the runs |")
    print("|---|---:|---|")
    for k, (what, _) in enumerate(runs[0][1]):
        values = [r[1][k][1] for r in runs]
        # Speedups are best when high, time ratios when low.
        best = min(values) if "/ the command line" in what else max(values)
        print(f"| {what} | {best:.2f} | {min(values):.2f} - {max(values):.2f} |")


if __name__ == "__main__":
    main()
