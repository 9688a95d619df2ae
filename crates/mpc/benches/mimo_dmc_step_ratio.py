"""The unconstrained MimoDmc::step against the same step in numpy, measured in one run:
rounds that alternate the criterion bench (benches/mimo_dmc_step.rs, `unconstrained`) and
the numpy loop of mimo_dmc_step_reference.py, each round's ratio from the two medians
(criterion's median sample and the median of the numpy runs), and the median of the
rounds' ratios.

The machine's speed drifts from minute to minute (a shared host), and both sides drift
with it; one pair of numbers taken minutes apart can be off by a factor of two either
way, the ratio of close pairs much less.

Run from the repository root (pip install numpy scipy clarabel osqp):
  python3 crates/mpc/benches/mimo_dmc_step_ratio.py [--rounds 7]
"""

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import mimo_dmc_step_reference as ref  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[3]


def rust_median_us_per_step(target):
    subprocess.run(
        ["cargo", "bench", "-q", "-p", "nomsens-mpc", "--bench", "mimo_dmc_step", "--",
         "--measurement-time", "2", "--warm-up-time", "1", "--noplot", "unconstrained"],
        cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    path = target / "criterion" / "mimo_dmc_step_shell" / "unconstrained" / "new" / "estimates.json"
    with open(path) as fh:
        nanoseconds = json.load(fh)["median"]["point_estimate"]
    return nanoseconds / ref.N_SAMPLES / 1e3


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--rounds", type=int, default=7)
    rounds = parser.parse_args().rounds
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    c = ref.law()
    y, _ = ref.run_unconstrained(c)
    r = ref.setpoint()

    def numpy_loop():
        past = ref.np.zeros((ref.NU, ref.N - 1))
        for k in range(ref.N_SAMPLES):
            ref.closed_form_step(c, y[k], r[k], past)

    ratios = []
    for i in range(rounds):
        rust = rust_median_us_per_step(target)
        _, numpy = ref.timings(numpy_loop, ref.NUMPY_REPEATS)
        ratios.append(numpy / rust)
        print(f"round {i + 1}: Rust {rust * 1e3:.0f} ns/step, numpy {numpy:.2f} us/step, "
              f"ratio {numpy / rust:.1f}")
    print(f"median ratio over {rounds} rounds: {statistics.median(ratios):.1f} "
          f"(range {min(ratios):.1f} to {max(ratios):.1f})")


if __name__ == "__main__":
    main()
