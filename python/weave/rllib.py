"""RLlib's PPO on the upper-level env (``weave.gym.WeaveUpperEnv``).

RLlib is an optional dependency (``pip install "ray[rllib]" torch``); this module imports it only
when called. ``ppo_config`` sets RLlib's PPO to the hyper-parameters of the project's own trainer
where RLlib has the same knob (docs/upper.md: Adam 3e-4, gamma 0.99, GAE lambda 0.95, clip 0.2,
10 epochs of minibatches of 64); RLlib's default networks (fully connected) replace the convolution
over the cell x time grid, so its policy is not the paper's Bi-Level-G network.
"""

from __future__ import annotations

from typing import Any, Optional

ENV_NAME = "weave-upper"


def make_env(cfg: dict):
    """The env of one RLlib env runner, from ``env_config`` (keys: ``scenario`` (a built-in name or
    a file path), ``predictor``, ``lower``, ``penetrations``)."""
    from .gym import WeaveUpperEnv

    return WeaveUpperEnv(
        cfg.get("scenario"),
        predictor=cfg.get("predictor", "cv"),
        penetrations=cfg.get("penetrations", (0.2, 0.6, 1.0)),
        lower=cfg.get("lower"),
    )


def ppo_config(
    scenario: Optional[str] = None,
    predictor: str = "cv",
    lower: Optional[str] = "mpc",
    batch: int = 400,
    minibatch: int = 64,
    env_runners: int = 1,
    seed: Optional[int] = 100,
) -> Any:
    """An RLlib ``PPOConfig`` over ``WeaveUpperEnv`` (registered as ``weave-upper``).

    ``batch``: upper-level steps per training iteration (one env-runner fragment each);
    ``env_runners``: 0 samples in the driver process. ``seed`` seeds RLlib (never a test seed
    1-5).
    """
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    register_env(ENV_NAME, make_env)
    return (
        PPOConfig()
        .environment(ENV_NAME, env_config={"scenario": scenario, "predictor": predictor, "lower": lower})
        .env_runners(num_env_runners=env_runners, rollout_fragment_length=batch // max(env_runners, 1))
        .training(
            lr=3e-4,
            gamma=0.99,
            lambda_=0.95,
            clip_param=0.2,
            train_batch_size=batch,
            minibatch_size=minibatch,
            num_epochs=10,
        )
        .debugging(seed=seed)
    )


def train(config: Any, iterations: int) -> list[dict]:
    """Build the algorithm of ``config``, run ``iterations`` training iterations, and return per
    iteration the mean episode return (None before a first episode ends) and the env steps
    sampled so far."""
    algo = config.build_algo()
    out = []
    try:
        for _ in range(iterations):
            r = algo.train()
            runners = r.get("env_runners", {})
            out.append(
                {
                    "episode_return_mean": runners.get("episode_return_mean"),
                    "env_steps_sampled": r.get("num_env_steps_sampled_lifetime", runners.get("num_env_steps_sampled_lifetime")),
                }
            )
    finally:
        algo.stop()
    return out
