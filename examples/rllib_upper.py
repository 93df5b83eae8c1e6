"""Train the upper level with RLlib's PPO on WeaveUpperEnv for a few iterations.

    pip install ./python "ray[rllib]" torch
    python examples/rllib_upper.py --lower hlc --iterations 2      # HLC-G's env: fast steps
    python examples/rllib_upper.py --iterations 2                  # over the MPC: ~0.2 s a step

The settings are those of ``weave.rllib.ppo_config`` (docs/python.md). Training seeds start at
100: the test seeds 1-5 are for reported tables only.
"""

from __future__ import annotations

import argparse
import time

import ray

from weave.rllib import ppo_config, train


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=2)
    ap.add_argument("--predictor", default="cv", help="cv or evolve")
    ap.add_argument("--lower", default="mpc", help="mpc (Bi-Level) or hlc (HLC-G: fast steps)")
    ap.add_argument("--scenario", default=None, help="scenario file or built-in name (default: basel-peak)")
    ap.add_argument("--batch", type=int, default=400, help="train batch size (upper-level steps)")
    ap.add_argument("--num-cpus", type=int, default=2)
    a = ap.parse_args()
    ray.init(num_cpus=a.num_cpus, include_dashboard=False)
    t0 = time.perf_counter()
    cfg = ppo_config(scenario=a.scenario, predictor=a.predictor, lower=a.lower, batch=a.batch)
    for i, r in enumerate(train(cfg, a.iterations)):
        print(f"iteration {i + 1}: episode return mean {r['episode_return_mean']}, env steps {r['env_steps_sampled']}, {time.perf_counter() - t0:.1f} s")
    ray.shutdown()


if __name__ == "__main__":
    main()
