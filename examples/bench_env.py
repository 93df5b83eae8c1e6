"""Time one upper-level step through Python (weave.gym) on the 10-minute peak; compare with
`weave bench env` (the same step in Rust alone).

    python examples/bench_env.py [--steps 60] [--penetration 0.6] [--predictor cv] [--lower mpc]
"""

import argparse
import time

import numpy as np

from weave.gym import WeaveUpperEnv

ap = argparse.ArgumentParser()
ap.add_argument("--steps", type=int, default=60)
ap.add_argument("--penetration", type=float, default=0.6)
ap.add_argument("--predictor", default="cv")
ap.add_argument("--lower", default="mpc")
ap.add_argument("--seed", type=int, default=101)
a = ap.parse_args()
env = WeaveUpperEnv("basel-peak", predictor=a.predictor, penetration=a.penetration, lower=a.lower)
t = time.perf_counter()
env.reset(seed=a.seed)
reset_s = time.perf_counter() - t
action = np.zeros(env.action_space.shape, dtype=np.float32)
times = []
for _ in range(a.steps):
    t = time.perf_counter()
    _, _, done, _, _ = env.step(action)
    times.append((time.perf_counter() - t) * 1e3)
    if done:
        break
print(
    f"python env ({a.lower} lower, predictor {a.predictor}, penetration {a.penetration:.2f}, seed {a.seed}): "
    f"reset (warm-up) {reset_s:.2f} s, {len(times)} steps, mean {np.mean(times):.3f} ms per step"
)
