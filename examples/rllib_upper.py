"""Train the upper level with RLlib's PPO on WeaveUpperEnv for a few iterations.

    pip install ./python "ray[rllib]" torch
    python examples/rllib_upper.py [--iterations 2] [--predictor cv]

NOT RUN in this repository's CI or on its development machine: RLlib needs torch, and PyPI's
torch wheel for Linux pulls several GB of CUDA libraries (the CPU-only wheel index is not
reachable there). The env itself is covered by python/tests (Gymnasium's checker, determinism).
"""

from __future__ import annotations

import argparse

import ray
from ray.rllib.algorithms.ppo import PPOConfig
from ray.tune.registry import register_env


def make_env(cfg):
    from weave.gym import WeaveUpperEnv

    return WeaveUpperEnv(predictor=cfg.get("predictor", "cv"), penetrations=cfg.get("penetrations", (0.2, 0.6, 1.0)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=2)
    ap.add_argument("--predictor", default="cv")
    a = ap.parse_args()
    ray.init(num_cpus=2, include_dashboard=False)
    register_env("weave-upper", make_env)
    config = (
        PPOConfig()
        .environment("weave-upper", env_config={"predictor": a.predictor})
        .env_runners(num_env_runners=1, rollout_fragment_length=200)
        .training(lr=3e-4, gamma=0.99, lambda_=0.95, clip_param=0.2, train_batch_size=400, minibatch_size=64, num_epochs=10)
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
