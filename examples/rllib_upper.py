"""Train the upper level with RLlib's PPO on WeaveUpperEnv for a few iterations.

    pip install ./python "ray[rllib]" torch
    python examples/rllib_upper.py [--iterations 2] [--predictor cv]

NOT RUN in this repository's CI or on its development machine: RLlib needs torch; PyPI's torch
wheel for Linux (torch 2.15.0, 539 MB) depends on several GB of nvidia-* CUDA packages, and
installed without them `import torch` fails ("libcublasLt.so.*[0-9] not found", tried
2026-12-17); the CPU-only wheel index is not reachable there. With a working torch:
`python examples/rllib_upper.py --lower hlc --iterations 1` is the fast check (HLC-G's env:
a step takes about 0.5 ms). The env itself is covered by python/tests (Gymnasium's checker,
determinism).
"""

from __future__ import annotations

import argparse

import ray
from ray.rllib.algorithms.ppo import PPOConfig
from ray.tune.registry import register_env


def make_env(cfg):
    from weave.gym import WeaveUpperEnv

    return WeaveUpperEnv(
        cfg.get("scenario"),
        predictor=cfg.get("predictor", "cv"),
        penetrations=cfg.get("penetrations", (0.2, 0.6, 1.0)),
        lower=cfg.get("lower"),
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=2)
    ap.add_argument("--predictor", default="cv")
    ap.add_argument("--lower", default="mpc", help="mpc (Bi-Level) or hlc (HLC-G: fast steps)")
    ap.add_argument("--scenario", default=None, help="scenario file or built-in name (default: basel-peak)")
    ap.add_argument("--batch", type=int, default=400, help="train batch size (upper-level steps)")
    a = ap.parse_args()
    ray.init(num_cpus=2, include_dashboard=False)
    register_env("weave-upper", make_env)
    config = (
        PPOConfig()
        .environment("weave-upper", env_config={"predictor": a.predictor, "lower": a.lower, "scenario": a.scenario})
        .env_runners(num_env_runners=1, rollout_fragment_length=a.batch)
        .training(lr=3e-4, gamma=0.99, lambda_=0.95, clip_param=0.2, train_batch_size=a.batch, minibatch_size=64, num_epochs=10)
    )
    algo = config.build_algo()
    for i in range(a.iterations):
        result = algo.train()
        ret = result.get("env_runners", {}).get("episode_return_mean")
        print(f"iteration {i + 1}: episode return mean {ret}")
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
