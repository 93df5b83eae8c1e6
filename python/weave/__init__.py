"""weave: bi-level control of highway weaving sections, from Python.

The simulator, the MPC, the HV predictor and the upper level run in Rust (``weave._core``); this
package gives them a Python face:

- ``weave.simulate(...)``: one run, its metrics as a dict (and the usual files with ``out``);
- ``weave.Scenario.load(path)``: a validated scenario file (``ValueError`` naming the field);
- ``weave.gym.WeaveUpperEnv``: the upper-level Gymnasium env, registered as ``weave/Upper-v0``;
- ``python -m weave.sweep experiments/FILE.toml``: an experiment's runs as Ray tasks.

After Yan, Liang and Yang, *Bi-Level Control of Weaving Sections in Mixed Traffic Environments
with Connected and Automated Vehicles* (arXiv 2403.16225).
"""

from __future__ import annotations

import json
import os
from typing import Any, Optional, Union

from . import _core
from ._core import Scenario

__version__ = _core.__version__

__all__ = ["Scenario", "simulate", "__version__"]


def simulate(
    scenario: Union[None, str, os.PathLike, Scenario] = None,
    controller: str = "hdm",
    penetration: float = 0.0,
    seed: int = 1,
    duration: Optional[float] = None,
    out: Union[None, str, os.PathLike] = None,
    predictor: str = "evolve",
    policy: Union[None, str, os.PathLike] = None,
) -> dict[str, Any]:
    """Run one simulation and return its metrics (the keys of ``metrics.json``).

    ``scenario``: None (the built-in default hour), ``"basel-peak"``, a TOML file or a
    :class:`Scenario`. ``controller``: ``hdm``, ``hlc-l``, ``mpc``, or with a trained ``policy``
    folder ``bilevel-g``, ``bilevel-l``, ``hlc-g``. ``out``: also write ``metrics.json``,
    ``cumulative.csv``, ``aggregates.csv``, ``timings.json`` and ``scenario.toml`` there.
    Bad input raises ``ValueError`` with the message of ``weave simulate``.
    """
    if isinstance(scenario, os.PathLike):
        scenario = os.fspath(scenario)
    text = _core.simulate(
        scenario,
        controller=controller,
        penetration=float(penetration),
        seed=int(seed),
        duration=None if duration is None else float(duration),
        out=None if out is None else os.fspath(out),
        predictor=predictor,
        policy=None if policy is None else os.fspath(policy),
    )
    return json.loads(text)


def _register() -> None:
    try:
        import gymnasium
    except ImportError:  # gymnasium is a dependency; tolerate its absence for simulate()
        return
    if "weave/Upper-v0" not in gymnasium.registry:
        gymnasium.register(id="weave/Upper-v0", entry_point="weave.gym:WeaveUpperEnv")


_register()
